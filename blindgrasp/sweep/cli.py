"""`blindgrasp sweep FILE -o DIR` (and `blindgrasp sweep --plot DIR`): the command's parser and work.
`blindgrasp validate FILE` checks a sweep file through `validate`."""
from __future__ import annotations

import sys

EXAMPLES = """examples:
  blindgrasp sweep scenarios/sweeps/paper_2d_stiffness_mass.yaml -o out/k_M -j 2
  blindgrasp sweep scenarios/sweeps/friction_threshold.yaml -o out/mu --dask-local 2
  blindgrasp sweep scenarios/sweeps/paper_2d_stiffness_mass.yaml -o out/k_M --scheduler tcp://10.0.0.5:8786
  blindgrasp sweep scenarios/sweeps/paper_2d_stiffness_mass.yaml -o out/k_M --resume   # after Ctrl-C, a crash
  blindgrasp sweep --plot out/k_M                                                      # redraw the maps

DIR/results.parquet holds one row per case (its axis values, outcome, reason and metrics), appended
as cases finish (DIR/parts/ until the sweep ends); DIR/manifest.json the sweep file, its sha256, the
resolved base scenario and the package version; a threshold search adds DIR/boundary.json; the maps
are DIR/map_*.png (2-D), DIR/<metric>.png (1-D), DIR/boundary.png (a search)."""


def add_command(sub):
    sw = sub.add_parser("sweep", help="run a sweep file: many cases, threshold searches, maps",
                        description="Run every case of a sweep file (scenarios/sweeps/*.yaml) on a process pool "
                                    "or a Dask cluster into one Parquet table, then draw the maps.",
                        epilog=EXAMPLES)
    sw.add_argument("sweep", nargs="?", help="sweep YAML file, e.g. scenarios/sweeps/paper_2d_stiffness_mass.yaml")
    sw.add_argument("-o", "--output", metavar="DIR", help="output directory")
    where = sw.add_mutually_exclusive_group()
    where.add_argument("-j", "--jobs", type=int, default=2, metavar="N", help="local worker processes (default 2)")
    where.add_argument("--dask-local", type=int, metavar="N", help="a dask.distributed LocalCluster of N workers")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="an existing dask.distributed scheduler")
    sw.add_argument("--case-timeout", type=float, metavar="S",
                    help="process pool: a case running longer than S seconds hangs; its worker is killed and the "
                         "case is a failed row (default: 1.5 x the base scenario's simulation.max_wall_time + 60)")
    sw.add_argument("--resume", action="store_true", help="continue the sweep in DIR: finished cases are not run again")
    sw.add_argument("--plot", metavar="DIR", help="only redraw the maps of the sweep in DIR from its table")
    sw.add_argument("--no-plots", action="store_true", help="do not draw the maps after the run")
    sw.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=sweep_command)
    return sw


def sweep_command(args) -> int:
    from blindgrasp.discover import UsageError
    from . import maps
    if args.plot:
        if args.sweep or args.output:
            raise UsageError("--plot DIR redraws an existing sweep's maps; give no sweep file and no -o")
        try:
            drawn = maps.draw(args.plot)
        except FileNotFoundError as err:
            raise UsageError(f"--plot {args.plot}: {err}") from None
        for path in drawn:
            print(f"wrote {path}")
        return 0
    if not args.sweep or not args.output:
        raise UsageError("blindgrasp sweep FILE -o DIR (or --plot DIR): expected a sweep file and -o DIR")
    if args.jobs < 1 or (args.dask_local is not None and args.dask_local < 1):
        raise UsageError("-j / --dask-local: expected at least 1 worker")
    from .executors import executor
    from .run import verdict
    from .spec import Sweep
    sweep = Sweep.load(args.sweep)
    # a case's wall budget: the base with set: (and the axes), validated (off: None)
    budget = sweep.scenario(sweep.planned()[0].overrides).problem().max_wall_time
    timeout = args.case_timeout or (1.5 * budget + 60 if budget else None)
    ex = executor(args.jobs, args.dask_local, args.scheduler, timeout)
    try:
        sweep.run(ex, args.output, resume=args.resume, progress=not args.quiet and sys.stderr.isatty())
    except KeyboardInterrupt:
        print(f"interrupted: the finished cases are in {args.output}/parts; `blindgrasp sweep {args.sweep} -o "
              f"{args.output} --resume` continues", file=sys.stderr)
        return 130
    summary = sweep.run_summary
    text = verdict(sweep, summary)
    if not args.no_plots:
        try:
            drawn = maps.draw(args.output)
            text += "\n  maps      " + ", ".join(p.name for p in drawn) if drawn else ""
        except Exception as err:          # noqa: BLE001 - a figure must not cost the table
            text += f"\n  maps      not drawn: {type(err).__name__}: {err}"
    print(text)
    return 1 if summary["failed"] else 0


def validate_sweep(path) -> int:
    from .spec import Sweep
    sweep = Sweep.load(path)
    sweep.check()
    n = len(sweep.planned())
    what = (f"{len(sweep.groups())} bisection(s) along {sweep.find.axis}, at most {sweep.find.steps(sweep.search_axis())} "
            "runs each" if sweep.find else f"{n} cases")
    print(f"OK {path} (sweep {sweep.name} of {sweep.base_source}): {what}, every case's overrides checked")
    return 0
