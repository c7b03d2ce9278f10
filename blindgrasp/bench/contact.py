"""Benchmark (not a test): paper_2d with Coulomb contacts (mu = 1.0) against the rolling run, same process.

    python -m blindgrasp.bench.contact [--mu 1.0] [--repeat 5] [--stop T]

For each contact model the compile cache is warmed first by its reference run (Prepared.simulate, the
code path of `blindgrasp run`: it compiles or loads the integrators it needs); then `repeat`
interleaved pairs rolling / Coulomb, each run checked (bench_check: compiled, reached T, theta(T)
the reference's) before anything is printed. Printed per model: the one-time setup (build, flatten,
integrators compiled or loaded), the integration wall time (Result.stats["wall_time"]: the IDAS
calls, the event location and the mode switches; min and median), the number of switches; and the
ratio Coulomb / rolling of the pairs, min and median. Then the Coulomb run at 0.5 ms output against
5 ms: refused unless it switches at the same times (1e-9 s) and ends at the same theta(T) (1e-8 rad);
the ratio of their integration times from interleaved pairs.
"""
from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from blindgrasp.bench.check import Refused, check_simulated, pairs, ratio, refusing, warm

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "paper_2d.yaml"


def coulomb(mu):
    return [f"components.{tip}.{key}={value}" for tip in ("tip1", "tip2")
            for key, value in (("contact", "coulomb"), ("mu_s", mu), ("mu_k", mu))]


class Model:
    """One contact model: prepared and warmed, its reference run, its timed runs (checked)."""

    def __init__(self, label, overrides):
        self.label = label
        self.prepared, self.first, self.ref, seconds = warm(SCENARIO, overrides, label)
        self.setup = seconds - self.first.stats["wall_time"]
        self.walls = []

    def __call__(self) -> float:
        r = self.prepared.simulate()
        check_simulated(self.ref, self.label, r, compiled=self.prepared.problem.solver.jit or None)
        self.walls.append(r.stats["wall_time"])
        return r.stats["wall_time"]


@refusing
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mu", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=5, help="interleaved pairs (default 5)")
    ap.add_argument("--stop", type=float, help="horizon [s] (default: the scenario's)")
    args = ap.parse_args(argv)
    stop = [f"simulation.stop_time={args.stop}"] if args.stop else []
    rolling = Model("rolling", stop)
    slipping = Model(f"coulomb mu={args.mu:g}", stop + coulomb(args.mu))
    t_rolling, t_coulomb = pairs(rolling, slipping, args.repeat)
    print(f"checked: every run timed reached {rolling.ref.stop_time:g} s compiled with its model's theta(T) "
          f"(rolling {rolling.ref.theta:.10g}, coulomb {slipping.ref.theta:.10g} rad)")
    for m in (rolling, slipping):
        print(f"{m.label:18} setup {m.setup:7.2f} s   integrate {min(m.walls) * 1e3:8.1f} ms "
              f"(median {statistics.median(m.walls) * 1e3:8.1f})   {len(m.first.events)} switches   "
              f"status {m.first.status}")
    print(f"ratio coulomb / rolling: {ratio(t_coulomb, t_rolling)} (issue 13: <= 2x)")
    # the output interval: the same run (events on IDA's steps, samples interpolated), the same cost
    fine = Model(f"coulomb mu={args.mu:g} at 0.5 ms", stop + coulomb(args.mu) + ["simulation.output_interval=0.0005"])
    switches = [[(e["component"], e["after"], e["time"]) for e in m.first.events] for m in (slipping, fine)]
    if [s[:2] for s in switches[0]] != [s[:2] for s in switches[1]] or \
            max((abs(a[2] - b[2]) for a, b in zip(*switches)), default=0.0) > 1e-9 or abs(fine.ref.theta - slipping.ref.theta) > 1e-8:
        raise Refused(f"the coulomb run depends on the output interval (switches {switches}, "
                      f"theta {slipping.ref.theta!r} at 5 ms against {fine.ref.theta!r} at 0.5 ms)")
    t_fine, t_coarse = pairs(fine, slipping, args.repeat)
    print(f"coulomb at 0.5 ms output: the same {len(switches[1])} switches (to 1e-9 s) and theta(T) "
          f"(differs by {abs(fine.ref.theta - slipping.ref.theta):.2g} rad); integrate {min(fine.walls) * 1e3:.1f} ms "
          f"(median {statistics.median(fine.walls) * 1e3:.1f})")
    print(f"ratio 0.5 ms / 5 ms output: {ratio(t_fine, t_coarse)} (issue 13: within 20 %)")


if __name__ == "__main__":
    main()
