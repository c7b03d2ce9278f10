"""Command line: `blindgrasp run SCENARIO.yaml -o OUTDIR`, `blindgrasp cosim ...`, `blindgrasp export-controller ...`,
`blindgrasp export-plant ...`, `blindgrasp export-ssp ...`, `blindgrasp sweep ...`."""
from __future__ import annotations

import argparse
import os
import sys
import warnings

from . import discover


def user_errors() -> tuple[type[Exception], ...]:
    """The errors bad input raises. Imported when one is handled (an except clause evaluates its
    expression only then): `--help` and `--version` need no casadi, pydantic or matplotlib."""
    from blindgrasp.components.errors import InitializationError, ModelError
    from blindgrasp.errors import ScenarioError
    return (ScenarioError, ModelError, InitializationError)


RUN_EPILOG = """exit status: 0 converged; 1 did not settle or needed more friction than mu; 3 contact lost;
4 solver failure; 2 bad input or usage. DIR/summary.json says why (outcome, reason, figures)."""


def _show_warning(message, category, filename, lineno, file=None, line=None, _default=warnings.showwarning):
    """A scenario's warning as one `warning: ...` line on stderr; any other warning as Python shows it."""
    from blindgrasp.errors import ScenarioWarning
    from blindgrasp.solver.cache import CompileNotice
    if issubclass(category, ScenarioWarning):
        print(f"warning: {message}", file=sys.stderr)
    elif issubclass(category, CompileNotice):
        print(f"note: {message}", file=sys.stderr, flush=True)
    else:
        _default(message, category, filename, lineno, file, line)


def _say(text: str):
    """Print the verdict; if the reader left (`blindgrasp run ... | head -1`), the exit status still
    says the outcome (main's BrokenPipeError handler would return 0)."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


COLUMNS = ("paper", "states", "variables", "all")     # solver/table.py COLUMN_SETS (tested equal)
FORMATS = ("csv", "parquet")


def add_table_options(parser):
    """--columns and --format of the result table (run, cosim)."""
    parser.add_argument("--columns", choices=COLUMNS, default=None,
                        help="the table's columns: paper (time, states, the paper's quantities, the balances, "
                             "event, contact modes), states, variables (every variable, each connected variable "
                             "once; the sidecar lists the aliases), all (both sides of every connection); default: "
                             "the scenario's output.columns, paper")
    parser.add_argument("--format", choices=FORMATS, default=None,
                        help="results.csv or results.parquet: the same columns, values and units; default: the "
                             "scenario's output.format, csv")


def _run(args) -> int:
    from blindgrasp.report import EXIT_CODES, run, verdict

    progress = args.progress or (args.progress is None and sys.stderr.isatty())
    summary, written = run(args.scenario, args.set, args.output, plots=args.plots,
                           animate=args.animate, progress=progress, columns=args.columns, fmt=args.format)
    _say(verdict(summary, written))
    return EXIT_CODES[summary["outcome"]]


def _write_fmu(export, args, **options) -> int:
    """The scenario's controller or plant FMU by ``export``; a refused export: an error line, exit 2."""
    from blindgrasp.fmu import FmuExportError
    from blindgrasp.scenario import Scenario

    try:
        path = export(Scenario.load(args.scenario).problem(), args.output, fmi_version=args.fmi, **options)
    except FmuExportError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


def _export(args) -> int:
    from blindgrasp.fmu import export_controller

    return _write_fmu(export_controller, args)


def _export_plant(args) -> int:
    from blindgrasp.fmu.plant_export import export_plant

    return _write_fmu(export_plant, args, kind=args.kind, inner_step=args.inner_step)


def _export_ssp(args) -> int:
    from blindgrasp.cosim.ssp import SspError
    from blindgrasp.fmu import FmuExportError
    from blindgrasp.ssp_export import export_ssp

    try:
        path = export_ssp(args.scenario, args.output, args.fmi, overrides=args.set, step=args.step,
                          inner_step=args.inner_step)
    except (FmuExportError, SspError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


def _cosim_system(args) -> int:
    """`cosim` of a system file (only `cosimulation:`, FMUs): blindgrasp/system_report.py."""
    from blindgrasp.discover import UsageError
    from blindgrasp.system_report import EXIT_CODES, run, verdict

    grasp_only = [flag for flag, given in (("--fmi", args.fmi is not None), ("--coupling jacobian", args.coupling
                  == "jacobian"), ("--strict", args.strict), ("--compare", args.compare), ("--plant mujoco",
                  args.plant != "idas"), ("--columns", args.columns), ("--format", args.format)) if given]
    if grasp_only:
        raise UsageError(f"{args.scenario}: {grasp_only[0]} applies to a grasp scenario (components:) only; this "
                         "is a system file of FMUs (only cosimulation:)")
    summary, written = run(args.scenario, args.set, args.output, step=args.step, algorithm=args.algorithm,
                           plots=args.plots, progress=not args.quiet and sys.stderr.isatty())
    _say(verdict(summary, written))
    return EXIT_CODES[summary["status"]]


def _cosim(args) -> int:
    from blindgrasp.system_file import is_system_file
    if is_system_file(args.scenario):
        return _cosim_system(args)
    from blindgrasp.cosim_report import comparison_table, run
    from blindgrasp.report import EXIT_CODES, verdict

    summary, written, cs, rows = run(args.scenario, args.set, args.output, step=args.step,
                                     algorithm=args.algorithm, coupling=args.coupling, fmi=args.fmi,
                                     compare=args.compare, plots=args.plots, progress=not args.quiet,
                                     strict=args.strict, columns=args.columns, fmt=args.format,
                                     engine=args.plant)
    lines = [l for l in verdict(summary, written).splitlines() if not l.startswith("  time ")]
    if summary.get("stability") and not summary["stability"]["stable"]:
        lines.insert(1, f"  warning   {summary['stability']['message']}")
    sv = summary["solver"]
    lines.insert(-1, f"  cosim     h = {cs.step:g} s, {cs.algorithm}, {cs.coupling}"
                     + {"mujoco": ", plant MuJoCo", "fmu": ", plant FMU (CS)"}.get(cs.engine, "")
                     + (f", controller FMI {cs.fmi}" if cs.fmi else "") + f": {sv.get('steps')} steps in "
                     f"{summary['timing']['integrate']:.2f} s")
    if rows is not None:
        lines.insert(-1, "  compare   the difference from the monolithic run (compare.csv, compare.png):\n"
                     + comparison_table(rows))
    _say("\n".join(lines))
    return EXIT_CODES[summary["outcome"]]


def _stability(args) -> int:
    from blindgrasp.cosim import CosimError
    from blindgrasp.cosim.stability import LoopModel, check
    from blindgrasp.scenario import Scenario

    try:
        problem = Scenario.load(args.scenario, args.set).problem()
        if args.plant == "mujoco":
            from blindgrasp.cosim.mujoco_stability import MujocoLoopModel
            model = MujocoLoopModel(problem, at=args.at)
        else:
            model = LoopModel(problem, at=args.at)
        reports = [check(problem, args.step, a, model) for a in args.algorithm or ("gauss-seidel", "jacobi")]
    except CosimError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for r in reports:
        print(r.message)
    return 0 if all(r.stable for r in reports) else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="blindgrasp", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate a scenario monolithically (IDAS), judge it, write results",
                         description="Simulate a scenario (IDAS), judge the outcome and write DIR/results.csv "
                                     "(or .parquet), results.units.json, summary.json and scenario.yaml (the scenario as run).",
                         epilog=RUN_EPILOG)
    run.add_argument("scenario")
    run.add_argument("-o", "--output", required=True, metavar="DIR", help="output directory")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario entry, e.g. --set simulation.stop_time=10")
    run.add_argument("--plots", action="store_true",
                     help="also write fig4.png (a 3-D scenario: fig6.png, the Fig. 6/7 panels), joints.png and, "
                          "with Coulomb tips, contact.png (modes and slip; about 1 s each)")
    run.add_argument("--animate", nargs="?", const="gif", choices=("gif", "mp4"), default=None,
                     help="also write the pinch as pinch.gif (default) or pinch.mp4 (needs ffmpeg)")
    bar = run.add_mutually_exclusive_group()
    bar.add_argument("--progress", action="store_true", default=None,
                     help="progress bar on stderr (default: when stderr is a terminal; shown after 1 s)")
    bar.add_argument("--no-progress", dest="progress", action="store_false", default=None, help="no progress bar")
    add_table_options(run)
    run.set_defaults(func=_run)
    exp = sub.add_parser("export-controller", help="export the blind-grasp controller as an FMU")
    exp.add_argument("scenario")
    exp.add_argument("-o", "--output", required=True, help="path of the .fmu to write")
    exp.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    exp.set_defaults(func=_export)
    ep = sub.add_parser("export-plant", help="export the plant (fingers, tips, object) as an FMU")
    ep.add_argument("scenario")
    ep.add_argument("-o", "--output", required=True, help="path of the .fmu to write")
    ep.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    ep.add_argument("--kind", choices=("me", "cs"), default="cs",
                    help="me: Model Exchange (the ODE); cs: Co-Simulation with its own implicit integrator "
                         "(default)")
    ep.add_argument("--inner-step", type=float, default=1e-4,
                    help="CS: longest inner step of the integrator [s] (default 1e-4; an FMU parameter)")
    ep.set_defaults(func=_export_plant)
    es = sub.add_parser("export-ssp", help="export the grasp as an SSP archive (plant FMU + controller FMU)",
                        description="Write the grasp as an SSP 1.0 archive: the plant as a Co-Simulation FMU, the "
                                    "controller FMU, their connections, the scenario's parameter values (.ssv) and "
                                    "the DefaultExperiment with the communication step (blindgrasp/ssp_export.py).")
    es.add_argument("scenario")
    es.add_argument("-o", "--output", required=True, help="path of the .ssp to write")
    es.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of both FMUs (default 2)")
    es.add_argument("--step", type=float, default=None, metavar="H",
                    help="communication step h [s] written to the SSP (default: cosimulation.step)")
    es.add_argument("--inner-step", type=float, default=None,
                    help="longest inner step of the plant FMU's integrator [s] (default 1e-4)")
    es.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario entry, e.g. --set simulation.stop_time=1")
    es.set_defaults(func=_export_ssp)
    co = sub.add_parser("cosim", help="co-simulate the scenario's `cosimulation:` section (FMUs, IDAS plant)",
                        description="Co-simulate a scenario as its `cosimulation:` section says (default: the plant "
                                    "with IDAS and the controller as an FMU), judge it like `run` and write the same "
                                    "DIR/results.csv, results.units.json, summary.json and scenario.yaml. A system "
                                    "file (only a `cosimulation:` section: any FMUs) runs unjudged: DIR/results.csv "
                                    "of the recorded outputs, results.units.json, summary.json (status, time "
                                    "reached, steps, per-slave doStep calls and time), system.yaml, with --plots "
                                    "recorded.png; exit status 0 completed or terminated, 4 failed.",
                        epilog=RUN_EPILOG)
    co.add_argument("scenario")
    co.add_argument("-o", "--output", required=True, metavar="DIR", help="output directory")
    co.add_argument("--step", type=float, default=None, metavar="H",
                    help="communication step h [s] (default: cosimulation.step, 2.5e-4)")
    co.add_argument("--fmi", type=int, choices=(2, 3), default=None,
                    help="FMI version of the exported controller (default: the slave's fmi, 2)")
    co.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default=None,
                    help="master algorithm (default: cosimulation.algorithm, gauss-seidel)")
    co.add_argument("--coupling", choices=("zoh", "jacobian"), default=None,
                    help="zoh: inputs held over each communication step; jacobian: the plant integrates with the "
                         "controller linearised (its FMU's directional derivatives); default: cosimulation.coupling")
    co.add_argument("--strict", action="store_true",
                    help="refuse a zero-order-hold step beyond the critical one (`blindgrasp stability`) instead of "
                         "warning")
    co.add_argument("--compare", action="store_true",
                    help="also run the monolithic simulation; write compare.csv and compare.png (the difference)")
    co.add_argument("--plots", action="store_true", help="also write fig4.png and joints.png")
    co.add_argument("--plant", choices=("idas", "fmu", "mujoco"), default="idas",
                    help="what simulates the {from: components} plant: idas (ours, default), fmu (its Co-Simulation "
                         "FMU as export-plant and export-ssp write it) or mujoco (an MJCF "
                         "model of the same components, soft contacts tuned to the tips; needs the mujoco "
                         "package; docs/mujoco.md); --compare then also writes plants.png")
    co.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario entry, e.g. --set cosimulation.step=5e-4")
    co.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    add_table_options(co)
    co.set_defaults(func=_cosim)
    st = sub.add_parser("stability", help="is the sampled closed loop stable at step H? critical step, limiting mode",
                        description="Linearise the closed loop at the grasp's rest state with the controller held "
                                    "over the step (Gauss-Seidel: zero-order hold, Jacobi: one-step delay); print "
                                    "the spectral radius, the critical step and the mode that limits it. Exit "
                                    "status 1 if the step is beyond the critical step.")
    st.add_argument("scenario")
    st.add_argument("--step", type=float, default=1e-3, help="communication step h [s] (default 1e-3)")
    st.add_argument("--algorithm", action="append", choices=("gauss-seidel", "jacobi"),
                    help="master algorithm (repeatable; default: both)")
    st.add_argument("--at", choices=("rest", "initial"), default="rest",
                    help="linearise at the monolithic run's rest state (default) or the initial state")
    st.add_argument("--plant", choices=("idas", "mujoco"), default="idas",
                    help="the plant linearised: idas (our DAE, default) or mujoco (MuJoCo's step, mjd_transitionFD)")
    st.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    st.set_defaults(func=_stability)
    st.epilog = ("examples:\n"
                 "  blindgrasp stability scenarios/paper_2d.yaml --step 1e-3\n"
                 "  blindgrasp stability scenarios/paper_2d.yaml --step 1.4e-3 --algorithm gauss-seidel --at initial")
    from .sweep.cli import add_command as add_sweep
    add_sweep(sub)
    discover.add_commands(ap, sub)
    args = ap.parse_args(argv)
    warnings.showwarning = _show_warning
    try:
        discover.check_output(args)
        return args.func(args)
    except user_errors() as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:                  # `blindgrasp show ... | head`: the reader left
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as err:                 # noqa: BLE001 - a bug: one line, the traceback on request
        if os.environ.get("BLINDGRASP_DEBUG"):
            raise
        first = (str(err).strip().splitlines() or [""])[-1][:300]
        print(f"error: unexpected {type(err).__name__}: {first}\n(a bug in blindgrasp rather than in the "
              "scenario; BLINDGRASP_DEBUG=1 shows where it happened)", file=sys.stderr)
        return 2


def entry():
    """The console script: main(), then exit without tearing the interpreter down. Freeing CasADi's
    expression graphs and matplotlib's state at exit costs 0.1-0.3 s, a fifth of a warm run; by
    then every file is written and closed (with-blocks; temporary directories removed explicitly),
    so only the standard streams need a flush.

    OpenBLAS (numpy's) starts a thread per core at import that spins ~0.15 s of CPU waiting for work;
    the command's matrices are tiny (a consistent initialisation's Newton steps), so one thread, unless
    the caller chose otherwise (set before numpy is imported: here, first)."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    code = main()
    if not isinstance(code, int):
        sys.exit(code)                        # None or a message: the usual exit
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except BrokenPipeError:                   # the reader left: nothing more to say
        pass
    os._exit(code)


if __name__ == "__main__":
    entry()
