"""The command line's discovery side: the validate, show, components and schema commands,
--version, examples in every command's --help, and the check of -o before anything runs.

cli.py keeps the run, export and co-simulation commands; `add_commands` adds the rest to its parser.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from .errors import ScenarioError

DESCRIPTION = """blindgrasp: two soft-tipped robot fingers pinching an object under the blind-grasp law.

Scenarios are YAML files (see `blindgrasp schema`, `blindgrasp components`, scenarios/*.yaml)."""

EXAMPLES = {
    None: """examples:
  blindgrasp validate scenarios/paper_2d.yaml            # everything but the simulation
  blindgrasp show scenarios/paper_2d.yaml                # components, parameters and their origin
  blindgrasp run scenarios/paper_2d.yaml -o out/paper_2d
  blindgrasp components SoftTip                          # a component type's ports and parameters
  blindgrasp sweep scenarios/sweeps/friction_threshold.yaml -o out/mu   # many runs, a threshold search
  blindgrasp COMMAND --help                              # one command's options and examples""",
    "run": """examples:
  blindgrasp run scenarios/paper_2d.yaml -o out/paper_2d
  blindgrasp run scenarios/paper_2d.yaml -o out/soft --set components.tip1.k=1e5 --set simulation.stop_time=10""",
    "validate": """Loads the file (extends, --set), builds and flattens the system and solves the consistent
initial state, compiling nothing; prints one line with the DAE's sizes, or the error (exit 2).

examples:
  blindgrasp validate scenarios/paper_2d.yaml
  blindgrasp validate scenarios/paper_2d_soft.yaml --set components.object.M=0.06""",
    "show": """Prints the components with their ports and connections, every parameter with its unit and
where its value came from (a line of the file, a base it extends, --set, or the default), the
controller's knowledge of the plant (bound or mismatched) and the flattened DAE's sizes.

examples:
  blindgrasp show scenarios/paper_2d_soft.yaml
  blindgrasp show scenarios/paper_2d.yaml --set components.tip1.r=0.015""",
    "components": """Lists every component type (or one) with its ports (port type, variables with units), its
parameters (units, defaults, descriptions, plausible ranges) and the paper's equation numbers.

examples:
  blindgrasp components
  blindgrasp components BlindGraspController""",
    "schema": """Prints the JSON Schema of scenario files (for editors: yaml-language-server reads
`# yaml-language-server: $schema=scenario.schema.json` at the top of a scenario).

examples:
  blindgrasp schema -o scenario.schema.json""",
    "export-controller": """examples:
  blindgrasp export-controller scenarios/paper_2d.yaml -o controller.fmu --fmi 3""",
    "export-plant": """The plant (fingers, tips, object: everything but the controller) as an FMU: Model Exchange
(the ODE) or Co-Simulation (its own implicit integrator). See docs/plant-fmu.md.

examples:
  blindgrasp export-plant scenarios/paper_2d.yaml -o plant.fmu --fmi 2 --kind cs
  blindgrasp export-plant scenarios/paper_2d.yaml -o plant_me.fmu --fmi 3 --kind me""",
    "export-ssp": """See docs/ssp.md (the archive's members, the step annotation, reading an SSP).

examples:
  blindgrasp export-ssp scenarios/paper_2d.yaml -o grasp.ssp
  blindgrasp export-ssp scenarios/paper_2d.yaml -o grasp3.ssp --fmi 3 --step 1e-3 --set simulation.stop_time=1""",
    "cosim": """examples:
  blindgrasp cosim scenarios/paper_2d.yaml -o out/cosim --step 2.5e-4 --fmi 2
  blindgrasp cosim my_system.yaml -o out/system --plots    # a system file: only cosimulation:, any FMUs
  blindgrasp cosim scenarios/paper_2d.yaml -o out/cosim --algorithm jacobi --set simulation.stop_time=1""",
}



class UsageError(ScenarioError):
    """A command-line argument is wrong (exit 2, like a wrong scenario)."""


def _validate(args) -> int:
    from .inspect_cmds import validate
    return validate(args)


def _show(args) -> int:
    from .inspect_cmds import show
    return show(args)


def _components(args) -> int:
    from .catalog import components
    return components(args)


def _schema(args) -> int:
    from .catalog import schema
    return schema(args)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("blindgrasp")
    except PackageNotFoundError:
        return "unknown (not installed: run `make test` or pip install -e .)"


class _Version(argparse.Action):
    """--version, reading the package metadata only when asked (not on every command)."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"{parser.prog} {_version()}")
        parser.exit()


def check_output(args):
    """-o must name a place we can write: checked (by writing there) before anything is simulated."""
    out = getattr(args, "output", None)
    if out is None or out == "-":
        return
    check_writable(out, is_file=args.command in ("export-controller", "export-plant", "export-ssp", "schema"))


def check_writable(out, is_file: bool = False):
    """A UsageError unless `out` (a file to write if is_file, else an output directory, created if
    missing) can be written; leaves no trace."""
    path = Path(out)
    if is_file and path.is_dir():
        raise UsageError(f"-o {out}: is a directory; expected the path of the file to write")
    if not is_file and path.exists() and not path.is_dir():
        raise UsageError(f"-o {out}: exists and is not a directory; expected an output directory (it is created "
                         "if missing)")
    folder = path.parent if is_file else path
    made = [p for p in [folder, *folder.parents] if not p.exists()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as err:
        raise UsageError(f"-o {out}: cannot create or write in {err.filename or folder} "
                         f"({err.strerror or err})") from None
    finally:
        for p in made:                      # leave no trace: the command creates what it writes
            try:
                p.rmdir()
            except OSError:
                break


def add_commands(ap: argparse.ArgumentParser, sub):
    """validate, show, components, schema and --version on the parser; then help for every command:
    a description, examples, and what the scenario argument is."""
    def command(name, help, func):
        p = sub.add_parser(name, help=help)
        p.set_defaults(func=func)
        return p

    def overrides(p):
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override a scenario entry (value in YAML), e.g. --set simulation.stop_time=10; "
                            "repeatable; null removes an entry")

    ap.add_argument("--version", action=_Version, nargs=0, help="print the installed version and exit")
    val = command("validate", "check a scenario without simulating it", _validate)
    val.add_argument("scenario")
    overrides(val)
    sh = command("show", "describe a scenario: components, parameters and their origin, the DAE", _show)
    sh.add_argument("scenario")
    overrides(sh)
    comps = command("components", "list the component types, their ports and parameters", _components)
    comps.add_argument("type", nargs="?", help="one type, e.g. SoftTip (default: all)")
    sch = command("schema", "print the JSON Schema of scenario files", _schema)
    sch.add_argument("-o", "--output", help="write it to this file instead of standard output")
    fmt = argparse.RawDescriptionHelpFormatter
    ap.description, ap.epilog, ap.formatter_class = DESCRIPTION, EXAMPLES[None], fmt
    sub.metavar = "COMMAND"
    for name, p in sub.choices.items():
        p.formatter_class = fmt
        p.description = p.description or _sentence(next(a.help for a in sub._choices_actions if a.dest == name))
        if EXAMPLES.get(name):
            p.epilog = f"{p.epilog}\n\n{EXAMPLES[name]}" if p.epilog else EXAMPLES[name]
        for action in p._actions:
            if action.dest == "scenario" and not action.help:
                action.help = "scenario YAML file, e.g. scenarios/paper_2d.yaml"


def _sentence(text: str) -> str:
    return text[:1].upper() + text[1:] + "."
