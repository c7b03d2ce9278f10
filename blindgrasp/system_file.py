"""System files: a YAML file whose only section is `cosimulation:` (no components) describes a
co-simulation of any FMUs; read here into a blindgrasp.cosim.System.

    cosimulation:
      slaves:
        source: {fmu: source.fmu}                  # relative to the file; interface: cs | me
        gain:   {fmu: gain.fmu, parameters: {k: 2.0}, start: {u: 0.5}}
      connections: [[source.y, gain.u]]
      step: 1e-3          # default: the FMUs' DefaultExperiment stepSize
      start_time: 0       # default: DefaultExperiment startTime, else 0
      stop_time: 10       # default: DefaultExperiment stopTime
      algorithm: gauss-seidel
      coupling: zoh
      order: [source, gain]
      record: [gain.y]    # default: every output of every slave

The slaves are read as a scenario's `cosimulation.slaves` (blindgrasp/scenario.py, CosimSlaveModel),
FMU slaves only. Every error is a ScenarioError naming the file and line (or the --set, or, for a
mapping given by another reader such as an SSP's, its source), the slave and the variable.
"""
from __future__ import annotations

import atexit
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BeforeValidator, Field, ValidationError

from blindgrasp.cosim import CosimError, SlaveSpec, System

from . import yamlfile
from .errors import ScenarioError
from .extends import Origins, resolve
from .model_paths import schema_message
from .overrides import apply_override
from .scenario import Number, _cosim_connections, _no_bool, _slave_specs, _Strict

Positive = Annotated[float, Field(gt=0), BeforeValidator(_no_bool)]


def _fmu_slaves(slaves):
    """The scenario's slave specs, each an {fmu: path} (a system has no plant to take `from`)."""
    specs = _slave_specs(slaves)
    for name, m in specs.items():
        if m.source is not None:
            raise ValueError(f"slave '{name}': got 'from: {m.source}', which needs a grasp scenario (components:); "
                             "a system file's slaves are FMUs: {fmu: path}")
    return specs


class SystemSection(_Strict):
    """The co-simulation of a system file (cosim/system.py; the CLI's options override it)."""
    slaves: Annotated[dict, BeforeValidator(_fmu_slaves)] = Field(
        description="name -> {fmu: path (relative to the file), interface: cs | me, parameters: {name: value}, "
                    "start: {name: value}}")
    connections: Annotated[list[tuple[str, str]], BeforeValidator(lambda v: _cosim_connections(v) or [])] = Field(
        default_factory=list, description="pairs [slave.output, slave.input]")
    step: Positive | None = Field(None, description="communication step h [s] (default: the FMUs' "
                                                    "DefaultExperiment stepSize)")
    start_time: Number | None = Field(None, description="[s] (default: the FMUs' DefaultExperiment startTime, else 0)")
    stop_time: Number | None = Field(None, description="[s] (default: the FMUs' DefaultExperiment stopTime)")
    algorithm: Literal["gauss-seidel", "jacobi"] = Field("gauss-seidel", description="master algorithm")
    coupling: Literal["zoh"] = Field("zoh", description="zoh: inputs held over the step (the only coupling of a "
                                                        "system of FMUs)")
    order: list[str] | None = Field(None, description="stepping order of the slaves (default: as listed)")
    record: list[str] | None = Field(None, description="outputs to record, slave.variable (default: every "
                                                       "output of every slave)")


class SystemFileModel(_Strict):
    name: str | None = Field(None, description="the system's name (default: the file's stem)")
    description: str = Field("", description="one line for figure titles")
    cosimulation: SystemSection


@dataclass
class SystemFile:
    """A system file read and checked against the schema: the System, and where each entry came from."""

    system: System
    source: str
    name: str
    description: str = ""
    origins: Origins = field(default_factory=Origins)
    data: dict = field(default_factory=dict)        # the resolved document (after --set)
    overrides: list[str] = field(default_factory=list)

    def where(self, *path) -> str:
        """`file:line: cosimulation.key.path` of an entry, for messages."""
        return self.origins.where(("cosimulation", *path))

    def to_yaml(self) -> str:
        return yamlfile.dump(self.data)

    def slaves(self) -> dict:
        """name -> the slave of each FMU; a wrong FMU, parameter or start value names its line."""
        out = {}
        for spec in self.system.slaves:
            try:
                out[spec.name] = spec.slave()
            except CosimError as err:
                key = ("start" if "start value" in str(err) else "parameters" if "parameter" in str(err)
                       else "interface" if "interface" in str(err) else "fmu")
                at = ("slaves", spec.name, key) if key in self.data["cosimulation"]["slaves"][spec.name] \
                    else ("slaves", spec.name)
                raise ScenarioError(f"{self.where(*at)}: slave '{spec.name}': {err}") from None
        return out

    def located(self, err: CosimError) -> ScenarioError:
        """A CosimError of the master's set-up at the entry it is about: a connection, a record, the
        order, the step or the horizon."""
        msg, sec = str(err), self.data["cosimulation"]
        at: tuple = ()
        pairs = [tuple(c) for c in sec.get("connections") or []]
        hits = ([k for k, (a, b) in enumerate(pairs) if f"{a} -> {b}" in msg]
                or [k for k, (a, b) in enumerate(pairs) if a in msg and b in msg]
                or [k for k, (a, b) in enumerate(pairs) if re.search(rf"'{re.escape(a)}'|'{re.escape(b)}'", msg)])
        if msg.startswith("record"):
            rec = list(sec.get("record") or [])
            at = ("record", next((k for k, r in enumerate(rec) if str(r) in msg), None))
            at = at if at[1] is not None else ("record",)
        elif msg.startswith("order"):
            at = ("order",)
        elif msg.startswith("algebraic loop"):
            at = ("connections",)
        elif hits:
            at = ("connections", hits[-1])
        else:
            at = next(((key,) for word, key in (("communication step", "step"), ("start time", "start_time"),
                                                ("stop time", "stop_time"), ("t_end", "stop_time"))
                       if word in msg and key in sec), ())
        return ScenarioError(f"{self.where(*at)}: {msg}")


def is_system_file(path) -> bool:
    """An SSP archive (.ssp), or a YAML mapping with `cosimulation:` and neither `components:` nor
    `extends:` at the top (a scenario that extends another takes its components from there)."""
    if _is_ssp(path):
        return True
    try:
        data, _ = yamlfile.read(Path(path))
    except ScenarioError:
        return False
    return isinstance(data, dict) and "cosimulation" in data and not {"components", "extends"} & set(data)


def load(path, overrides=()) -> SystemFile:
    """Read a system file (FMU paths relative to it), apply `--set key.path=value` overrides."""
    path = Path(path)
    data, origins = _ssp_document(path) if _is_ssp(path) else resolve(path)[:2]
    for item in overrides:
        apply_override(data, origins, item, SystemFileModel)
    sf = from_document(data, path.parent, str(path), origins)
    sf.overrides = list(overrides)
    return sf


def _is_ssp(path) -> bool:
    return Path(path).suffix.lower() == ".ssp"


def _ssp_document(path: Path) -> tuple[dict, Origins]:
    """An SSP archive as a system file's document (blindgrasp.cosim.ssp.read_ssp), unpacked into a
    temporary directory that lives as long as the process (its FMUs are extracted from there)."""
    from blindgrasp.cosim.ssp import SspError, read_ssp

    if not path.is_file():
        raise ScenarioError(f"{path}: no such SSP file")
    workdir = tempfile.mkdtemp(prefix="blindgrasp_ssp_")
    atexit.register(shutil.rmtree, workdir, True)
    try:
        mapping = read_ssp(path, workdir)
    except SspError as err:
        raise ScenarioError(str(err)) from None
    return {"name": path.stem, "cosimulation": mapping}, Origins(source=str(path))


def system_from_mapping(mapping: dict, base_dir, source: str, origins: Origins | None = None) -> System:
    """A `cosimulation:` mapping (slaves {fmu: path, interface, parameters, start}, connections,
    step, start_time, stop_time, algorithm, coupling, order, record) -> System; FMU paths relative to
    base_dir. ScenarioError naming `source` (and the line, with origins of a file) if it is wrong."""
    return from_document({"cosimulation": mapping}, base_dir, source, origins).system


def from_document(data: dict, base_dir, source: str, origins: Origins | None = None) -> SystemFile:
    """A system file's document -> SystemFile (schema checked; FMU files present)."""
    origins = origins if origins is not None else Origins(source=source)
    if not isinstance(data, dict) or "cosimulation" not in data:
        raise ScenarioError(f"{source}: expected a mapping with a cosimulation: section (a system of FMUs)")
    sec = data["cosimulation"]
    if isinstance(sec, dict) and isinstance(sec.get("slaves"), dict):
        for name, spec in sec["slaves"].items():     # each slave's error at its own line
            try:
                _fmu_slaves({name: spec})
            except ValueError as err:
                m = re.match(rf"slave '{re.escape(str(name))}': ([^:' ]+):", str(err))     # the key it is about
                key = tuple(m.group(1).split(".")) if m else ()
                raise ScenarioError(f"{origins.where(('cosimulation', 'slaves', name, *key))}: {err}") from None
    try:
        model = SystemFileModel.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(schema_message(SystemFileModel, err, origins)) from None
    c = model.cosimulation
    specs = []
    for name, m in c.slaves.items():
        fmu = Path(m.fmu)
        fmu = fmu if fmu.is_absolute() else Path(base_dir) / fmu
        if not fmu.is_file():
            raise ScenarioError(f"{origins.where(('cosimulation', 'slaves', name, 'fmu'))}: slave '{name}': no FMU "
                                f"at {fmu}" + ("" if Path(m.fmu).is_absolute() else f" (paths are relative to {source})"))
        specs.append(SlaveSpec(name, fmu.resolve(), m.interface, dict(m.parameters), dict(m.start)))
    if c.start_time is not None and c.stop_time is not None and not c.stop_time > c.start_time:
        raise ScenarioError(f"{origins.where(('cosimulation', 'stop_time'))}: stop_time = {c.stop_time:g} s: expected "
                            f"a time after start_time = {c.start_time:g} s")
    try:
        system = System(specs, [tuple(p) for p in c.connections], c.step, c.start_time, c.stop_time, c.algorithm,
                        c.coupling, c.order, c.record)
    except CosimError as err:
        raise ScenarioError(f"{origins.where(('cosimulation', 'slaves'))}: {err}") from None
    name = model.name or (Path(source).stem if Path(source).suffix else "system")
    return SystemFile(system, source, name, model.description, origins, data)
