"""Wall time of the whole `blindgrasp run SCENARIO -o DIR`: cold cache, warm cache, jit=false.

Every figure is a subprocess of the real command (interpreter start, imports, setup, compile or
load, integration, result files, figures: what a user waits for), measured in this one process:
  cold   a fresh, empty compile cache (the compile starts in the background; the bench waits for it
         to finish before the next measurement, so that it does not steal the CPU of another)
  warm   the same cache again: the compiled DAE is loaded
  nojit  `--set solver.jit=false`: CasADi's SX virtual machine, no compiler
  plots  warm, with `--plots` (the figures are optional: a plain run writes none)
and the ratios warm/nojit and cold/nojit (targets: warm <= 1.5 s; cold / nojit <= 1). The breakdown
runs the command's steps one by one in a fresh interpreter per mode; last, the CSV writer against
the row-wise csv.writer it replaced.

    python -m blindgrasp.bench.run [SCENARIO] [--repeat N]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT = Path(__file__).resolve().parents[2] / "scenarios" / "paper_2d.yaml"
_SCRIPT = Path(sys.executable).with_name("blindgrasp")       # the console script a user runs
COMMAND = [str(_SCRIPT) if _SCRIPT.exists() else sys.executable, *([] if _SCRIPT.exists() else ["-m", "blindgrasp.cli"]),
           "run"]


MODES = [("cold", [], "cold cache (compiles in background)"), ("warm", [], "warm cache (loads the .so)"),
         ("nojit", ["--set", "solver.jit=false"], "solver.jit=false (SX VM)"),
         ("plots", ["--plots"], "warm cache, --plots (fig4, joints)")]


def timed(cmd, env, ok=(0, 1)) -> tuple[float, float]:
    """(wall, CPU) seconds of one command; CPU (user + sys) is what load from others cannot inflate
    much. A background compile is not the command's child and is in neither. An exit code not in
    `ok` (default: 0, or 1 for a judged outcome other than success) ends the bench."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in ok:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}")
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def wait_for_compile(cache: Path, timeout: float = 300.0):
    deadline = time.monotonic() + timeout
    while (not any(cache.glob("*.json")) or any(cache.glob("*.lock"))) and time.monotonic() < deadline:
        time.sleep(0.05)


def phases(scenario: str, overrides: list[str]) -> dict:
    """The command's steps (blindgrasp.report.run) timed one by one, in a fresh interpreter: imports
    are cold. `plots` is what `--plots` adds (fig4.png, joints.png)."""
    t = {"start": time.perf_counter()}
    from blindgrasp import report
    from blindgrasp.plots import plot
    from blindgrasp.scenario import Scenario
    from blindgrasp.solver import cache
    t["import"] = time.perf_counter()
    sc = Scenario.load(scenario, overrides)
    prepared = report.prepare(sc)
    t["setup"] = time.perf_counter()
    pr = prepared.problem
    n = pr.n_samples - 1
    F = prepared.simulator.integrator(pr.stop_time / n, n)
    t["compile/load"] = time.perf_counter()
    result = prepared.simulate()
    result.info.update(title=report.figure_title(sc), overrides=list(sc.overrides))
    t["integrate"] = time.perf_counter()
    out = Path(tempfile.mkdtemp(prefix="bench-run-"))
    report.write_outputs(prepared, sc, result, out)
    t["write"] = time.perf_counter()
    plot(result, out / "fig4.png", kind="fig4")
    plot(result, out / "joints.png", kind="joints")
    t["plots"] = time.perf_counter()
    keys = list(t)
    steps = {k: t[k] - t[prev] for prev, k in zip(keys, keys[1:])}
    return {**steps, "compiled": cache.is_compiled(F)}


def breakdown(scenario, overrides, env) -> dict:
    code = (f"import json, os, sys; from blindgrasp.bench.run import phases; "
            f"print(json.dumps(phases({scenario!r}, {overrides!r})), flush=True); os._exit(0)")  # exit as cli.entry
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    total = time.perf_counter() - t0
    if proc.returncode:
        raise SystemExit(proc.stderr)
    steps = json.loads(proc.stdout.strip().splitlines()[-1])
    steps["start+exit"] = total - sum(v for k, v in steps.items() if k != "compiled")
    return steps


def csv_writers(scenario: str) -> tuple[float, float]:
    """(row-wise csv.writer as before, write_csv) seconds for the scenario's result (jit=false)."""
    import csv

    import numpy as np

    from blindgrasp.results import column_order, write_csv
    from blindgrasp.runner import prepare
    from blindgrasp.scenario import Scenario

    prepared = prepare(Scenario.load(scenario, ["solver.jit=false"]))
    result = prepared.simulate()
    out = Path(tempfile.mkdtemp(prefix="bench-csv-"))

    def rowwise():                       # the writer before the vectorised one, as the baseline
        names = column_order(result, prepared.flat.x_names)
        data = np.column_stack([np.asarray(result.columns[n], float) for n in names])
        with (out / "rowwise.csv").open("w", newline="") as fh:
            w = csv.writer(fh, quoting=csv.QUOTE_NONNUMERIC)
            w.writerow(names)
            for row in data:
                w.writerow([float(f"{v:.15g}") for v in row])

    times = {}
    for label, fn in (("rowwise", rowwise),
                      ("write_csv", lambda: write_csv(result, out / "r.csv", prepared.flat.x_names))) * 3:
        t0 = time.perf_counter()
        fn()
        times[label] = min(times.get(label, float("inf")), time.perf_counter() - t0)
    return times["rowwise"], times["write_csv"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=str(DEFAULT))
    ap.add_argument("--repeat", type=int, default=5, help="measurements per mode (median reported)")
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="bench-run-"))
    base_env = {k: v for k, v in os.environ.items() if k != "BLINDGRASP_CACHE_DIR"}
    walls = {mode: [] for mode, _, _ in MODES}
    cpus = {mode: [] for mode, _, _ in MODES}
    for r in range(args.repeat):                  # interleaved, so that load drifts hit all modes alike
        env = {**base_env, "BLINDGRASP_CACHE_DIR": str(work / f"cache{r}")}
        run = [*COMMAND, args.scenario, "-o", str(work / f"out{r}")]
        order = MODES if r % 2 else [MODES[2], *MODES[:2], MODES[3]]   # cold and nojit take turns first
        for mode, extra, _ in order:
            wall, cpu = timed([*run, *extra], env)
            walls[mode].append(wall)
            cpus[mode].append(cpu)
            if mode == "cold":
                wait_for_compile(work / f"cache{r}")
    med = {k: statistics.median(v) for k, v in walls.items()}
    cpu = {k: statistics.median(v) for k, v in cpus.items()}
    print(f"blindgrasp run {args.scenario} -o DIR   (median of {args.repeat}; subprocesses)")
    for k, _, label in MODES:
        print(f"  {label:38s} {med[k]:6.2f} s wall (best {min(walls[k]):.2f})  "
              f"[{', '.join(f'{w:.2f}' for w in walls[k])}]   CPU {cpu[k]:5.2f} s")
    best = {k: min(v) for k, v in walls.items()}
    print(f"  best-of ratio warm / nojit {best['warm'] / best['nojit']:5.2f}   cold / nojit "
          f"{best['cold'] / best['nojit']:5.2f}")
    print(f"  ratio warm / nojit {med['warm'] / med['nojit']:5.2f}   cold / nojit {med['cold'] / med['nojit']:5.2f}   "
          f"target: warm <= 1.5 s ({'met' if med['warm'] <= 1.5 else 'NOT met'}), "
          f"cold <= nojit ({'met' if med['cold'] <= med['nojit'] else 'NOT met'})")
    print(f"  CPU ratio warm / nojit {cpu['warm'] / cpu['nojit']:5.2f}   cold / nojit {cpu['cold'] / cpu['nojit']:5.2f}   "
          f"(load average now {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
    print("breakdown [s] (one fresh interpreter per mode)")
    cold_cache = work / "cache-breakdown"
    modes = (("cold", {**base_env, "BLINDGRASP_CACHE_DIR": str(cold_cache)}, []),
             ("warm", {**base_env, "BLINDGRASP_CACHE_DIR": str(cold_cache)}, []),
             ("nojit", base_env, ["solver.jit=false"]))
    names = ["start+exit", "import", "setup", "compile/load", "integrate", "write", "plots"]
    print("  " + f"{'':6s}" + "".join(f"{n:>13s}" for n in names) + f"{'total':>9s}  IDAS on")
    for mode, env, ov in modes:
        steps = breakdown(args.scenario, ov, env)
        if mode == "cold":
            wait_for_compile(cold_cache)
        total = sum(steps[n] for n in names)
        print(f"  {mode:6s}" + "".join(f"{steps[n]:13.3f}" for n in names) + f"{total:9.2f}  "
              f"{'compiled code' if steps['compiled'] else 'SX VM'}   (without plots {total - steps['plots']:.2f})")
    old, new = csv_writers(args.scenario)
    print(f"results.csv: row-wise csv.writer {old:.3f} s, write_csv {new:.3f} s: {old / new:.1f}x faster")


if __name__ == "__main__":
    main()
