"""Wall time of the three 3-D scenarios of Sec. VI: the whole `blindgrasp run`, and its integration.

For each scenario (default paper_3d, paper_3d_card, paper_3d_card_stiff) one warm-up run fills a
compile cache of the bench's own (and the bench waits for the background compile to finish), then
`--repeat` runs of the real command in a subprocess (interpreter start, imports, setup, loading the
compiled DAE, integration, result files: what a user waits for), warm cache. Printed per scenario,
medians: the command's wall time, the integration alone (summary.json: timing.integrate), each as a
ratio to the simulated horizon (< 1: faster than real time), the judged outcome, and IDAS's
statistics of the run (steps, Newton iterations, error-test and convergence failures). Checked
before anything is printed: every run timed ended at the theta(T) of the scenario simulated in this
process as `blindgrasp run` does it (Prepared.simulate), to that run's tolerance; otherwise the bench
refuses (exit 3).

    python -m blindgrasp.bench.run3d [SCENARIO ...] [--repeat N]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import tempfile
from pathlib import Path

from ..report import EXIT_CODES
from ..runner import prepare
from ..scenario import Scenario
from .check import Reference, refusing, tolerance
from .run import COMMAND, timed as run_timed, wait_for_compile

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
DEFAULT = [SCENARIOS / f"{name}.yaml" for name in ("paper_3d", "paper_3d_card", "paper_3d_card_stiff")]


def timed(cmd, env) -> float:
    """Wall seconds of one command (bench_run.timed); any judged outcome is a measurement (the stiff
    card may lose contact), bad input (exit 2) ends the bench."""
    return run_timed(cmd, env, ok=tuple(EXIT_CODES.values()))[0]


def reference(scenario: Path) -> Reference:
    """theta(T) of the scenario as `blindgrasp run` computes it (in this process), and its tolerance."""
    prepared = prepare(Scenario.load(scenario))
    result = prepared.simulate()
    o = prepared.problem.solver
    return Reference(prepared.problem.name, prepared.problem.stop_time, float(result.columns["theta"][-1]),
                     tolerance(result, o.reltol, o.abstol, "theta"), "the in-process run's")


def checked(summary: dict, ref: Reference, what: str):
    """Refused unless the run timed ended at the reference's theta(T) (Reference.check)."""
    final = (summary.get("final") or {}).get("theta")
    ref.check(what, math.nan if final is None else final)


def measure(scenario: Path, repeat: int, work: Path) -> dict:
    """Medians over `repeat` warm runs of one scenario (each checked against the in-process
    reference), and the last run's summary."""
    ref = reference(scenario)
    env = {**os.environ, "BLINDGRASP_CACHE_DIR": str(work / "cache")}
    out = work / scenario.stem
    timed([*COMMAND, str(scenario), "-o", str(out), "--no-progress"], env)              # warm-up
    first = json.loads((out / "summary.json").read_text())
    if first["solver"].get("jit") and not first["solver"].get("compiled"):
        wait_for_compile(work / "cache")
    walls, integrate, summary = [], [], first
    for _ in range(repeat):
        wall = timed([*COMMAND, str(scenario), "-o", str(out), "--no-progress"], env)
        summary = json.loads((out / "summary.json").read_text())
        checked(summary, ref, f"{scenario.stem}, run {len(walls) + 1}")
        walls.append(wall)
        integrate.append(summary["timing"]["integrate"])
    horizon = summary["horizon"]["stop_time"]
    return {"ref": ref, "wall": statistics.median(walls), "walls": walls, "integrate": statistics.median(integrate),
            "horizon": horizon, "reached": summary["horizon"]["reached"], "outcome": summary["outcome"],
            "solver": summary["solver"]}


@refusing
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", type=Path, default=DEFAULT)
    ap.add_argument("--repeat", type=int, default=3, help="warm runs per scenario (median reported)")
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="bench-3d-"))
    rows = [(sc.stem, measure(sc, args.repeat, work)) for sc in args.scenarios]
    print("checked: every run timed ended at theta(T) of the scenario simulated in this process ("
          + ", ".join(f"{name} {m['ref'].theta:.11g} rad to {m['ref'].tol:.1e}" for name, m in rows) + ")")
    print(f"blindgrasp run SCENARIO -o DIR, warm cache, median of {args.repeat} (subprocesses; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
    head = (f"  {'scenario':22s}{'horizon':>9s}{'run':>9s}{'run/real':>10s}{'integrate':>11s}{'int/real':>10s}"
            f"{'steps':>9s}{'Newton':>9s}{'err.fail':>9s}{'conv.fail':>10s}  {'compiled':9s} outcome")
    print(head)
    for name, m in rows:
        s = m["solver"]
        print(f"  {name:22s}{m['horizon']:8.4g}s{m['wall']:8.2f}s{m['wall'] / m['horizon']:10.3f}"
              f"{m['integrate']:10.2f}s{m['integrate'] / m['horizon']:10.3f}{s.get('steps', 0):9d}"
              f"{s.get('nonlinear_iterations', 0):9d}{s.get('error_test_failures', 0):9d}"
              f"{s.get('nonlinear_failures', 0):10d}  {str(s.get('compiled')):9s} {m['outcome']}"
              + ("" if m["reached"] >= m["horizon"] else f" (stopped at {m['reached']:.4g} s)"))
    print("  runs [s]: " + "; ".join(f"{name} {', '.join(f'{w:.2f}' for w in m['walls'])}" for name, m in rows))


if __name__ == "__main__":
    main()
