"""What every benchmark does before it prints a figure.

1. Warm the compile cache (compile, or load, the DAE before anything is timed) and say so: a run
   timed on a cold cache measures CasADi's virtual machine, not the compiled code.
2. Take the reference from the code path `blindgrasp run` uses (runner.prepare(...).simulate()).
3. Check that each timed run integrated that trajectory: theta at the end equal to the reference's
   to the run's tolerance. A benchmark that could time a system that never moves (as the raw
   integrator with u = 0 does: 22 steps, end state = start) refuses to print instead.
4. Ratios from interleaved pairs (both runs of a pair see the same load), min and median.
"""
from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import numpy as np

from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver import cache

EXIT_REFUSED = 3


class Refused(Exception):
    """What a benchmark timed is not blindgrasp run's trajectory: no figure is printed."""


@dataclass
class Reference:
    """blindgrasp run's trajectory of a scenario: theta(T) and the tolerance it is compared to."""

    name: str
    stop_time: float
    theta: float                 # object.theta at stop_time
    tol: float                   # |theta - reference| allowed
    whose: str = "blindgrasp run's"

    def check(self, label: str, theta: float, tol: float | None = None):
        """Refused unless theta (at stop_time, of what `label` timed) is the reference's."""
        tol = self.tol if tol is None else tol
        if not abs(theta - self.theta) <= tol:
            raise Refused(f"{label}: theta({self.stop_time:g} s) = {theta:.12g}, {self.whose} "
                          f"{self.theta:.12g} (|difference| {abs(theta - self.theta):.2e} > {tol:.1e}): "
                          "it did not integrate the scenario's trajectory; no figure is printed")


def tolerance(result, reltol: float, abstol: float, column: str = "object.theta") -> float:
    """The run's tolerance on theta(T): IDAS holds each step's local error in theta to
    reltol |theta| + abstol; over the run's steps (Result.stats) the global error stays below their
    sum, taken at the largest |theta| of the run. Two runs of one integrator on the same input agree
    to the last bit; another integrator (Radau) at the same tolerances differs by its global error."""
    steps = max(int(result.stats.get("solver", {}).get("steps", 0)), 1)
    theta = result.columns[column]
    return steps * (reltol * float(np.max(np.abs(theta))) + abstol)


def warm(path, overrides=(), label="") -> tuple:
    """(Prepared, Result, Reference, seconds): the scenario prepared as `blindgrasp run` does, its
    DAE compiled (or loaded) before the first run, and that run as the reference."""
    cache.BACKGROUND = False          # a miss compiles now instead of running on the VM
    before = dict(cache.stats)
    t0 = time.perf_counter()
    prepared = prepare(Scenario.load(path, list(overrides)))
    result = prepared.simulate()
    seconds = time.perf_counter() - t0
    done = {k: cache.stats[k] - before[k] for k in ("hits", "compiles")}
    compiled = result.stats["solver"]["compiled"]
    print(f"warming the compile cache{' for ' + label if label else ''} ({cache.cache_dir()}): "
          f"{done['compiles']} compiled, {done['hits']} loaded, {seconds:.1f} s with the reference run"
          + ("" if compiled or not prepared.problem.solver.jit else " (NOT compiled: the runs timed are the VM's)"),
          flush=True)
    if result.status != "ok":
        raise Refused(f"{prepared.problem.name}: the reference run ended {result.status}: {result.message}")
    o = prepared.problem.solver
    ref = Reference(prepared.problem.name, prepared.problem.stop_time, float(result.columns["object.theta"][-1]),
                    tolerance(result, o.reltol, o.abstol))
    return prepared, result, ref, seconds


def check_simulated(ref: Reference, label: str, result, compiled: bool | None = None):
    """A timed Prepared.simulate(): reached the stop time, on compiled code if asked, the reference's
    theta(T) to the last bit's round-off (the same code path)."""
    if result.status != "ok" or abs(result.time[-1] - ref.stop_time) > 1e-9 * ref.stop_time:
        raise Refused(f"{label}: ended {result.status} at t = {result.time[-1]:g} s ({result.message})")
    if compiled is not None and result.stats["solver"]["compiled"] != compiled:
        raise Refused(f"{label}: ran {'on the VM' if compiled else 'compiled'}, "
                      f"not {'compiled' if compiled else 'on the VM'} as timed")
    ref.check(label, float(result.columns["object.theta"][-1]))


def pairs(a, b, n: int) -> tuple[list[float], list[float]]:
    """n interleaved pairs of calls a(), b() (the order alternating, so a drift in load favours
    neither); each call returns its seconds. -> (times of a, times of b)."""
    ta, tb = [], []
    for k in range(n):
        if k % 2:
            tb.append(b())
            ta.append(a())
        else:
            ta.append(a())
            tb.append(b())
    return ta, tb


def ratio(num: list[float], den: list[float]) -> str:
    """'min 2.28x, median 2.41x (5 interleaved pairs)' of num / den pair by pair."""
    r = [x / y for x, y in zip(num, den)]
    return f"min {min(r):.2f}x, median {statistics.median(r):.2f}x ({len(r)} interleaved pairs)"


def refusing(main):
    """Run a benchmark's main: a Refused ends it with its reason on stderr and EXIT_REFUSED."""
    import sys

    def run(argv=None):
        try:
            return main(argv)
        except Refused as err:
            print(f"benchmark refused: {err}", file=sys.stderr)
            raise SystemExit(EXIT_REFUSED) from None
    return run
