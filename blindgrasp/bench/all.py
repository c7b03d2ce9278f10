"""The speed figures of the project in one table: each benchmark run as its own process, its checks
included (a benchmark that refuses, exit 3, makes this one fail), then the lines that carry the
figures collected under one heading each.

    python -m blindgrasp.bench.all [--quick]        (make bench)

  anchor   paper_2d's integration against the hand-derived DAE, rtol 1e-10 and 1e-6 (ratios, real time)
  run3d    the whole `blindgrasp run scenarios/paper_3d.yaml`, warm, and its integration
  cosim    Jacobian-coupled co-simulation at 4 ms against the monolithic integration
  contact  Coulomb tips (events) against rolling ones
  sweep    sweep throughput on 1 and 2 workers, the per-case overhead
  mujoco   the MuJoCo plant + controller FMU against the monolithic IDAS run (per simulated second)

--quick: fewer pairs and repeats (a few minutes instead of about fifteen; the figures noisier).
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time

# the lines that carry figures: ratios and rates, and the rows of the run3d and sweep tables
FIGURE = re.compile(r"ratio|real time|x real|cases/min|overhead|median|whole|integrat|us a step|scaling"
                    r"|^\s*(pool|dask) \d|^\s*paper_\w+\s+\d", re.IGNORECASE)


def benches(quick: bool) -> list[tuple[str, list[str]]]:
    n = ["--pairs", "3"] if quick else []
    r = ["--repeat", "1" if quick else "3"]
    return [("anchor", n), ("run3d", [*r, "scenarios/paper_3d.yaml"]), ("cosim", ["--step", "4e-3", *r]),
            ("contact", r), ("sweep", ["--repeat", "1" if quick else "2"]), ("mujoco", r)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer pairs and repeats")
    ap.add_argument("--only", nargs="+", help="some of the benchmarks (anchor run3d cosim contact sweep mujoco)")
    args = ap.parse_args(argv)
    table, status, t0 = [], 0, time.perf_counter()
    for name, extra in benches(args.quick):
        if args.only and name not in args.only:
            continue
        print(f"== python -m blindgrasp.bench.{name} {' '.join(extra)}", flush=True)
        p = subprocess.run([sys.executable, "-m", f"blindgrasp.bench.{name}", *extra], capture_output=True, text=True)
        sys.stdout.write(p.stdout)
        if p.returncode:
            sys.stdout.write(p.stderr[-2000:])
            print(f"   -> exit {p.returncode}: no figures taken from it")
            status = status or p.returncode
            continue
        table.append((name, [line.rstrip() for line in p.stdout.splitlines() if FIGURE.search(line)]))
    print(f"\n== the figures ({time.perf_counter() - t0:.0f} s in all)")
    for name, lines in table:
        print(f"{name}:")
        for line in lines:
            print(f"  {line.strip()}")
    return status


if __name__ == "__main__":
    sys.exit(main())
