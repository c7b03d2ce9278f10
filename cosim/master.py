"""Co-simulation master algorithms over the Slave interface: Jacobi and Gauss-Seidel.

Fixed communication step h. Connections are (from "slave.output", to "slave.input") pairs.

    Jacobi        every slave steps from t_k with the inputs exchanged at t_k; then all outputs are
                  read and passed on. A feedthrough slave (the controller) therefore answers one
                  step late.
    Gauss-Seidel  the slaves step one after the other in `order`; each one's fresh outputs (at
                  t_{k+1}) are passed on at once, so the later slaves step with them (MasterSim's
                  GaussSeidel). Plant then controller: the plant steps with u(y(t_k)), no delay.

Communication points are t_k = t0 + k h exactly (not a running sum), the last one clipped to t_end,
and each doStep gets (t_k, t_{k+1} - t_k): a slave that adds the step size to the communication
point (FMI 2.0 4.2.2, FMI 3.0 4.2.1: t_{i+1} = t_i + h_i) lands on t_{k+1} exactly.

Start, stop and step default to the slaves' DefaultExperiment (FmuSlave: startTime, stopTime,
stepSize of modelDescription.xml) when the caller gives none: t0 -> startTime (else 0), run's t_end
-> stopTime, h -> stepSize. Slaves that propose different values are an error (give the value).

Initialisation: every slave enters initialisation at t0; outputs are passed along the connections
in `order` (as often as there are slaves, so chains of feedthrough settle; get after set is allowed
in Initialization Mode), then every slave exits initialisation (an FMU captures its initial inputs
now) and the outputs are passed on again.

FMI 3 calling sequence (FMI 3.0, 4.2.1 "State: Step Mode": "Calling fmi3Get{VariableType} is not
allowed after fmi3Set{VariableType} without calling fmi3DoStep in between"): a slave with
`outputs_after_set = False` is read exactly once right after its exit_initialization and once
right after each of its do_steps; passing on and recording use those values. For such a slave the
recorded outputs at t_{k+1} are the ones its doStep produced, before the inputs of t_{k+1} arrived
(Gauss-Seidel with a feedthrough FMU stepped before its source records its outputs one step
late; the coupling itself is unchanged).

Failures stop the run, keep the samples so far and say at what time and why (Result.status,
Result.message, and Result.stats["failure"] = {slave, time, fmi_status, variable} where known):
a slave's error (an FMU's doStep returning Discard / Error / Fatal names the FMI status), and any
output that is NaN or infinite, named with its slave and the time. A slave that asks to end the
simulation (`Slave.terminated`: FMI terminateSimulation / fmi2Terminated) ends the run normally, status
"terminated": at the communication point where it asked, recorded with every slave stepped to it.

Connections are element-wise: a whole array (an FMU's FMI 3 array variable, `slave.expand(name)`)
may be connected to another of the same size and is split into its elements. Variables a slave
cannot exchange (`slave.unsupported`: an FMU's String, Binary and Clock variables) are refused
naming them, only when connected or recorded.

Algebraic loops: a cycle of connections through outputs that depend directly on inputs
(`slave.feedthrough()`: an FMU's ModelStructure dependencies, FMI 2.0 2.2.8 / FMI 3.0 2.4.8) has no
stepping order that gives every slave consistent inputs; it is refused before the run, named as
the chain of slave variables (`Master.algebraic_loop()`).

Per slave, Result.stats says the wall time spent in its do_step calls ("slave_time" [s]) and how
many it made ("slave_steps", a failed call included); "fused_steps": how many communication steps
ran in C (GaussSeidel's fused loop, cosim/fused.py; the same results).

Results: the recorded outputs at every communication point, in a blindgrasp.solver.result.Result with
`time` first. A column is named like the output (finger1.q[1], object.theta, ...: the monolithic
names) unless two recorded slaves have an output of that name; then both are "slave.output".
Jacobi records the outputs read at the end of the step (before they are passed on); Gauss-Seidel
records after the sweep. Result.events: the slaves' contact mode switches (`Slave.mode_switches`,
located inside their steps: the plant slave with coulomb tips) in time order.
"""
from __future__ import annotations

import math
import os
import time as _time
from collections.abc import Callable, Mapping, Sequence
from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np

from blindgrasp.solver.result import Result

from .slave import CosimError, Slave, SlaveError


@dataclass
class Progress:
    """What a progress callback receives (MasterSim's progress feedback)."""

    t: float              # simulated time reached [s]
    t_end: float
    wall: float           # wall time since the run started [s]
    steps: int            # communication steps done
    t_start: float = 0.0

    @property
    def speed(self) -> float:
        """simulated seconds per wall second"""
        return (self.t - self.t_start) / self.wall if self.wall > 0 else float("inf")

    @property
    def eta(self) -> float:
        """estimated wall time to go [s]"""
        s = self.speed
        return (self.t_end - self.t) / s if s > 0 else float("inf")

    def __str__(self):
        return (f"t = {self.t:.4g} / {self.t_end:.4g} s, wall {self.wall:.1f} s, "
                f"speed {self.speed:.3g} s/s, {self.eta:.0f} s to go")


def _index(positions: list[int]):
    """A slice where the positions are a contiguous run, else an index array: numpy converts a
    list on every use, and a slice is a view."""
    if positions and positions == list(range(positions[0], positions[-1] + 1)):
        return slice(positions[0], positions[-1] + 1)
    return np.array(positions, dtype=np.intp)


def _split(path: str) -> tuple[str, str]:
    slave, dot, var = path.partition(".")
    if not dot or not var:
        raise CosimError(f"connection end '{path}': expected 'slave.variable'")
    return slave, var


class Master:
    """Common part of the master algorithms: slaves, connections, initialisation, recording.

    slaves       the slaves (a sequence, or a mapping name -> slave); names must be unique
    connections  (from "slave.output", to "slave.input") pairs; an input is driven at most once
    h            communication step [s] (default: the slaves' DefaultExperiment stepSize)
    t0           start time [s] (default: the slaves' DefaultExperiment startTime, else 0)
    order        slave names in stepping/initialisation order (default: as given)
    record       what to record: None (every output of every slave), a list of "slave.output",
                 or a mapping column name -> "slave.output"
    progress     None, True (a tqdm bar) or a callable receiving a Progress
    progress_interval  wall seconds between progress reports
    """

    algorithm = "master"

    def __init__(self, slaves: Sequence[Slave] | Mapping[str, Slave], connections: Sequence[tuple[str, str]],
                 h: float | None = None, t0: float | None = None, order: Sequence[str] | None = None,
                 record: Sequence[str] | Mapping[str, str] | None = None,
                 progress: bool | Callable[[Progress], None] | None = None, progress_interval: float = 1.0):
        slaves = list(slaves.values()) if isinstance(slaves, Mapping) else list(slaves)
        self.slaves: dict[str, Slave] = {}
        for s in slaves:
            if s.name in self.slaves:
                raise CosimError(f"two slaves are named '{s.name}'")
            self.slaves[s.name] = s
        if h is None:
            h = self._proposed(2, "communication step h")
            if h is None:
                raise CosimError("communication step h: not given, and no slave has a DefaultExperiment stepSize")
        if t0 is None:
            t0 = self._proposed(0, "start time t0")
        if not (h > 0 and np.isfinite(h)):
            raise CosimError(f"communication step h = {h!r}: expected a positive number")
        self.h, self.t0 = float(h), float(t0 if t0 is not None else 0.0)
        self.order = list(order) if order is not None else list(self.slaves)
        if sorted(self.order) != sorted(self.slaves):
            raise CosimError(f"order {self.order}: must name every slave once ({', '.join(self.slaves)})")
        self.connections = self._expanded([(str(a), str(b)) for a, b in connections])
        self._routes = self._plan_routes()
        self._refuse_algebraic_loops()
        self._record = self._plan_record(record)
        self._needed = self._plan_reads_once()
        self.progress = progress
        self.progress_interval = progress_interval

    # -- set-up checks -------------------------------------------------------------------------
    def _proposed(self, k: int, what: str) -> float | None:
        """The value the slaves' DefaultExperiments give for start (k = 0), stop (1) or step (2)."""
        given = {n: float(v) for n, s in self.slaves.items() if (v := s.default_experiment[k]) is not None}
        if len(set(given.values())) > 1:
            raise CosimError(f"{what}: not given, and the slaves' DefaultExperiments disagree ("
                             + ", ".join(f"{n}: {v:g} s" for n, v in given.items()) + "); give it explicitly")
        return next(iter(given.values()), None)

    def _slave(self, name, path):
        if name not in self.slaves:
            raise CosimError(f"connection end '{path}': no slave '{name}'; slaves are: {', '.join(self.slaves)}")
        return self.slaves[name]

    def _variable(self, slave: Slave, sname: str, var: str, kind: str, where: str):
        """var must be an input / output of the slave; its String / Clock variables are named as such."""
        if var in (slave.outputs if kind == "output" else slave.inputs):
            return
        t = slave.unsupported.get(var)
        if t is not None:
            raise CosimError(f"{where}: {sname}.{var} is a {t} variable; the master exchanges numeric and "
                             "Boolean values only (strings, binaries and clocks are not supported)")
        raise CosimError(f"{where}: '{sname}' has no {kind} '{var}'")

    def _expanded(self, connections):
        """Connections element by element: a whole array a.y -> b.u becomes a.y[k] -> b.u[k]."""
        pairs = []
        for a, b in connections:
            (sa, va), (sb, vb) = _split(a), _split(b)
            src, dst = self._slave(sa, a), self._slave(sb, b)
            outs, ins = src.expand(va), dst.expand(vb)
            if len(outs) != len(ins):
                raise CosimError(f"connection {a} -> {b}: {len(outs)} element(s) to {len(ins)}")
            for vo, vi in zip(outs, ins):
                self._variable(src, sa, vo, "output", f"connection {a} -> {b}")
                self._variable(dst, sb, vi, "input", f"connection {a} -> {b}")
                pairs.append((f"{sa}.{vo}", f"{sb}.{vi}"))
        return pairs

    def _plan_routes(self):
        """source slave -> (its output names, [(target slave, input names, positions in outputs)])"""
        driven: dict[str, str] = {}
        per_source: dict[str, dict[str, list[tuple[str, str]]]] = {}
        for a, b in self.connections:
            (sa, va), (sb, vb) = _split(a), _split(b)
            if b in driven:
                raise CosimError(f"input {b} is driven twice: by {driven[b]} and by {a}")
            driven[b] = a
            per_source.setdefault(sa, {}).setdefault(sb, []).append((va, vb))
        routes = {}
        for sa, targets in per_source.items():
            names = sorted({va for pairs in targets.values() for va, _ in pairs})
            pos = {n: k for k, n in enumerate(names)}
            routes[sa] = (names, [(sb, [vb for _, vb in pairs], _index([pos[va] for va, _ in pairs]))
                                  for sb, pairs in targets.items()])
        return routes

    def algebraic_loop(self) -> list[str] | None:
        """A cycle of connections and direct feedthrough (FMI ModelStructure dependencies), as
        ["a.y", "b.u", "b.y", "a.u", "a.y"] (output, the input it drives, an output of that slave
        depending on it, ...), or None. Along such a cycle no slave can be stepped first with
        consistent inputs: the coupled equations are implicit (an algebraic loop)."""
        succ: dict[str, list[str]] = {}
        connected = {s for c in self.connections for s in (_split(c[0])[0], _split(c[1])[0])}
        for a, b in self.connections:
            succ.setdefault(a, []).append(b)
        for s in connected:
            for out, ins in self.slaves[s].feedthrough().items():
                for i in ins:
                    succ.setdefault(f"{s}.{i}", []).append(f"{s}.{out}")
        state: dict[str, int] = {}            # 1 on the path, 2 done
        for root in sorted(succ):
            if state.get(root):
                continue
            path, stack = [root], [iter(succ.get(root, ()))]
            state[root] = 1
            while stack:
                nxt = next(stack[-1], None)
                if nxt is None:
                    state[path.pop()] = 2
                    stack.pop()
                elif state.get(nxt) == 1:
                    cycle = path[path.index(nxt):] + [nxt]
                    k = next(i for i, n in enumerate(cycle[:-1]) if any(n == a for a, _ in self.connections))
                    return cycle[k:-1] + cycle[:k] + [cycle[k]]      # start at an output
                elif not state.get(nxt):
                    state[nxt] = 1
                    path.append(nxt)
                    stack.append(iter(succ.get(nxt, ())))
        return None

    def _refuse_algebraic_loops(self):
        cycle = self.algebraic_loop()
        if cycle is None:
            return
        text = cycle[0]
        for a, b in zip(cycle, cycle[1:]):
            text += (" -> " if _split(a)[0] != _split(b)[0] or (a, b) in self.connections else " => ") + b
        slaves = list(dict.fromkeys(_split(n)[0] for n in cycle))
        raise CosimError(f"algebraic loop between the feedthrough slaves {', '.join(slaves)}: {text} "
                         "('->' a connection, '=>' an output depending directly on an input, from the slave's "
                         "model structure); this master solves no algebraic loops: break it with a slave "
                         "whose outputs do not depend on the inputs directly")

    def _plan_record(self, record):
        if isinstance(record, Mapping):
            columns = dict(record)
        else:
            pairs = ([(s, v) for s in self.order for v in self.slaves[s].outputs] if record is None
                     else [(s, e) for path in record for s, v in [_split(path)]
                           for e in self._slave(s, path).expand(v)])
            count: dict[str, int] = {}
            for _, v in pairs:
                count[v] = count.get(v, 0) + 1
            columns = {(v if count[v] == 1 else f"{s}.{v}"): f"{s}.{v}" for s, v in pairs}
        if "time" in columns:
            raise CosimError("a recorded column cannot be named 'time'")
        plan: dict[str, tuple[list[str], list[int]]] = {}
        self.columns = list(columns)
        for k, (col, path) in enumerate(columns.items()):
            s, v = _split(path)
            self._variable(self._slave(s, path), s, v, "output", f"record {path}")
            names, idx = plan.setdefault(s, ([], []))
            names.append(v)
            idx.append(k)
        return {s: (names, _index(idx)) for s, (names, idx) in plan.items()}

    def _plan_reads_once(self) -> dict[str, list[str]]:
        """For each slave that allows no get after set: all it must give, read once per step."""
        needed = {}
        for name, slave in self.slaves.items():
            if not slave.outputs_after_set:
                wanted = set(self._routes.get(name, ((), ()))[0]) | set(self._record.get(name, ((), ()))[0])
                needed[name] = [v for v in slave.outputs if v in wanted]
        return needed

    # -- the run ---------------------------------------------------------------------------------
    def run(self, t_end: float | None = None) -> Result:
        """Co-simulate from t0 to t_end (default: the slaves' DefaultExperiment stopTime).
        Slaves are set up at the start and terminated at the end."""
        if t_end is None:
            t_end = self._proposed(1, "stop time t_end")
            if t_end is None:
                raise CosimError("stop time t_end: not given, and no slave has a DefaultExperiment stopTime")
        if not t_end > self.t0:
            raise CosimError(f"t_end = {t_end} must be after t0 = {self.t0}")
        n = int(np.ceil((t_end - self.t0) / self.h - 1e-9))
        points = self.t0 + self.h * np.arange(n + 1)        # t0 + k h, no running sum
        points[-1] = t_end
        self._data = np.full((n + 1, len(self.columns)), np.nan)
        self._cache: dict[str, dict[str, float]] = {}
        self._fresh: dict[str, tuple] = {}     # slave -> (names, values) read since its last set or step
        self.slave_time = {s: 0.0 for s in self.slaves}
        self.slave_steps = {s: 0 for s in self.slaves}
        self.fused_steps = 0                   # steps run in C (cosim/fused.py)
        wall0 = _time.perf_counter()
        status, message, done, failure = "ok", "", 0, {}
        reporter = self._reporter(t_end, n)
        try:
            try:
                self._now = self.t0
                for s in self.order:
                    self.slaves[s].setup(self.t0)
                for _ in self.order:
                    for s in self.order:
                        self._pass_on(s)
                for s in self.order:
                    self._fresh.pop(s, None)
                    self.slaves[s].exit_initialization()
                    self._read_after_step(s)
                for _ in self.order:
                    for s in self.order:
                        self._pass_on(s)
                self._sample(0)
                asked = self._asked_to_terminate()
                if asked is not None:
                    return self._result(points[:1], wall0, asked.status, f"at t = {self.t0:.6g} s: {asked}",
                                        asked.details())
            except SlaveError as err:
                err = self._located(err, None, self.t0)
                return self._result(points[:0], wall0, err.status, f"initialisation at t = {self.t0:.6g} s: {err}",
                                    err.details())
            last_report = _time.perf_counter()
            fused, k = self._fused_loop(points), 0
            while k < n:
                m = fused.advance(k) if fused is not None else 0    # steps done in C (cosim/fused.py)
                if m:
                    self._now = float(points[k + m])
                    self.fused_steps += m
                else:
                    t, t_next = float(points[k]), float(points[k + 1])
                    self._now = t_next
                    try:
                        with fused.replaying() if fused is not None else nullcontext():
                            self._step(k, t, t_next - t)   # t + (t_next - t) == t_next exactly (Sterbenz)
                    except SlaveError as err:
                        err = self._located(err, None, t)
                        status, failure = err.status, err.details()
                        message = f"step from t = {t:.6g} s to t = {t_next:.6g} s: {err}"
                        break
                    m = 1
                k = done = k + m
                t_next = float(points[k])
                asked = self._asked_to_terminate()
                if asked is not None:
                    status, failure, message = asked.status, asked.details(), f"at t = {t_next:.6g} s: {asked}"
                    break
                if reporter and (_time.perf_counter() - last_report >= self.progress_interval or done == n):
                    reporter(Progress(t_next, t_end, _time.perf_counter() - wall0, done, self.t0))
                    last_report = _time.perf_counter()
        finally:
            for s in self.order:
                self.slaves[s].terminate()
            if reporter:
                reporter(None)
        return self._result(points[: done + 1], wall0, status, message, failure)

    def _step(self, k: int, t: float, h: float):
        raise NotImplementedError

    def _fused_loop(self, points):
        """A loop that runs many steps of this run in C (cosim/fused.py), or None: step by step."""
        return None

    def _asked_to_terminate(self) -> SlaveError | None:
        """The first slave's (in `order`) request to end the simulation at this communication point."""
        return next((s.terminated for s in map(self.slaves.get, self.order) if s.terminated is not None), None)

    @staticmethod
    def _located(err: SlaveError, slave: str | None, t: float) -> SlaveError:
        """Fill in the slave and the time of an error that does not know them."""
        if err.slave is None:
            err.slave = slave
        if err.time is None:
            err.time = t
        return err

    def _do_step(self, s: str, t: float, h: float):
        self._fresh.pop(s, None)
        w = _time.perf_counter()
        try:
            self.slaves[s].do_step(t, h)
        except SlaveError as err:
            raise self._located(err, s, t) from None
        finally:
            self.slave_time[s] += _time.perf_counter() - w
            self.slave_steps[s] += 1
        self._read_after_step(s)

    def _read_after_step(self, s: str):
        """A slave that allows no get after set is read now, once (FMI 3.0, 4.2.1)."""
        names = self._needed.get(s)
        if names:
            self._cache[s] = dict(zip(names, self._checked(s, names, self.slaves[s].get(names))))

    def _read(self, s: str, names: Sequence[str]) -> np.ndarray:
        """Outputs of slave s at the current communication point."""
        cache = self._cache.get(s)
        if cache is not None:
            return np.array([cache[n] for n in names])
        # outputs read since the slave's last set or step are what it would answer again
        fresh = self._fresh.get(s)
        if fresh is not None and (fresh[0] is names or fresh[0] == names):
            return fresh[1]
        values = self._checked(s, names, self.slaves[s].get(names))
        self._fresh[s] = (names, values)
        return values

    def _checked(self, s: str, names: Sequence[str], values: np.ndarray) -> np.ndarray:
        # a sum is finite unless a term is not (or it overflows: then the exact test below passes);
        # a tenth of the cost of np.isfinite(values).all() on a few values
        if not math.isfinite(sum(values.tolist())) and not np.isfinite(values).all():
            k = int(np.flatnonzero(~np.isfinite(values))[0])
            raise SlaveError(f"{s}: output {names[k]} = {values[k]} is not finite at t = {self._now:.9g} s",
                             slave=s, time=self._now, variable=names[k])
        return values

    def _pass_on(self, source: str, values: np.ndarray | None = None):
        """Outputs of `source` (read now unless given) to the inputs they drive."""
        route = self._routes.get(source)
        if route is None:
            return
        names, targets = route
        if values is None:
            values = self._read(source, names)
        for sb, inputs, pos in targets:
            self._fresh.pop(sb, None)
            try:
                self.slaves[sb].set(dict(zip(inputs, values[pos].tolist())))     # floats: cheaper downstream
            except SlaveError as err:
                err = self._located(err, sb, self._now)
                raise err.with_message(f"{err} (passing the outputs of '{source}' on to '{sb}')") from None

    def _sample(self, row: int):
        for s, (names, idx) in self._record.items():
            self._data[row, idx] = self._read(s, names)

    def _result(self, times, wall0, status, message, failure=None) -> Result:
        n = len(times)
        cols = {"time": np.asarray(times, float)}
        for j, c in enumerate(self.columns):
            cols[c] = self._data[:n, j].copy()
        stats = {"wall_time": _time.perf_counter() - wall0, "algorithm": self.algorithm, "h": self.h,
                 "steps": max(n - 1, 0), "slave_time": dict(self.slave_time),
                 "slave_steps": dict(self.slave_steps), "fused_steps": self.fused_steps}
        if failure:
            stats["failure"] = dict(failure)
        result = Result(cols["time"], cols, status, message, stats)
        result.events = sorted((e for s in self.order for e in self.slaves[s].mode_switches), key=lambda e: e["time"])
        return result

    def _reporter(self, t_end, n):
        if not self.progress:
            return None
        if callable(self.progress):
            cb = self.progress
            return lambda p: cb(p) if p is not None else None
        from tqdm.auto import tqdm

        bar = tqdm(total=n, unit="step", desc=self.algorithm, leave=False, delay=1.0)   # shown after 1 s

        def report(p):
            if p is None:
                bar.close()
                return
            bar.n = p.steps
            bar.set_postfix_str(f"t={p.t:.4g}s speed={p.speed:.3g}s/s", refresh=False)
            bar.refresh()
        return report


class Jacobi(Master):
    """All slaves step from t_k with the inputs of t_k; then the outputs are exchanged."""

    algorithm = "jacobi"

    def _step(self, k, t, h):
        for s in self.order:
            self._do_step(s, t, h)
        outputs = {s: self._read(s, route[0]) for s, route in self._routes.items()}
        self._sample(k + 1)
        for s in self.order:
            if s in outputs:
                self._pass_on(s, outputs[s])


class GaussSeidel(Master):
    """The slaves step one after another in `order`; each passes its fresh outputs on at once.

    fused  run the communication steps in C when the configuration allows (a PlantSlave with the
           C LIMEX step and a JacobianCoupling, then a controller FMU with direct calls: cosim/fused.py),
           with the same results; False (or the environment's BLINDGRASP_FUSED=0): step by step in Python.
    """

    algorithm = "gauss-seidel"

    def __init__(self, *args, fused: bool = True, **kw):
        super().__init__(*args, **kw)
        self.fused = fused

    def _fused_loop(self, points):
        if not self.fused or os.environ.get("BLINDGRASP_FUSED", "1") == "0" or type(self)._step is not GaussSeidel._step:
            return None
        from .fused import FusedLoop

        return FusedLoop.of(self, points)

    def _step(self, k, t, h):
        for s in self.order:
            self._do_step(s, t, h)
            self._pass_on(s)
        self._sample(k + 1)


ALGORITHMS = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel}
