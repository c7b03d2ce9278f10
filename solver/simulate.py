"""Monolithic simulation of a flattened system with CasADi's IDAS.

The DAE is built once (parameters stay symbols), so a sweep reuses it with new parameter values.
One IDAS call covers the horizon (or segments of it, when a progress callback is given). The
integrator's time is scaled by a piecewise-constant control u (x' = u f on a grid of spacing dt,
u = 1 on a full output interval), so one compiled integrator can restart at any instant and still
sample the output grid. A system with hybrid modes (solver/hybrid.py) is checked at every sample:
where an indicator turned negative the crossing is located to 1e-10 s, the samples after it are
discarded, the owning component switches its mode, and the run restarts from the crossing.
A run that loses contact or fails keeps the samples computed so far and says at what time and why.
"""
from __future__ import annotations

import math
import re
import time as _time
import warnings
from dataclasses import dataclass

import casadi as ca
import numpy as np

from blindgrasp.components.system import FlatSystem
from blindgrasp.solver.cache import build_integrator, is_compiled, upgrade
from blindgrasp.solver.hybrid import ZENO_LIMIT, Hybrid, Point, contact_stats, locate
from blindgrasp.solver.ida import IdaDriver, Unavailable
from blindgrasp.solver.quiet import held_stderr
from blindgrasp.solver.segments import SegmentRun

from .result import Result


@dataclass
class SolverOptions:
    """IDAS settings (scenario `solver:`)."""

    reltol: float = 1e-10
    abstol: float = 1e-12
    max_num_steps: int = 100000
    suppress_algebraic: bool = True   # exclude z from the error test: fewer, steadier steps
    jit: bool = False                 # compiled DAE residual and Jacobian (solver/cache.py: cached on
                                      # disk; a first run uses the SX VM while it compiles)
    engine: str = "auto"              # auto: IDA with events on every step (solver/ida.py) for a system
                                      # with events that compiles (jit) or switches routinely (friction),
                                      # else CasADi's IDAS; "ida" | "idas": that one (idas: events at
                                      # the output samples)


class Simulator:
    """IDAS on one flattened system; `run` may be called many times with other parameters."""

    def __init__(self, flat: FlatSystem, options: SolverOptions | None = None,
                 outputs: dict[str, ca.SX] | None = None, quadratures: dict[str, ca.SX] | None = None):
        """outputs: expressions of (x, z, p) sampled on the grid; quadratures: integrated from t = 0
        by IDAS alongside the states (besides work_in = int power_in and dissipated)."""
        self.flat = flat
        self.options = options or SolverOptions()
        self.quad_names = ["work_in", "dissipated", *(quadratures or {})]
        u = ca.SX.sym("time_scale")        # x' = u f: u = (length of the output interval) / dt
        quad = ca.vertcat(flat.power_in, flat.dissipation, *(quadratures or {}).values())
        self.dae = {"x": flat.x, "z": flat.z, "p": flat.p, "u": u, "ode": u * flat.ode, "alg": flat.alg,
                    "quad": u * quad}
        outputs = dict(outputs or {})
        self.output_names = list(outputs)
        self._outputs = flat.function("outputs", list(outputs.values())) if outputs else None
        self._output_exprs = list(outputs.values())
        self._integrators: dict[tuple[float, int, bool, bool], ca.Function] = {}
        self.compiled = False             # whether the last integrator runs compiled code (solver/cache.py)
        self.setup_time = 0.0
        self._totals: dict[str, int] = {}   # IDAS's counters since the last counters() (see _tally)
        self.hybrid = Hybrid(flat) if flat.zero_crossings else None
        owners = set(self.hybrid.components) if self.hybrid else set()
        # a component with events reports its own contact loss, located in time; others by monitors
        self._monitors = [m for m in flat.monitors if m[0].split(".")[0] not in owners]
        self._monitor = flat.function("monitors", [e for _, e, _ in self._monitors]) if self._monitors else None
        self._quad = quad
        self._driver: IdaDriver | None | bool = False      # False: not tried yet; None: unavailable
        self.engine = "casadi"            # what the last run integrated with: casadi (IDAS) | ida (roots)
        self.driver_note = ""             # why the root-finding engine is not used, if it is not

    def driver(self) -> IdaDriver | None:
        """IDA with root finding on every internal step (solver/ida.py), for a system with events:
        built and compiled (cached) on first use; None where SUNDIALS or a C compiler is missing
        (the run then checks its indicators at the output samples, saying so)."""
        if self._driver is False:
            t0 = _time.perf_counter()
            f = self.flat
            g = ca.vertcat(*[e for _, e, _ in f.zero_crossings])
            try:
                outs = ca.vertcat(*self._output_exprs) if self._output_exprs else None
                self._driver = IdaDriver(f.x, f.z, f.p, f.ode, f.alg, self._quad, g, outs)
            except Unavailable as err:
                self._driver, self.driver_note = None, str(err)
                warnings.warn(f"{err}: contact events are checked at the output samples only", RuntimeWarning,
                              stacklevel=3)
            self.setup_time += _time.perf_counter() - t0
        return self._driver

    def uses_driver(self) -> bool:
        """Whether runs locate events on IDA's steps (SolverOptions.engine): with "auto", systems with
        events that compile (jit), and every system whose modes switch routinely (Coulomb friction)."""
        engine = self.options.engine
        if engine == "idas" or self.hybrid is None:
            return False
        if engine == "ida":
            if self.driver() is None:
                raise RuntimeError(f"solver.engine = ida, but the IDA driver is unavailable: {self.driver_note}")
            return True
        return (self.options.jit or self.hybrid.frequent) and self.driver() is not None

    def _opts(self, **extra):
        o = self.options
        return {"abstol": o.abstol, "reltol": o.reltol, "max_num_steps": o.max_num_steps,
                "suppress_algebraic": o.suppress_algebraic, **extra}

    def integrator(self, dt: float, m: int, jit: bool | None = None, restart: bool = False,
                   wait: bool = False) -> ca.Function:
        """IDAS over m output intervals of length u_k dt (u_k = 1: dt, 2 dt, ..., m dt); built once,
        on compiled code (solver/cache.py) when jit, from the moment a background compile of the
        DAE has finished (wait: compile first on a cache miss).

        restart: for calls that start from a state mid-run. IDACalcIC there fails its line search
        (IDA_LINESEARCH_FAIL) when z is held to abstol 1e-12 at round-off; z is outside the error
        test anyway (suppress_algebraic), so its absolute tolerance is relaxed to 1e-8."""
        jit = self.options.jit if jit is None else jit
        key = (dt, m, jit, restart)
        t0 = _time.perf_counter()
        if key not in self._integrators:
            grid = [dt * k for k in range(1, m + 1)]
            opts = self._opts(calc_ic=True)
            if restart:
                nx, nz = self.flat.x.numel(), self.flat.z.numel()
                opts["abstolv"] = [self.options.abstol] * nx + [max(self.options.abstol, 1e-8)] * nz
            self._integrators[key] = build_integrator("plant", self.dae, 0.0, grid, opts, jit, wait=wait)
        else:
            self._integrators[key] = upgrade(self._integrators[key])
        self.setup_time += _time.perf_counter() - t0
        self.compiled = jit and is_compiled(self._integrators[key])   # for the summary
        return self._integrators[key]

    def run(self, x0, z0, p, t_end: float, n_out: int, on_contact_loss: str = "stop",
            progress=None, max_wall_time: float | None = None) -> Result:
        """Integrate from t = 0 to t_end with n_out samples (t = 0 included).

        Without `progress` one IDAS call covers the whole horizon; with it, segments of at most 1/50
        of the horizon, after each of which progress(t_done, t_end) is called. If IDAS fails, the
        rest is repeated in chunks to keep everything computed before the failure. A system with
        events runs on IDA with root finding (`driver`) where it can. max_wall_time [s]: the run
        ends as failed once it has used this much wall-clock time."""
        p = np.asarray(p, float)
        if self.uses_driver():
            return self._run_driver(x0, z0, p, t_end, n_out, on_contact_loss, progress, max_wall_time)
        self.engine = "casadi"
        dt = t_end / (n_out - 1)
        M = n_out - 1
        segment = max(1, math.ceil(M / 50))
        # one call for the horizon, unless progress is reported or modes switch routinely (friction):
        # then segments (see _Run). A hybrid system's integrators all restart mid-run (restart=True)
        frequent = self.hybrid is not None and self.hybrid.frequent
        cap = M if progress is None and not frequent else segment
        F = self.integrator(dt, cap, restart=self.hybrid is not None or cap < M)   # built (and compiled) once
        if frequent:          # the locating and the long-call integrators will be needed: build them now
            self.integrator(dt, 1, restart=True)
            if progress is None:
                self.integrator(dt, M, restart=True)
        setup_before = self.setup_time
        wall = _time.perf_counter()
        x0, z0 = np.asarray(x0, float), np.asarray(z0, float)
        start, events = {}, []
        if self.hybrid is not None:
            x0, z0, start = self.hybrid.initial(x0, z0, p)
        run = _Run(self, F, cap, dt, M, p, on_contact_loss, progress, t_end, segment)
        run.reach = 2 if frequent else M            # switches expected from the start: short calls first
        run.go(Point(0.0, x0, z0, np.zeros(len(self.quad_names))))
        X, Z, Q = (np.array(a) for a in (run.X, run.Z, run.Q))
        status, message, events = run.status, run.message, run.events
        if self._monitor is not None:
            status, message, X, Z, Q = self._check_monitors(X, Z, Q, p, dt, status, message, on_contact_loss)
        wall = _time.perf_counter() - wall - (self.setup_time - setup_before)   # lazy builds are setup
        result = self._result(X, Z, Q, p, dt, status, message, wall)
        result.events = events
        if self.hybrid is not None:
            last = {k: v[-1] for k, v in result.columns.items()} if len(result.time) else {}
            result.stats["contacts"] = contact_stats(self.hybrid, start, events, run.t_reached, last)
        return result

    def _run_driver(self, x0, z0, p, t_end, n_out, on_contact_loss, progress, max_wall_time) -> Result:
        self.engine = "ida"
        setup_before = self.setup_time
        wall = _time.perf_counter()
        x0, z0, start = self.hybrid.initial(np.asarray(x0, float), np.asarray(z0, float), p)
        run = SegmentRun(self._driver, self.hybrid, self.options, p, t_end, n_out, on_contact_loss, progress,
                         max_wall_time)
        run.go(x0, z0)
        X, Z, Q = run.samples()
        dt = t_end / (n_out - 1)
        status, message = run.status, run.message
        if self._monitor is not None:
            status, message, X, Z, Q = self._check_monitors(X, Z, Q, p, dt, status, message, on_contact_loss)
        for key, v in self._driver.read_counters().items():
            self._totals[key] = self._totals.get(key, 0) + v
        self.compiled = True
        wall = _time.perf_counter() - wall - (self.setup_time - setup_before)
        result = self._result(X, Z, Q, p, dt, status, message, wall, self._driver.outputs)
        result.events = run.events
        last = {k: v[-1] for k, v in result.columns.items()} if len(result.time) else {}
        result.stats["contacts"] = contact_stats(self.hybrid, start, run.events, run.t_reached, last)
        return result

    def _check_monitors(self, X, Z, Q, p, dt, status, message, on_contact_loss):
        event = self._first_event(X[1:], Z[1:], p)
        if event is not None:
            j, (name, _, what), value = event
            note = f"{what} at t = {(j + 1) * dt:.6g} s ({name} = {value:.3e})"
            if on_contact_loss == "stop":
                X, Z, Q = X[: j + 1], Z[: j + 1], Q[: j + 1]
                status, message = "contact_lost", note
            else:
                message = (message + "; " if message else "") + note + ", run continued as the scenario asks"
        return status, message, X, Z, Q

    def outputs_at(self, X, Z, p) -> np.ndarray:
        """The outputs (output_names) at n states, one mapped call: X n x nx, Z n x nz -> outputs x n."""
        n = X.shape[0]
        return np.array(self._outputs.map(n)(X.T, Z.T, p)).reshape(len(self.output_names), n)

    def integrands_at(self, X, Z, p) -> np.ndarray:
        """The quadratures' integrands (quad_names: work_in's power, the dissipation, ...) at n states,
        for integrating them over samples that did not come from this integrator (a co-simulation)."""
        if not hasattr(self, "_integrands"):
            self._integrands = self.flat.function("integrands", [self._quad])
        n = X.shape[0]
        return np.array(self._integrands.map(n)(X.T, Z.T, p)).reshape(len(self.quad_names), n)

    def _first_event(self, X, Z, p):
        """First sample at which a monitored expression (e.g. a contact force) is no longer > 0."""
        if self._monitor is None or not len(X):
            return None
        V = np.array(self._monitor.map(X.shape[0])(X.T, Z.T, p)).reshape(len(self._monitors), -1)
        bad = np.argwhere(~(V > 0))
        if bad.size == 0:
            return None
        i, j = bad[np.argmin(bad[:, 1])]
        return j, self._monitors[i], V[i, j]

    def _result(self, X, Z, Q, p, dt, status, message, wall, evaluate=None):
        """The Result of samples X, Z, Q; evaluate(X, Z, p) -> (outputs, rows) (default: CasADi's map)."""
        n = X.shape[0]
        t = dt * np.arange(n)
        cols = {"time": t}
        for k, name in enumerate(self.flat.x_names):
            cols[name] = X[:, k]
        for k, name in enumerate(self.flat.z_names):
            cols[name] = Z[:, k]
        for k, name in enumerate(self.quad_names):
            cols[name] = Q[:, k]
        if self._outputs is not None and n:
            out = evaluate(X, Z, p) if evaluate is not None else self.outputs_at(X, Z, p)
            for k, name in enumerate(self.output_names):
                cols[name] = out[k]
        return Result(t, cols, status, message, {"wall_time": wall, "setup_time": self.setup_time,
                                                 "solver": self.counters()}, p)

    # IDAS's counters over every integrator call of a run (for the summary): _tally wraps a call,
    # counters() reads and resets the totals
    _COUNTERS = {"steps": "nsteps", "function_evaluations": "nfevals", "jacobian_evaluations": "n_call_jacF",
                 "error_test_failures": "netfails", "nonlinear_failures": "nncfails",
                 "nonlinear_iterations": "nniters"}

    def _tally(self, F: ca.Function, **args):
        try:
            with held_stderr():            # CasADi's IDAS prints its failures' inputs to fd 2
                return F(**args)
        finally:
            stats = F.stats()
            for key, name in self._COUNTERS.items():
                self._totals[key] = self._totals.get(key, 0) + int(stats.get(name, 0))

    def counters(self) -> dict:
        """IDAS's counters summed over the calls since the last read (steps, evaluations, failures)
        and the tolerances; reading resets the totals."""
        o = self.options
        totals, self._totals = self._totals, {}
        return {**{k: totals.get(k, 0) for k in self._COUNTERS}, "reltol": o.reltol, "abstol": o.abstol,
                "max_num_steps": o.max_num_steps, "jit": o.jit, "compiled": self.compiled,
                "engine": self.engine}


CAREFUL_STEPS = 16   # sub-steps per output interval before careful stepping gives up
QUIET = 8    # clean segments after a switch before the rest of the horizon goes in one call again


class _Run:
    """One run's loop: integrate, check the indicators at the samples, locate, switch, restart.

    After a switch (and from the start when modes switch routinely) it advances by 2, 4, 8, ...
    output intervals up to segments of 1/50 of the horizon, so that a crossing wastes little
    integration in the old mode; after QUIET clean segments the rest goes in one call again (unless
    progress is reported)."""

    def __init__(self, sim: Simulator, F, cap, dt, M, p, on_contact_loss, progress, t_end, segment):
        self.sim, self.F, self.cap, self.dt, self.M, self.p = sim, F, cap, dt, M, p
        self.segment = segment
        self.on_contact_loss, self.progress, self.t_end = on_contact_loss, progress, t_end
        self.hybrid = sim.hybrid
        self.X, self.Z, self.Q, self.events = [], [], [], []
        self.status, self.message, self.t_reached = "ok", "", 0.0
        self.chunked = False
        self.quiet = 0             # clean segments since the last switch
        self.reach = M             # intervals per call: from 2 after a switch, doubling

    def _call(self, F, cap, point: Point, j: int, m: int):
        """From `point` through grid points j .. j+m-1 -> arrays (m, .) of x, z, q."""
        u = np.zeros(cap)
        u[0] = (j * self.dt - point.t) / self.dt
        u[1:m] = 1.0
        sol = self.sim._tally(F, x0=point.x, z0=point.z, p=self.p, u=u[None, :])
        X, Z, Q = (np.array(sol[k])[:, :m].T for k in ("xf", "zf", "qf"))
        if self.hybrid is not None:
            X = self.hybrid.snap(X)
        return X, Z, Q + point.q

    def _advance(self, point: Point, tau: float) -> Point:
        """The state tau after `point` (one restarted IDAS call)."""
        H = self.sim.integrator(self.dt, 1, restart=True)
        sol = self.sim._tally(H, x0=point.x, z0=point.z, p=self.p, u=tau / self.dt)
        return Point(point.t + tau, self.hybrid.snap(np.array(sol["xf"]).ravel()), np.array(sol["zf"]).ravel(),
                     np.array(sol["qf"]).ravel() + point.q)

    def go(self, point: Point):
        self.X, self.Z, self.Q = [point.x], [point.z], [point.q]
        j, same_instant, careful = 1, [], None
        while j <= self.M:
            m = min(self.cap, self.M - j + 1, self.reach)
            try:
                X, Z, Q = self._call(self.F, self.cap, point, j, m)
            except RuntimeError as err:
                if self.hybrid is not None:      # often the old mode run past a crossing: step with care
                    try:
                        (X, Z, Q, m), careful = self._careful(point, j, m)
                    except RuntimeError:
                        self._failed(point, j, m, err)
                        break
                elif self.chunked or self.cap <= 1:
                    self._failed(point, j, m, err)
                    break
                else:
                    if not self.message:
                        self.message = f"IDAS failed: {first_line(err)}"
                    self.chunked, self.cap = True, max(1, self.M // 50)          # go on in small chunks
                    self.F = self.sim.integrator(self.dt, self.cap, jit=False, restart=True)
                    continue
            if careful is None and self.hybrid is not None and m:
                careful = self._first_crossing(point, j, X, Z, Q)
            crossing, careful = careful, None
            if crossing is None:
                self._keep(X, Z, Q)
                j += m
                point = Point((j - 1) * self.dt, X[-1], Z[-1], Q[-1])
                self.t_reached = point.t
                self.quiet += 1
                self.reach *= 2
                if self.quiet >= QUIET and self.cap < self.M and self.progress is None and not self.chunked:
                    self.cap, self.reach = self.M, self.M
                    self.F = self.sim.integrator(self.dt, self.M, restart=True)
                if self.progress is not None:
                    self.progress(point.t, self.t_end)
                continue
            c, hit, k = crossing
            self._keep(X[:c], Z[:c], Q[:c])
            j += c
            try:
                x, z, event = self.hybrid.switch(k, hit.t, hit.x, hit.z, self.p)
            except Exception as err:           # noqa: BLE001 - a failed re-initialisation ends the run here
                self.status, self.message = "failed", f"mode switch at t = {hit.t:.9g} s failed: {err}"
                break
            self.events.append(event)
            self.t_reached = hit.t
            same_instant = [e for e in same_instant if abs(e["time"] - hit.t) < 1e-12] + [event]
            if len(same_instant) > ZENO_LIMIT:
                self.status = "failed"
                self.message = (f"contact modes chatter at t = {hit.t:.9g} s ({event['component']}: "
                                f"{', '.join(e['after'] for e in same_instant)}): no consistent mode")
                break
            if event["after"] == "separated" and event["before"] != "separated":
                note = f"contact lost at t = {hit.t:.9g} s ({event['component']} separated)"
                if self.on_contact_loss == "stop":
                    self.status, self.message = "contact_lost", note
                    break
                if "contact lost" not in self.message:
                    self.message = (self.message + "; " if self.message else "") + note + \
                        ", run continued as the scenario asks"
            point = Point(hit.t, x, z, hit.q)
            self.quiet, self.reach = 0, 2
            if self.cap > self.segment and not self.chunked:      # after a switch: segments
                self.cap, self.F = self.segment, self.sim.integrator(self.dt, self.segment, restart=True)
            if self.progress is not None:
                self.progress(point.t, self.t_end)
        if self.status == "ok":
            self.t_reached = self.M * self.dt

    def _failed(self, point: Point, j: int, m: int, err):
        self.status = "failed"
        self.message = (f"IDAS failed between t = {point.t:.6g} s and t = {(j + m - 1) * self.dt:.6g} s: "
                        f"{first_line(err)}")

    def _careful(self, point: Point, j: int, m: int):
        """After a failed call (often the old mode run far past a crossing): grid point by grid point,
        halving a step that fails, until a sub-step's indicators turn negative; that crossing is
        located between the last two sub-steps. -> X, Z, Q (clean grid samples), rows, crossing."""
        X, Z, Q = [], [], []
        here = point
        for i in range(m):
            target = (j + i) * self.dt
            substeps = 0
            while here.t < target:
                tau = target - here.t
                substeps += 1
                while True:
                    try:
                        nxt = self._advance(here, tau)
                        break
                    except RuntimeError:
                        tau /= 2
                        if tau < self.dt / 1024 or substeps > CAREFUL_STEPS:   # a genuine failure
                            raise
                g_next = self.hybrid.values(nxt.x, nxt.z, self.p)
                if (g_next < 0).any():
                    g_here = self.hybrid.values(here.x, here.z, self.p)
                    best = None
                    for k in np.flatnonzero(g_next < 0):
                        hit, _ = locate(self._indicator(k), self._advance, here, nxt, float(g_here[k]),
                                        float(g_next[k]))
                        if best is None or hit.t < best[1].t:
                            best = (len(X), hit, int(k))
                    return self._rows(X, Z, Q), best
                here = nxt if tau < target - here.t else Point(target, nxt.x, nxt.z, nxt.q)
            X.append(here.x), Z.append(here.z), Q.append(here.q)
        return self._rows(X, Z, Q), None

    def _indicator(self, k: int):
        """g(point): indicator k at a point (what `locate` brackets)."""
        return lambda pt: float(self.hybrid.values(pt.x, pt.z, self.p)[k])

    def _rows(self, X, Z, Q):
        n = self.sim.flat
        return (np.array(X).reshape(-1, n.x.numel()), np.array(Z).reshape(-1, n.z.numel()),
                np.array(Q).reshape(-1, len(self.sim.quad_names)), len(X))

    def _keep(self, X, Z, Q):
        self.X += list(X)
        self.Z += list(Z)
        self.Q += list(Q)

    def _first_crossing(self, point: Point, j: int, X, Z, Q):
        """-> (number of samples before the crossing, the point just past it, indicator index) or None."""
        h = self.hybrid
        V = h.values_at(X, Z, self.p)
        bad = np.argwhere(V < 0)
        if bad.size == 0:
            return None
        c = int(bad[:, 1].min())
        if c == 0:
            left, g_left_all = point, h.values(point.x, point.z, self.p)
        else:
            left = Point((j + c - 1) * self.dt, X[c - 1], Z[c - 1], Q[c - 1])
            g_left_all = V[:, c - 1]
        right = Point((j + c) * self.dt, X[c], Z[c], Q[c])
        candidates = np.flatnonzero(V[:, c] < 0)
        share = [max(g_left_all[k], 0) / (max(g_left_all[k], 0) - V[k, c]) for k in candidates]
        best = None
        for k in candidates[np.argsort(share)]:         # the likely first crossing first
            g = self._indicator(k)
            end, g_end = right, float(V[k, c])
            if best is not None:                         # it must cross before the one found
                g_end = g(best[1])
                if g_end >= 0:
                    continue
                end = best[1]
            hit, _ = locate(g, self._advance, left, end, float(g_left_all[k]), g_end)
            if best is None or hit.t < best[1].t:
                best = (c, hit, int(k))
        return best


# SUNDIALS' return codes in CasADi's messages, said in words (the source path of CasADi's C++ dropped)
SUNDIALS_REASONS = {
    "IDA_ERR_FAIL": "the error test failed repeatedly (the state changes faster than the smallest step "
                    "resolves: a diverging or unstable step)",
    "IDA_CONV_FAIL": "Newton's iteration failed to converge repeatedly",
    "IDA_TOO_MUCH_WORK": "more than max_num_steps internal steps",
    "IDA_LSETUP_FAIL": "the Newton matrix could not be factorised (singular)",
    "IDA_LSOLVE_FAIL": "the linear solve failed (a singular Newton matrix)",
    "IDA_RES_FAIL": "the residual could not be evaluated (not finite)",
    "IDA_REP_RES_ERR": "the residual was repeatedly not finite",
}


def first_line(err) -> str:
    """The one line of a CasADi / SUNDIALS error a user can act on, without CasADi's source paths."""
    text = str(err)
    for code, reason in SUNDIALS_REASONS.items():
        if f'"{code}"' in text or f"'{code}'" in text:
            return f"{reason} (SUNDIALS {code})"
    lines = [l.strip() for l in text.splitlines() if l.strip()]
    useful = [l for l in lines if "IDAS" in l or "idas" in l or "at t" in l]
    line = (useful or lines or ["unknown error"])[-1]
    return re.sub(r"\.\.\./casadi/\S+:\d+:\s*", "", line)[:300]
