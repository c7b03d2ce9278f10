"""Sweep throughput and the per-case overhead beyond the simulation, for paper_2d.

One grid of cases (both tips' k against the object's mass, the paper's own 5 s horizon; the compile
cache warm: a first, unmeasured sweep loads or compiles the DAE) run through Sweep.run on a process
pool of 1 and of 2 workers and on a Dask LocalCluster of 2, interleaved (1, 2, dask, 1, 2, dask, ...)
so that the other agents' load on the shared cores falls on all alike; min and median of each.

  rate        cases per minute in the steady state: (cases - 1) / (time between the first and the
              last finished case); `whole` adds the checks, the workers' start and the first case
  scaling     rate(2) / (2 rate(1))
  overhead    per case, what is not the simulation: workers x steady time / cases - the mean
              simulation, absolute and relative to it. "run": the simulation is Prepared.simulate
              (consistent initial state, integration, events, outputs: what `blindgrasp run` pays
              too), so the overhead is the sweep's (judging, metrics, the pool's round trip, the
              driver's journal); "ida": the simulation is IDA's integration alone (timing.integrate)

    python -m blindgrasp.bench.sweep [--n 4] [--repeat 3] [--stop-time 5] [--scenario FILE] [--modes "pool 1" ...]
"""
from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

from blindgrasp.bench.check import Reference, refusing, tolerance
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.sweep import Sweep
from blindgrasp.sweep.executors import DaskExecutor, PoolExecutor

PAPER = Path(__file__).resolve().parents[2] / "scenarios" / "paper_2d.yaml"


class Clock:
    """A progress callback recording when each case finished."""

    def __init__(self):
        self.times, self.resumed, self.failed = [], 0, 0

    def __call__(self, row, resumed=False):
        self.times.append(time.perf_counter())
        self.failed += row.get("outcome") == "failed"

    def close(self):
        pass


def references(scenario: str, stop_time: float, rows) -> dict:
    """(k, M) -> (theta(T), tolerance) of each case as `blindgrasp run --set ...` computes it (its
    own Scenario.load and prepare), the tolerance from its steps (bench_check.tolerance)."""
    refs = {}
    for r in rows:
        sets = [f"simulation.stop_time={stop_time}", f"components.tip1.k={r['k']!r}",
                f"components.tip2.k={r['k']!r}", f"components.object.M={r['object.M']!r}"]
        prepared = prepare(Scenario.load(scenario, sets))
        result = prepared.simulate()
        o = prepared.problem.solver
        refs[(r["k"], r["object.M"])] = Reference(prepared.problem.name, prepared.problem.stop_time,
                                                  float(result["object.theta"][-1]),
                                                  tolerance(result, o.reltol, o.abstol))
    return refs


def check(label: str, rows, refs: dict):
    """Refused unless every case of the sweep ended at its reference's theta(T) (Reference.check)."""
    for r in rows:
        theta = math.nan if r["final_theta"] is None else r["final_theta"]
        refs[(r["k"], r["object.M"])].check(f"{label}: case k = {r['k']:g}, M = {r['object.M']:g}", theta)


def measure(path: Path, make, workers: int, tmp: Path, label: str = "", refs: dict | None = None) -> dict:
    sweep = Sweep.load(path)
    clock = Clock()
    t0 = time.perf_counter()
    table = sweep.run(make(), tmp / f"run{time.monotonic_ns()}", progress=clock)
    whole = time.perf_counter() - t0
    rows = table.to_pylist()
    if refs is not None:
        check(label, rows, refs)
    n = len(rows)
    steady = clock.times[-1] - clock.times[0]
    per_case = workers * steady / (n - 1)
    ida = statistics.mean(r["sim_time"] for r in rows if r["sim_time"] is not None)
    run = statistics.mean(r["simulate_time"] for r in rows if r["simulate_time"] is not None)
    return {"rate": 60 * (n - 1) / steady, "whole": 60 * n / whole, "ida": ida, "run": run,
            "over_run": per_case - run, "rel_run": (per_case - run) / run, "rel_ida": (per_case - ida) / ida,
            "failed": clock.failed}


@refusing
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10, help="values per axis (n x n cases, default 10: with fewer the "
                    "start and the tail of a pool weigh in the steady rate)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--stop-time", type=float, default=5.0, help="horizon [s] (default: paper_2d's 5 s)")
    ap.add_argument("--scenario", default=str(PAPER), help="base scenario (default scenarios/paper_2d.yaml)")
    ap.add_argument("--modes", nargs="*", default=["pool 1", "pool 2", "dask 2"])
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        tmp = Path(tmp)
        path = tmp / "bench.yaml"
        path.write_text(f"name: bench_sweep\nextends: {Path(args.scenario).resolve()}\nset: {{simulation.stop_time: {args.stop_time}}}\n"
                        f"axes:\n  k: {{linked: [tip1.k, tip2.k], log: [1.0e5, 1.0e6], n: {args.n}}}\n"
                        f"  object.M: {{lin: [0.03, 0.05], n: {args.n}}}\n")
        modes = {"pool 1": (lambda: PoolExecutor(1), 1), "pool 2": (lambda: PoolExecutor(2), 2),
                 "dask 2": (lambda: DaskExecutor(local_workers=2), 2)}
        modes = {m: modes[m] for m in args.modes}
        warm = Sweep.load(path).run(PoolExecutor(2), tmp / "warm")      # the compile cache warm
        refs = references(args.scenario, args.stop_time, warm.to_pylist())
        got = {m: [] for m in modes}
        for _ in range(args.repeat):
            for m, (make, w) in modes.items():
                got[m].append(measure(path, make, w, tmp, m, refs))
        print(f"checked: every case of every timed sweep ended at blindgrasp run's theta({args.stop_time:g} s) "
              f"(its own Scenario.load per case, to the run's tolerance)")
        print(f"{Path(args.scenario).stem}, {args.n * args.n} cases of {args.stop_time:g} s, {args.repeat} interleaved repeats "
              "(min / median)")
        print(f"{'':8} {'cases/min':>17} {'whole':>15} {'ida ms':>13} {'run ms':>13} {'overhead ms':>13} "
              f"{'% of run':>13} {'% of ida':>13}")
        for m, rs in got.items():
            def mm(key, scale=1.0, fmt="{:.1f}"):
                vals = sorted(r[key] * scale for r in rs)
                return f"{fmt.format(vals[0])} / {fmt.format(statistics.median(vals))}"
            print(f"{m:8} {mm('rate'):>17} {mm('whole'):>15} {mm('ida', 1e3):>13} {mm('run', 1e3):>13} "
                  f"{mm('over_run', 1e3):>13} {mm('rel_run', 100):>13} {mm('rel_ida', 100):>13}")
        if "pool 1" in got and "pool 2" in got:
            r1 = statistics.median(r["rate"] for r in got["pool 1"])
            r2 = statistics.median(r["rate"] for r in got["pool 2"])
            print(f"scaling 1 -> 2 workers (medians): {r2 / (2 * r1):.0%}")


if __name__ == "__main__":
    main()
