"""Benchmark (not a test): contact events independent of the output interval (issue 13's mu table).

    python -m blindgrasp.bench.events [--mu 0.80 0.95 0.01] [--outputs 0.005 0.001 0.0001] [--stop 6]

paper_2d_friction with mu_s = mu_k = mu on both tips, for every mu and every output interval: the
number of mode switches, theta(T), and tip 1's slip episodes after its first re-stick (the short
second slip that sample-only checks lost at 5 ms). Refuses (exit 3) unless, per mu, every output
interval gives the same switches (tip, before, after) with times within 1e-9 s and theta(T) within
1e-8 rad of the finest; prints the table otherwise.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from blindgrasp.bench.check import Refused, refusing
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "paper_2d_friction.yaml"
EVENT_TIME = 1e-9        # [s] the event search locates to 1e-10 s
THETA = 1e-8             # [rad] issue 13's bound across the output intervals


def run(mu: float, dt: float, stop: float):
    """One run -> (switches [(time, tip, before, after)], theta(T), wall seconds, outcome)."""
    sets = [f"components.tip{i}.{k}={mu!r}" for i in (1, 2) for k in ("mu_s", "mu_k")]
    pr = prepare(Scenario.load(SCENARIO, [*sets, f"simulation.stop_time={stop}", f"simulation.output_interval={dt}"]))
    t0 = time.perf_counter()
    r = pr.simulate()
    wall = time.perf_counter() - t0
    switches = [(e["time"], e["component"], e["before"], e["after"]) for e in r.events]
    return switches, float(r["object.theta"][-1]), wall, r.status


def second_slips(switches) -> list[tuple[float, float]]:
    """tip1's slip episodes after its first slip ended: [(start, end)]."""
    episodes, start, seen_stick = [], None, False
    for t, tip, before, after in switches:
        if tip != "tip1":
            continue
        if after == "slip" and seen_stick:
            start = t
        elif before == "slip":
            if start is not None:
                episodes.append((start, t))
                start = None
            seen_stick = True
    return episodes


@refusing
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mu", nargs=3, type=float, default=[0.80, 0.95, 0.01], metavar=("FROM", "TO", "STEP"))
    ap.add_argument("--outputs", nargs="+", type=float, default=[0.005, 0.001, 0.0001])
    ap.add_argument("--stop", type=float, default=6.0)
    args = ap.parse_args(argv)
    lo, hi, step = args.mu
    mus = [round(lo + k * step, 10) for k in range(int(round((hi - lo) / step)) + 1)]
    run(mus[0], args.outputs[0], 0.01)                       # warm the compile cache (not timed)
    bad, rows = [], []
    for mu in mus:
        got = {dt: run(mu, dt, args.stop) for dt in args.outputs}
        finest = got[min(args.outputs)]
        for dt, (sw, theta, wall, status) in got.items():
            same = [s[1:] for s in sw] == [s[1:] for s in finest[0]] and \
                np.allclose([s[0] for s in sw], [s[0] for s in finest[0]], rtol=0, atol=EVENT_TIME)
            if not same or abs(theta - finest[1]) > THETA:
                bad.append(f"mu = {mu}, output {dt} s: {len(sw)} switches against {len(finest[0])}, "
                           f"theta differs by {abs(theta - finest[1]):.3g} rad")
        slips = second_slips(got[max(args.outputs)][0])
        shown = ", ".join(f"{a * 1e3:.3f}-{b * 1e3:.3f} ms" for a, b in slips) or "none"
        rows.append((mu, [len(got[dt][0]) for dt in args.outputs], finest[1],
                     max(abs(got[dt][1] - finest[1]) for dt in args.outputs),
                     [got[dt][2] for dt in args.outputs], shown, finest[3]))
    if bad:
        raise Refused("the result depends on the output interval:\n  " + "\n  ".join(bad))
    outs = " / ".join(f"{dt * 1e3:g} ms" for dt in args.outputs)
    print(f"paper_2d_friction, mu_s = mu_k = mu on both tips, T = {args.stop} s; output {outs}")
    print(f"{'mu':>5} {'switches':>12} {'theta(T) [rad]':>18} {'max dtheta':>11} {'wall [s]':>20}  "
          f"tip1 slips after its first re-stick (at {max(args.outputs) * 1e3:g} ms)  outcome")
    for mu, counts, theta, dth, walls, shown, status in rows:
        print(f"{mu:5.2f} {'/'.join(map(str, counts)):>12} {theta:18.12f} {dth:11.2g} "
              f"{'/'.join(f'{w:.2f}' for w in walls):>20}  {shown}  {status}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
