"""Typed YAML scenarios: components, connections, initial pose, horizon and solver settings.

The pydantic models below are the schema (each field documented; `blindgrasp schema` prints it as
JSON Schema); a file is read with a strict safe loader (blindgrasp/yamlfile.py), its `extends`
chain resolved (blindgrasp/extends.py), `--set` overrides applied, and the result validated
against the models and then against the components. Every error is a ScenarioError naming the file,
the line or override, the key path and what was expected.
"""
from __future__ import annotations

import inspect
import math
import re
import warnings
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, WithJsonSchema,  # noqa: F401
                      field_validator)

from blindgrasp.components import COMPONENT_TYPES, ModelError, System
from blindgrasp.solver import InitialSpec, Problem, SolverOptions
from blindgrasp.solver.outcome import PAPER_QUANTITIES, PAPER_QUANTITIES_3D, JudgementSettings

from blindgrasp.components import plausible
from . import yamlfile
from .errors import ScenarioError, ScenarioWarning, suggest
from .extends import Origins, merge, resolve, shown
from .model_paths import constructor_parameters, schema_message
from .quantities import check, check_given, numbers, parse
from .overrides import apply_override

__all__ = ["SAMPLE_BUDGET", "Scenario", "ScenarioError", "ScenarioModel", "quantity"]

# Bytes of samples a run may hold in memory (8 per value: samples x columns); the peak during a run
# is a small multiple of it. A horizon that needs more is refused before anything is computed.
SAMPLE_BUDGET = 512 * 2 ** 20


def _no_bool(value):
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got the boolean {value}")
    return value


Number = Annotated[float, BeforeValidator(_no_bool)]


def _off(value):
    """`off` (YAML 1.1 reads a bare off as false; false is accepted too) turns a check or limit off.
    null is refused: in a file it would mean off, but through extends or --set null removes the
    entry, which falls back to the default (blindgrasp/extends.py OFF_KEYS)."""
    if value is False or (isinstance(value, str) and value.strip().lower() == "off"):
        return "off"
    if value is None:
        raise ValueError("null is ambiguous here (through extends or --set it removes the entry, back to "
                         "the default); write off to turn it off, or a number")
    return _no_bool(value)


Off = Literal["off"]
PositiveOrOff = Annotated[Annotated[float, Field(gt=0)] | Off, BeforeValidator(_off),
                          WithJsonSchema({"anyOf": [{"type": "number", "exclusiveMinimum": 0},
                                                    {"enum": ["off", False]}]})]   # a bare off reads as false


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class InitialModel(_Strict):
    values: dict[str, Any] = Field(default_factory=dict,
                                   description="given states; vectors expand to name[1..n]; '30 deg', '13 mm' allowed")
    free: dict[str, Any] = Field(default_factory=dict, description="states the root-finder solves: guesses")
    conditions: list[str] = Field(default_factory=list,
                                  description="variables that must vanish at t = 0, e.g. tip1.dx")


class SimulationModel(_Strict):
    stop_time: Number = Field(5.0, gt=0, description="horizon [s]")
    output_interval: Number = Field(0.005, gt=0, description="time between output samples [s]")
    on_contact_loss: Literal["stop", "continue"] = Field(
        "stop", description="when a tip's normal force reaches 0: stop the run, or continue it")
    max_wall_time: PositiveOrOff = Field(
        3600.0, description="[s] wall-clock budget of one run: a run that takes longer ends as failed, "
                                  "keeping its samples; off: no limit")


class OutputModel(_Strict):
    columns: Literal["paper", "states", "variables", "all"] = Field(
        "paper", description="the result table's columns: paper (states, the paper's quantities, balances), states, "
        "variables (each connected variable once), all (both sides of every connection); --columns overrides")
    format: Literal["csv", "parquet"] = Field("csv", description="results.csv or results.parquet; --format overrides")


class SolverModel(_Strict):
    reltol: Number = Field(1e-10, gt=0, le=0.1, description="IDAS relative tolerance, in (0, 0.1]")
    abstol: Number = Field(1e-12, gt=0, le=1e-3, description="IDAS absolute tolerance, in (0, 1e-3]")
    max_num_steps: int = Field(100000, gt=0, le=10 ** 9, strict=True,
                               description="IDAS steps allowed between two output samples")
    suppress_algebraic: bool = Field(True, strict=True,
                                     description="exclude the algebraic variables from the error test")
    jit: bool = Field(False, strict=True, description="compile the DAE residual and Jacobian to C")
    engine: Literal["auto", "ida", "idas"] = Field(
        "auto", description="auto: contact events located on every IDA step (compiled C) where the system has "
        "events and jit is on or friction switches routinely, else CasADi's IDAS; ida | idas: that one "
        "(idas checks events at the output samples only)")


class JudgementModel(_Strict):
    """When a run counts as converged (blindgrasp.solver.outcome; defaults documented there)."""
    tolerances: dict[Literal[tuple({**PAPER_QUANTITIES, **PAPER_QUANTITIES_3D})], float] = Field(
        default_factory=dict, description="band per paper quantity (delta_f1 ... S, theta, dY; 3-D: "
        "delta_lambdaY1 ... S_Z, psi, phi, pair_f ...), in its unit")
    targets: dict[Literal[tuple({**PAPER_QUANTITIES, **PAPER_QUANTITIES_3D})], Literal["zero", "constant"]] = Field(
        default_factory=dict, description="what a paper quantity settles to: zero (default for the Deltas) "
                                          "or constant (a non-redundant grasp, Sec. IV)")
    window: float = Field(0.1, gt=0, le=1, description="last fraction of the horizon judged for settling")
    state_tolerance: float = Field(1e-6, gt=0, description="band of each state when there are no grasp quantities")
    friction_limit: PositiveOrOff = Field(
        1.0, description="friction coefficient mu a rolling contact may use; off: not judged")
    friction_grace: float = Field(0.02, ge=0, description="[s] total time |lambda|/f may exceed mu (micro-slip)")
    min_normal_force: float = Field(0.0, ge=0, description="[N] contact kept while every f_i stays above this")
    meaningful_force: float = Field(0.01, ge=0, lt=1, description="fraction of peak f below which |lambda|/f is not judged")

    @field_validator("tolerances")
    @classmethod
    def _positive(cls, tol):
        for k, v in tol.items():
            if not v > 0:
                raise ValueError(f"tolerance of {k} must be > 0, got {v}")
        return tol


class CosimSlaveModel(_Strict):
    """One slave of the co-simulation: exactly one of `from` and `fmu`."""
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, populate_by_name=True)
    source: Literal["components", "controller"] | None = Field(
        None, alias="from", description="components: the plant (everything but the controller) stepped with IDAS; "
                                        "controller: the scenario's controller exported as an FMU (cached)")
    fmu: str | None = Field(None, description="path of an FMU (relative to the scenario file)")
    fmi: Literal[2, 3] | None = Field(None, description="FMI version of the exported controller (default 2)")
    interface: Literal["cs", "me"] | None = Field(None, description="an FMU's interface (default: CS if it has one)")
    parameters: dict[str, float | list[float]] = Field(default_factory=dict, description="an FMU's parameter "
                                                       "start values")
    start: dict[str, float | list[float]] = Field(default_factory=dict, description="an FMU's start values of "
                                                  "inputs, states or parameters (any variable settable before "
                                                  "initialisation)")

    @field_validator("fmu")
    @classmethod
    def _path(cls, v):
        if v is not None and not v.strip():
            raise ValueError("expected the path of an .fmu file")
        return v


_SLAVE_KEYS = ["from", "fmu", "fmi", "interface", "parameters", "start"]


def _slave_specs(slaves):
    """name -> CosimSlaveModel, each error naming the slave and the key."""
    if not isinstance(slaves, dict) or not slaves:
        raise ValueError(f"expected a mapping name -> {{from: components | controller}} or {{fmu: path}}, got {slaves!r}")
    out = {}
    for name, spec in slaves.items():
        if not isinstance(name, str) or not name or "." in name:
            raise ValueError(f"got the slave name {name!r}; expected a non-empty name without '.'")
        if not isinstance(spec, dict):
            raise ValueError(f"slave '{name}': expected a mapping ({{from: components}}, {{from: controller}} or "
                             f"{{fmu: path}}), got {spec!r}")
        unknown = [k for k in spec if k not in _SLAVE_KEYS]
        if unknown:
            raise ValueError(f"slave '{name}': got an unknown key '{unknown[0]}'"
                             f"{suggest(str(unknown[0]), _SLAVE_KEYS)}; expected one of: {', '.join(_SLAVE_KEYS)}")
        try:
            m = CosimSlaveModel.model_validate(spec)
        except ValidationError as err:
            e = err.errors()[0]
            key = ".".join(str(p) for p in e["loc"] if not str(p).startswith(("float", "list["))) or "?"
            msg = e["msg"].removeprefix("Value error, ").replace("Input should be", "expected")
            raise ValueError(f"slave '{name}': {key}: {msg}, got {e['input']!r}") from None
        if (m.source is None) == (m.fmu is None):
            both = "both 'from' and" if m.fmu else "neither 'from' nor"
            raise ValueError(f"slave '{name}': got {both} 'fmu'; give exactly "
                             "one ({from: components}, {from: controller} or {fmu: path})")
        misplaced = [k for k, ok in (("fmi", m.source == "controller"), ("interface", m.fmu is not None),
                                     ("parameters", m.fmu is not None), ("start", m.fmu is not None))
                     if k in spec and not ok]
        if misplaced:
            raise ValueError(f"slave '{name}': got '{misplaced[0]}', which applies to "
                             + ("{from: controller}" if misplaced[0] == "fmi" else "an {fmu: path} slave") + " only")
        out[name] = m
    for source in ("components", "controller"):
        named = [n for n, m in out.items() if m.source == source]
        if len(named) > 1:
            raise ValueError(f"slaves {', '.join(named)}: got 'from: {source}' {len(named)} times; it may appear once")
    return out


def _cosim_connections(pairs):
    """Each connection a pair [slave.output, slave.input] of 'slave.variable' names."""
    if pairs is None:
        return None
    if not isinstance(pairs, list):
        raise ValueError(f"expected a list of pairs [slave.output, slave.input], got {pairs!r}")
    for k, pair in enumerate(pairs):
        ok = (isinstance(pair, (list, tuple)) and len(pair) == 2
              and all(isinstance(e, str) and "." in e.strip(".") for e in pair))
        if not ok:
            raise ValueError(f"connection {k + 1}: expected a pair [slave.output, slave.input] "
                             f"(e.g. [plant.finger1.q[1], controller.finger1.q[1]]), got {pair!r}")
    return [tuple(p) for p in pairs]


def _default_slaves():
    return _slave_specs({"plant": {"from": "components"}, "controller": {"from": "controller"}})


class CosimulationModel(_Strict):
    """The co-simulation `blindgrasp cosim` runs (cosim/master.py; the CLI's options override)."""
    slaves: Annotated[dict[str, CosimSlaveModel], BeforeValidator(_slave_specs)] = Field(
        default_factory=_default_slaves, description="name -> {from: components} | {from: controller, fmi: 2} | "
                                                     "{fmu: path}; default: plant and controller")
    connections: Annotated[list[tuple[str, str]] | None, BeforeValidator(_cosim_connections)] = Field(
        None, description="pairs [slave.output, slave.input], e.g. [plant.finger1.q[1], controller.finger1.q[1]]; "
                          "default: from the scenario's own connections (plant <-> controller)")
    step: Number = Field(2.5e-4, gt=0, description="communication step h [s]")
    algorithm: Literal["gauss-seidel", "jacobi"] = Field("gauss-seidel", description="master algorithm")
    coupling: Literal["zoh", "jacobian"] = Field(
        "zoh", description="zoh: inputs held over the step; jacobian: the plant integrates with the controller "
                           "linearised, u_k + du/dy (y - y_k) (cosim.coupling.JacobianCoupling)")
    order: list[str] | None = Field(None, description="stepping order of the slaves (default: as listed)")


class ScenarioModel(_Strict):
    name: str = Field(min_length=1, description="the scenario's name (figures, summaries)")
    description: str = Field("", description="one line for figure titles")
    extends: str | None = Field(None, description="a scenario file this one changes (relative to this "
                                "file): mappings merge, lists and values replace, null removes")
    components: dict[str, dict[str, Any]] = Field(
        description="name -> {type: <component type>, parameter: value, ...} (`blindgrasp components`)")
    connections: list[tuple[str, str]] = Field(description="pairs [component.port, component.port]")
    initial: InitialModel = Field(default_factory=InitialModel)
    simulation: SimulationModel = Field(default_factory=SimulationModel)
    output: OutputModel = Field(default_factory=OutputModel)
    solver: SolverModel = Field(default_factory=SolverModel)
    judgement: JudgementModel = Field(default_factory=JudgementModel)
    cosimulation: CosimulationModel = Field(default_factory=CosimulationModel)


def quantity(value, where: str) -> float:
    """A number, or a string '<number> <unit>' converted to SI (blindgrasp/quantities.py)."""
    return parse(value, where)[0]


def _or_none(value):
    """The solver layer's spelling of off: None."""
    return None if value == "off" else value


class Scenario:
    """A loaded scenario: the validated model, the system it builds and the settings."""

    def __init__(self, model: ScenarioModel, source: str = "<scenario>", data: dict | None = None,
                 overrides: list[str] = (), origins: Origins | None = None, files: list[str] = ()):
        self.model = model
        self.source = source
        self.data = data if data is not None else model.model_dump()   # the resolved document
        self.overrides = list(overrides)                                 # as given (--set), in order
        self.origins = origins if origins is not None else Origins(source=source)  # path -> Origin
        self.files = list(files) or [source]                             # the extends chain, base first
        self._built: System | None = None                                # build()'s, once built

    def to_yaml(self) -> str:
        """The resolved scenario (after extends and overrides) as YAML: what was actually run."""
        return yamlfile.dump(self.data)

    @classmethod
    def load(cls, path: str | Path, overrides: list[str] = ()) -> "Scenario":
        """Read a scenario file, resolve its `extends` chain, apply `key.path=value` overrides."""
        path = Path(path)
        data, origins, files = resolve(path)
        for item in overrides:
            apply_override(data, origins, item, ScenarioModel)
        return cls.from_dict(data, str(path), overrides, origins, files)

    @classmethod
    def from_dict(cls, data: dict, source: str = "<scenario>", overrides: list[str] = (),
                  origins: Origins | None = None, files: list[str] = ()) -> "Scenario":
        """Validate a document; `extends` in it is resolved relative to the source's folder."""
        origins = origins if origins is not None else Origins(source=source)
        if not isinstance(data, dict):
            raise ScenarioError(f"{source}: expected a mapping (name, components, connections, ...)")
        if data.get("extends") is not None:
            data, origins, files = _extend_dict(data, source, origins)
        try:
            model = ScenarioModel.model_validate(data)
        except ValidationError as err:
            raise ScenarioError(schema_message(ScenarioModel, err, origins)) from None
        scenario = cls(model, source, data, overrides, origins, files)
        scenario._check()
        return scenario

    def where(self, *path) -> str:
        """`file:line: key.path` of an entry, for messages."""
        return self.origins.where(tuple(path))

    def initial_where(self, err) -> str:
        """An initialisation error with the place of the entry it names (file:line of the value,
        free guess or condition, or the --set that gave it), else of the `initial:` section."""
        text = str(err)
        m = re.search(r"'([^']+)'", text)
        name = m.group(1) if m else ""
        ini = self.model.initial
        base, _, k = name.partition("[")
        at = ("initial",)
        for section in ("values", "free"):
            entries = getattr(ini, section)
            if name in entries:
                at = ("initial", section, name)
            elif base in entries and k and isinstance(entries[base], list):
                at = ("initial", section, base, int(k.rstrip("]")) - 1)
            if len(at) > 1:
                break
        if len(at) == 1 and name in ini.conditions:
            at = ("initial", "conditions", ini.conditions.index(name))
        return f"{self.where(*at)}: {text}"

    # -- checks that need no components built ---------------------------------------------------
    def _check(self):
        for name, spec in self.model.components.items():
            self._check_spec(name, spec)
        sim = self.model.simulation
        if sim.output_interval > sim.stop_time:
            raise ScenarioError(f"{self.where('simulation', 'output_interval')}: {sim.output_interval:g} s "
                                f"is longer than stop_time = {sim.stop_time:g} s; expected output_interval "
                                "<= stop_time")
        self.check_sample_budget()

    def _check_spec(self, name, spec):
        at = ("components", name)
        if "type" not in spec:
            raise ScenarioError(f"{self.where(*at)}: component '{name}' needs a 'type' (one of "
                                f"{', '.join(COMPONENT_TYPES)})")
        type_name = spec["type"]
        cls = COMPONENT_TYPES.get(type_name) if isinstance(type_name, str) else None
        if cls is None:
            raise ScenarioError(f"{self.where(*at, 'type')}: component '{name}': unknown type '{type_name}'"
                                f"{suggest(type_name, COMPONENT_TYPES)}; known types: "
                                f"{', '.join(COMPONENT_TYPES)} (`blindgrasp components` lists them)")
        accepted = constructor_parameters(cls)
        for key in spec:
            if key != "type" and key not in accepted:
                raise ScenarioError(f"{self.where(*at, key)}: component '{name}' ({type_name}): unknown "
                                    f"parameter '{key}'{suggest(key, accepted)}; accepted: "
                                    f"{', '.join(accepted)}")
        missing = [p for p, default in accepted.items() if default is inspect.Parameter.empty and p not in spec]
        if missing:
            raise ScenarioError(f"{self.where(*at)}: component '{name}' ({type_name}): missing parameter(s) "
                                f"{', '.join(missing)}")

    def check_sample_budget(self, n_columns: int | None = None):
        """Refuse a horizon whose samples (x n_columns values of 8 bytes) exceed SAMPLE_BUDGET;
        without n_columns (nothing built yet) a single column is the lower bound checked."""
        sim = self.model.simulation
        n = math.floor(sim.stop_time / sim.output_interval + 0.5) + 1
        need = 8.0 * n * (n_columns or 1)
        if need <= SAMPLE_BUDGET:
            return
        head = (f"{self.where('simulation', 'stop_time')}: {sim.stop_time:g} s sampled every "
                f"{sim.output_interval:g} s is {n:.3g} samples")
        budget = f"the memory budget of {SAMPLE_BUDGET / 2 ** 20:g} MiB for results (blindgrasp.scenario.SAMPLE_BUDGET)"
        if n_columns is None:
            raise ScenarioError(f"{head}, {need / 2 ** 20:.3g} MiB even for a single column, above {budget}: "
                                "raise simulation.output_interval (a run keeps one column per variable, "
                                "about 200 for paper_2d), or shorten simulation.stop_time")
        most = max(SAMPLE_BUDGET // (8 * n_columns) - 1, 1)
        raise ScenarioError(f"{head} x {n_columns} columns = {need / 2 ** 20:.3g} MiB, above {budget}: set "
                            f"simulation.output_interval to at least {sim.stop_time / most:.3g} s, or shorten "
                            "simulation.stop_time")

    # -- building ------------------------------------------------------------------------------
    def build(self) -> System:
        """Components in dependency order (a controller after the fingers it refers to), then connections.

        Built once per Scenario (its document does not change after loading): a run, its plant slave,
        its controller FMU and its report each ask for the system (37 ms for paper_2d, 55 ms for
        paper_3d each time). Later calls return the same system with its bindings resolved again
        against it (a plant system made from its components rebinds them; flatten does the same)."""
        if self._built is None:
            self._built = self._build()
        else:
            self._built.rebind()
        return self._built

    def _build(self) -> System:
        system = System(self.model.name)
        pending = dict(self.model.components)
        while pending:
            progress = False
            for name, spec in list(pending.items()):
                refs = _references(spec)
                if any(r in pending for r in refs):
                    continue
                for r in refs:
                    if r not in system.components:
                        raise ScenarioError(f"{self.where('components', name)}: component '{name}' refers to "
                                            f"unknown component '{r}'{suggest(r, self.model.components)}")
                system.add(self._component(name, spec, system))
                del pending[name]
                progress = True
            if not progress:
                raise ScenarioError(f"{self.source}: components refer to each other in a cycle: "
                                    f"{', '.join(pending)}")
        self._connect(system)
        self._check_initial(system)
        return system

    def _component(self, name, spec, system):
        spec = dict(spec)
        type_name = spec.pop("type")
        cls = COMPONENT_TYPES[type_name]
        kwargs, units = {}, {}
        for key, value in spec.items():
            if key in getattr(cls, "references", ()):
                if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                    raise ScenarioError(f"{self.where('components', name, key)}: expected a list of component "
                                        f"names, got {value!r}")
                kwargs[key] = [system.components[r] for r in value]
            elif key == "handedness" or key in getattr(cls, "structural", ()):
                kwargs[key] = value
            else:
                units[key] = []
                kwargs[key] = numbers(value, f"{self.where('components', name, key)}: component '{name}': "
                                             f"parameter '{key}'", units[key])
        try:
            component = cls(name, **kwargs)
        except ModelError as err:        # point at the parameter's line when the message names one
            m = re.search(r"parameter '([\w.]+?)(?:\[\d+\])?'", str(err))
            key = tuple(m.group(1).split(".")) if m else ()
            at = ("components", name) + (key if key[:1] and key[0] in spec else ())
            raise ScenarioError(f"{self.where(*at)}: {err}") from None
        for key, given in units.items():
            check_given(component, key, given, self.where('components', name, key))
        for key, message in plausible.doubtful(component):
            warnings.warn(f"{self.where('components', name, *key)}: component '{name}' ({type_name}): {message}",
                          ScenarioWarning, stacklevel=2)
        return component

    def _connect(self, system: System):
        """The connections, each checked: known ports, listed once, a physical port joined once."""
        seen, partners = {}, {}
        for k, pair in enumerate(self.model.connections):
            where = self.where("connections", k)
            a, b = (self._port(system, path, where) for path in pair)
            if a is b:
                raise ScenarioError(f"{where}: [{a.path}, {b.path}] connects a port to itself")
            key = frozenset((a.path, b.path))
            if key in seen:
                raise ScenarioError(f"{where}: connection [{pair[0]}, {pair[1]}] is listed twice (first as "
                                    f"connections[{seen[key] + 1}]); list each connection once")
            seen[key] = k
            for p, q in ((a, b), (b, a)):
                if p.direction != "output" and p.path in partners:
                    j, other = partners[p.path]
                    kind = "physical (acausal)" if p.direction is None else "signal input"
                    raise ScenarioError(f"{where}: {p.path} is already connected to {other} (connections"
                                        f"[{j + 1}]) and here to {q.path}: a {kind} {p.type_name} port may be "
                                        "connected once (only signal outputs fan out)")
            for p, q in ((a, b), (b, a)):
                partners.setdefault(p.path, (k, q.path))
            try:
                system.connect(a, b)
            except ModelError as err:
                raise ScenarioError(f"{where}: {err}") from None

    def _port(self, system, path, where):
        comp, dot, port = path.partition(".")
        if not dot or not comp or not port:
            raise ScenarioError(f"{where}: '{path}': expected 'component.port'")
        if comp not in system.components:
            raise ScenarioError(f"{where}: '{path}': unknown component '{comp}'{suggest(comp, system.components)}"
                                f"; components are: {', '.join(system.components)}")
        c = system.components[comp]
        if port not in c.ports:
            raise ScenarioError(f"{where}: '{path}': component '{comp}' ({c.type_name}) has no port '{port}'"
                                f"{suggest(port, c.ports)}; its ports are: {', '.join(c.ports)}")
        return c.ports[port]

    def _check_initial(self, system: System):
        """A vector initial value has the state's length (a missing entry would silently be 0)."""
        sizes = {v.name: v.symbol.numel() for c in system.components.values() for v, _ in c.states}
        state_units = {v.name: v.unit for c in system.components.values() for v, _ in c.states}
        for section in ("values", "free"):
            for name, value in getattr(self.model.initial, section).items():
                base = name.partition("[")[0]
                for item in value if isinstance(value, list) else [value]:
                    unit = parse(item, self.where("initial", section, name))[1]
                    if base in state_units:
                        check(unit, item, state_units[base], f"{self.where('initial', section, name)}: state {name}")
                if name not in sizes or not isinstance(value, list) and sizes[name] == 1:
                    continue                      # unknown names: the initialisation lists the states
                n = sizes[name]
                if not isinstance(value, list):
                    raise ScenarioError(f"{self.where('initial', section, name)}: {name} has {n} entries "
                                        f"({name}[1] .. {name}[{n}]); expected a list of {n} values, or "
                                        f"name[k] for one entry, got {value!r}")
                if len(value) != n:
                    what = "a scalar state" if n == 1 else f"{n} entries ({name}[1] .. {name}[{n}])"
                    raise ScenarioError(f"{self.where('initial', section, name)}: {len(value)} values for "
                                        f"{name}, which has {what}; give all {n} (or name[k] for some)")

    def initial_spec(self) -> InitialSpec:
        ini = self.model.initial
        return InitialSpec(self._expand(ini.values, "values"), self._expand(ini.free, "free"),
                           list(ini.conditions))

    def _expand(self, values: dict, section) -> dict[str, float]:
        out = {}
        for name, v in values.items():
            where = self.where("initial", section, name)
            if isinstance(v, list):
                for k, item in enumerate(v):
                    out[f"{name}[{k + 1}]"] = quantity(item, f"{where}[{k + 1}]")
            else:
                out[name] = quantity(v, where)
        return out

    def solver_options(self) -> SolverOptions:
        return SolverOptions(**self.model.solver.model_dump())

    def problem(self) -> Problem:
        """The scenario as the solver layer sees it (no YAML, no file)."""
        sim = self.model.simulation
        return Problem(self.model.name, self.build, self.initial_spec(), self.solver_options(),
                       sim.stop_time, sim.output_interval, sim.on_contact_loss, _or_none(sim.max_wall_time),
                       self.source, self.model.description,
                       JudgementSettings(**{k: _or_none(v) for k, v in self.model.judgement.model_dump().items()}),
                       self.to_yaml())


def _references(spec):
    cls = COMPONENT_TYPES.get(spec.get("type"))
    refs = []
    for key in getattr(cls, "references", ()):
        value = spec.get(key, [])
        refs += value if isinstance(value, list) else [value]
    return [r for r in refs if isinstance(r, str)]


def _extend_dict(data, source, origins):
    """A document given as a dict with `extends`: the base resolved relative to source's folder."""
    data = dict(data)
    ref = data.pop("extends")
    if not isinstance(ref, str):
        raise ScenarioError(f"{source}: extends: expected the name of one scenario file, got {ref!r}")
    folder = Path(source).parent if Path(source).suffix else Path.cwd()
    base_path = folder / ref
    if not base_path.exists():
        raise ScenarioError(f"{source}: extends: no such file '{ref}' (looked for {shown(base_path)})")
    base, base_origins, files = resolve(base_path, shown(base_path))
    base_origins.source = source
    return merge(base, data, base_origins, origins, ()), base_origins, files + [source]
