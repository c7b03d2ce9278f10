"""An FMI 2.0 / 3.0 Co-Simulation FMU as a slave, through fmpy (FMU2Slave / FMU3Slave).

The FMI version is read from the FMU's modelDescription. Parameter start values may be overridden,
and so may the start value of any variable that can be set before initialisation (`start`: inputs,
parameters, states and other variables with initial = "exact" or "approx" that are not constants,
FMI 2.0 2.2.7 / FMI 3.0 2.4.7.5 "initial"); both are set after instantiation, before
initialisation. Inputs set between `setup` and `exit_initialization` are set in Initialization
Mode, so values the FMU captures at exitInitializationMode (the controller's q_i(0)) are the
initial inputs the master passed.
Messages the FMU logs are kept and quoted when a call fails.

Variables. The master exchanges numbers: FMI 2 Real, Integer, Enumeration and Boolean; FMI 3
Float64, Float32, Int8..UInt64, Enumeration and Boolean. Integer and Boolean values travel as
floats and are converted back when set (a value that is not an integer in the type's range, or a
Boolean other than 0 / 1, is refused naming the variable). String, Binary and Clock variables are
left out of `inputs` / `outputs` and listed in `unsupported`: connecting, recording or setting one
is a clear error naming it, an FMU that merely has one runs. FMI 3 array variables (FMI 3.0,
2.4.7.4 "Dimension"; sizes from the Dimension start values or the structural parameters they name,
as fmpy resolves them) appear element-wise as `name[k]` (1-based; `name[i,j]` for more dimensions,
row-major, FMI 3.0 2.2.6.3 "serialization of arrays"); `expand("name")` lists a whole array's
elements, so that whole arrays can be connected.

Direct feedthrough comes from the ModelStructure (FMI 2.0 2.2.8 `<Outputs><Unknown dependencies>`,
FMI 3.0 2.4.8 `<Output dependencies>`): an output without a `dependencies` attribute depends on all
inputs (both standards), one with an empty list on none. The master uses it to find algebraic loops.

Calling sequences (cited from the standards):
  - FMI 3.0, 4.2.1 "State: Step Mode": "Calling fmi3Get{VariableType} is not allowed after
    fmi3Set{VariableType} without calling fmi3DoStep in between." An FMI 3 slave therefore says
    `outputs_after_set = False` (the master reads it only after exit_initialization and after each
    do_step), and `get` refuses, with a SlaveError, to break that rule. In Initialization Mode
    get after set is allowed (that is how algebraic loops are settled there) and FMI 2 has no
    such rule.
  - A doStep that returns Discard, Error or Fatal raises a SlaveError naming the slave, the
    communication point and the FMI status (`slave`, `time`, `fmi_status`). An FMI 3 doStep that
    returns early (earlyReturn = true, FMI 3.0 4.2.1 "fmi3DoStep", only allowed when the master
    instantiated with earlyReturnAllowed: `early_return_allowed=True`) raises a SlaveError with
    the time it reached (lastSuccessfulTime) and fmi_status "fmi3OK (earlyReturn)": this master
    does not yet restart the other slaves from an intermediate time.
  - A slave that asks to end the simulation: FMI 3 doStep's terminateSimulation = true (FMI 3.0,
    4.2.1), FMI 2 doStep returning fmi2Discard with fmi2GetBooleanStatus(fmi2Terminated) = true
    (FMI 2.0, 4.2.3; the time from fmi2GetRealStatus(fmi2LastSuccessfulTime)). At the end of the
    step: `terminated` is set (slave.Terminated) and the master ends the run there, normally;
    before it: Terminated is raised. Afterwards the FMU takes no inputs (FMI 2.0: in state
    "stepFailed" only fmi2Get*, the status functions and fmi2Terminate are allowed): `set` does
    nothing, `get` reads its final outputs.
Parameters are checked when the slave is made: a value that is not a number, not an integer of the
variable's type (Integer, Enumeration: one of its items), not a Boolean, or outside the variable's
min / max is refused naming the parameter and what it expects. An FMU that has only Scheduled
Execution (FMI 3.0, chapter 5: the importer activates model partitions by clocks) is refused.
DefaultExperiment: `default_experiment` gives (startTime, stopTime, stepSize) for the master's
defaults; its tolerance, when given, is passed to fmi2SetupExperiment / fmi3EnterInitializationMode.
"""
from __future__ import annotations

import itertools
import math
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException

from .fmi_direct import DoStep, Values, allowed
from .slave import CosimError, Slave, SlaveError, Terminated

_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
# FMI type -> (fmpy accessor suffix, integer range or None for floats / "bool")
_NUMERIC = {
    2: {"Real": ("Real", None), "Integer": ("Integer", (-2**31, 2**31 - 1)),
        "Enumeration": ("Integer", (-2**31, 2**31 - 1)), "Boolean": ("Boolean", "bool")},
    3: {"Float64": ("Float64", None), "Float32": ("Float32", None), "Boolean": ("Boolean", "bool"),
        "Enumeration": ("Int64", (-2**63, 2**63 - 1)),
        **{f"{s}Int{b}": (f"{s}Int{b}", (0, 2**b - 1) if s else (-2**(b - 1), 2**(b - 1) - 1))
           for s in ("", "U") for b in (8, 16, 32, 64)}},
}
_REFUSED = ("String", "Binary", "Clock")


def _number(x) -> float | None:
    return None if x is None else float(x)


def _element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """name[1], name[2], ... (row-major; name[i,j] for two and more dimensions)."""
    if not shape:
        return [name]
    return [f"{name}[{','.join(str(i + 1) for i in idx)}]" for idx in itertools.product(*(range(n) for n in shape))]


class _Element:
    """Where a scalar the master sees lives: variable vr of FMI type `type`, element `index` of `size`."""

    __slots__ = ("name", "variable", "vr", "type", "index", "size", "causality", "variability")

    def __init__(self, name, v, index, size):
        self.name, self.variable, self.vr, self.type = name, v.name, v.valueReference, v.type
        self.index, self.size, self.causality, self.variability = index, size, v.causality, v.variability


class FmuSlave(Slave):
    """A Co-Simulation FMU (FMI 2.0 or 3.0): numeric and Boolean inputs, outputs and parameters.

    path        the .fmu file
    name        slave name (default: the model identifier)
    parameters  name -> start value, overriding the modelDescription's start values (an array
                element as name[k], or a whole array as a list)
    workdir     where to extract the FMU (default: a temporary directory removed by terminate)
    logging     switch the FMU's debug logging on (its messages go to `messages`)
    early_return_allowed  FMI 3: instantiate with earlyReturnAllowed (an early return is reported)
    start       name -> start value of any variable settable before initialisation (inputs,
                parameters, states: initial exact or approx, not constant), set after the parameters
    """

    interface = "CoSimulation"

    def __init__(self, path: str | Path, name: str | None = None, parameters: Mapping[str, object] | None = None,
                 workdir: str | Path | None = None, logging: bool = False, early_return_allowed: bool = False,
                 start: Mapping[str, object] | None = None):
        self.path = Path(path)
        if not self.path.is_file():
            raise CosimError(f"FMU {self.path}: no such file")
        md = read_model_description(str(self.path))
        if md.fmiVersion not in ("2.0", "3.0"):
            raise CosimError(f"FMU {self.path}: FMI {md.fmiVersion} is not supported (2.0 and 3.0 are)")
        kind = md.coSimulation if self.interface == "CoSimulation" else md.modelExchange
        if md.coSimulation is None and md.modelExchange is None and getattr(md, "scheduledExecution", None):
            raise CosimError(f"FMU {self.path}: has only the Scheduled Execution interface (FMI 3.0, chapter 5: "
                             "the importer activates its model partitions by clocks); this master runs "
                             "Co-Simulation and Model Exchange FMUs")
        if kind is None:
            other = "Model Exchange (use MeSlave)" if self.interface == "CoSimulation" else "Co-Simulation (use FmuSlave)"
            raise CosimError(f"FMU {self.path}: has no {self.interface} interface; it is {other}")
        self.model_identifier = kind.modelIdentifier
        super().__init__(name or kind.modelIdentifier)
        self.model_description = md
        self.fmi_version = int(md.fmiVersion[0])
        self.outputs_after_set = self.fmi_version == 2 or self.interface != "CoSimulation"
        self.early_return_allowed = early_return_allowed
        self._step_mode = False                 # after exit_initialization
        self._set_since_step = False            # in Step Mode: inputs set since the last doStep
        self.logging = logging
        self.messages: list[str] = []
        self._logged = np.zeros(1, dtype=np.int64)   # messages logged, counted where C can read it (cosim/fused.py)
        self._scan_variables(md)
        self.parameters = self._parameter_values(parameters or {})
        self.start = self._start_values(start or {})
        self._workdir = Path(workdir) if workdir is not None else None
        self._unzipdir: Path | None = None
        self._owns_unzipdir = False
        self._fmu = None
        self._plans: dict[tuple, list] = {}
        self._set_plans: dict[tuple, list] = {}
        self._direct_step: DoStep | None = None

    # -- variables -----------------------------------------------------------------------------
    def _scan_variables(self, md):
        types = _NUMERIC[self.fmi_version]
        self._variables = {v.name: v for v in md.modelVariables}
        self._elements: dict[str, _Element] = {}
        self.arrays: dict[str, list[str]] = {}
        self.unsupported: dict[str, str] = {}
        groups: dict[str, list[str]] = {"input": [], "output": [], "parameter": []}
        self._by_variable: dict[str, list[str]] = {}
        for v in md.modelVariables:
            shape = tuple(getattr(v, "shape", None) or ())
            names = _element_names(v.name, shape)
            if shape:
                self.arrays[v.name] = names
            if v.type in _REFUSED or v.type not in types:
                if v.causality in groups:
                    for n in [v.name, *names]:
                        self.unsupported[n] = v.type
                continue
            size = len(names)
            for k, n in enumerate(names):
                self._elements[n] = _Element(n, v, k if shape else None, size)
            self._by_variable[v.name] = names
            if v.causality in groups:
                groups[v.causality] += names
        self._inputs, self._outputs, self.parameter_names = groups["input"], groups["output"], groups["parameter"]
        self._input_set = set(self._inputs)
        # current values of input / parameter arrays: an array is set whole (FMI 3.0 2.2.6.3)
        self._array_values: dict[int, np.ndarray] = {}
        for v in md.modelVariables:
            if v.name in self.arrays and v.name in self._by_variable and v.causality in ("input", "parameter"):
                start = np.zeros(len(self.arrays[v.name]))
                if v.start is not None:
                    vals = [float(x) for x in str(v.start).replace(",", " ").split()]
                    start[:] = vals if len(vals) == len(start) else vals[0]
                self._array_values[v.valueReference] = start
        self._feedthrough = self._read_dependencies(md)

    def _read_dependencies(self, md) -> dict[str, set[str]]:
        """output element -> input elements it depends on directly (ModelStructure Outputs)."""
        inputs = set(self._inputs)
        declared = {}
        for u in md.outputs:
            v = u.variable
            deps = (set(self._inputs) if u.dependencies is None else
                    {n for d in u.dependencies for n in self._by_variable.get(d.name, [d.name]) if n in inputs})
            for n in self._by_variable.get(v.name, [v.name]):
                declared[n] = deps
        return {n: declared.get(n, set(self._inputs)) for n in self._outputs}

    def feedthrough(self) -> dict[str, set[str]]:
        """Output -> the inputs it depends on directly (from the ModelStructure)."""
        return {k: set(v) for k, v in self._feedthrough.items()}

    def expand(self, name: str) -> list[str]:
        """The elements of the array variable `name` (name[1], ...), or [name] for a scalar."""
        return list(self.arrays.get(name, [name]))

    def _elementwise(self, given: Mapping[str, object], what: str, plural: str):
        """(element name, value) of name -> value (a whole array as a list of its elements); String,
        Binary and Clock variables and a wrong number of values refused, naming `what` and the name."""
        for n, v in given.items():
            if n in self.unsupported:
                raise CosimError(f"FMU {self.path}: {what} '{n}' is a {self.unsupported[n]} variable; "
                                 f"only numeric and Boolean {plural} can be set")
            names = self.arrays.get(n, [n])
            vals = list(v) if isinstance(v, (list, tuple, np.ndarray)) else [v]
            if len(names) != len(vals):
                raise CosimError(f"FMU {self.path}: {what} '{n}' has {len(names)} elements, given {len(vals)}")
            yield from zip(names, vals)

    def _parameter_values(self, given: Mapping[str, object]) -> dict[str, float]:
        out = {}
        for e, x in self._elementwise(given, "parameter", "parameters"):
            if e not in self.parameter_names:
                raise CosimError(f"FMU {self.path}: unknown parameter '{e}'; parameters are: "
                                 f"{', '.join(self.parameter_names) or 'none'}")
            out[e] = self._parameter_value(self._elements[e], x)
        return out

    def model_variable(self, name: str):
        """The modelDescription's variable (fmpy ModelVariable) an element name (x, y[2]) belongs to."""
        e = self._elements.get(name)
        if e is None:
            raise CosimError(f"FMU {self.path}: no variable '{name}'")
        return self._variables[e.variable]

    def unit(self, name: str) -> str | None:
        """The unit of a variable (its own, else its declared type's), None if it has none."""
        v = self.model_variable(name)
        return v.unit or (getattr(v.declaredType, "unit", None) if v.declaredType is not None else None)

    def settable(self) -> list[str]:
        """The scalar variables whose value may be set before initialisation (the `start` names):
        not constant, initial "exact" or "approx" (fmpy fills in the standards' defaults: inputs and
        parameters are exact, calculated parameters and outputs calculated unless declared)."""
        ok = {v.name for v in self.model_description.modelVariables
              if v.variability != "constant" and v.initial in ("exact", "approx")}
        return [n for n, e in self._elements.items() if e.variable in ok]

    def _start_values(self, given: Mapping[str, object]) -> dict[str, float]:
        """name (an element, or a whole array as a list) -> start value, each checked settable."""
        out = {}
        if not given:
            return out
        settable = self.settable()
        allowed_names = set(settable)
        for e, x in self._elementwise(given, "start value of", "start values"):
            if e not in self._elements:
                raise CosimError(f"FMU {self.path}: start value of '{e}': the FMU has no such variable; settable "
                                 f"before initialisation are: {', '.join(settable) or 'none'}")
            if e not in allowed_names:
                mv = self._variables[self._elements[e].variable]
                raise CosimError(f"FMU {self.path}: start value of '{e}': it cannot be set before initialisation "
                                 f"(causality {mv.causality}, variability {mv.variability}, initial {mv.initial}); "
                                 "settable are the variables that are not constant and have initial exact or "
                                 f"approx: {', '.join(settable) or 'none'}")
            out[e] = float(x)
        return out

    def _parameter_value(self, e: _Element, x) -> float:
        """x as the number parameter e takes, else a CosimError naming e and what it expects."""
        def refuse(expected):
            raise CosimError(f"FMU {self.path}: parameter '{e.name}' = {x!r}: expected {expected}")
        kind = _NUMERIC[self.fmi_version][e.type][1]
        if kind == "bool":
            if isinstance(x, (bool, np.bool_)) or (isinstance(x, (int, float, np.number)) and x in (0, 1)):
                return float(x)
            refuse("a Boolean (true / false, or 1 / 0)")
        if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.number, str)):
            refuse(f"a number ({e.type})")
        try:
            value = float(x)
        except ValueError:
            refuse(f"a number ({e.type})")
        if not math.isfinite(value):
            refuse(f"a finite number ({e.type})")
        problem = self._type_problem(e, value)
        if problem:
            refuse(f"{problem} ({e.type})")
        v = self._variables[e.variable]
        lo, hi = (_number(getattr(v, a, None) if getattr(v, a, None) is not None
                          else getattr(v.declaredType, a, None)) for a in ("min", "max"))
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            refuse(f"a value in the variable's range [{lo if lo is not None else '-inf'}, "
                   f"{hi if hi is not None else 'inf'}] (its min / max)")
        items = getattr(v.declaredType, "items", None) if e.type == "Enumeration" else None
        if items and int(value) not in {int(i.value) for i in items}:
            refuse(f"one of the values of its Enumeration type {v.declaredType.name}: "
                   + ", ".join(f"{i.value} ({i.name})" for i in items))
        return value

    def _check_known(self, names, what):
        for n in names:
            if n in self.unsupported:
                raise CosimError(f"slave '{self.name}': {n} is a {self.unsupported[n]} variable; the master "
                                 "exchanges numeric and Boolean values only (strings, binaries and clocks "
                                 "are not supported)")
        self._check_names(names, self._outputs if what == "output" else self._inputs, what)

    @property
    def default_experiment(self) -> tuple[float | None, float | None, float | None]:
        """(startTime, stopTime, stepSize) of the FMU's DefaultExperiment (None where not given)."""
        ex = self.model_description.defaultExperiment
        if ex is None:
            return (None, None, None)
        return (_number(ex.startTime), _number(ex.stopTime), _number(ex.stepSize))

    # -- life cycle ----------------------------------------------------------------------------
    def setup(self, t0: float):
        if self._fmu is not None:
            self.terminate()
        if self._unzipdir is None:
            if self._workdir is None:
                self._unzipdir = Path(tempfile.mkdtemp(prefix=f"cosim_{self.name}_"))
                self._owns_unzipdir = True
            else:
                self._unzipdir = self._workdir
                self._unzipdir.mkdir(parents=True, exist_ok=True)
            extract(str(self.path), str(self._unzipdir))
        md = self.model_description
        self.messages.clear()
        self._array_values = {vr: a.copy() for vr, a in self._array_values.items()}
        kw = dict(guid=md.guid, unzipDirectory=str(self._unzipdir),
                  modelIdentifier=self.model_identifier, instanceName=self.name)
        self._call("instantiate", self._instantiate, kw)
        if self.parameters:
            self._set_values(self.parameters, "set parameters")
        if self.start:
            self._set_values(self.start, "set start values")
        self.tolerance = tol = self._experiment_tolerance()
        self._set_since_step = False
        self.terminated = None
        self.t = float(t0)
        if self.fmi_version == 2:
            self._call("fmi2SetupExperiment", self._fmu.setupExperiment, tolerance=tol, startTime=t0)
            self._call("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)
        else:
            self._call("fmi3EnterInitializationMode", self._fmu.enterInitializationMode, tolerance=tol,
                       startTime=t0)
        self._step_mode = False

    def _experiment_tolerance(self) -> float | None:
        """The relative tolerance passed to fmi2SetupExperiment / fmi3EnterInitializationMode:
        the DefaultExperiment's (None: not defined)."""
        ex = self.model_description.defaultExperiment
        return _number(ex.tolerance) if ex is not None else None

    def _instantiate(self, kw):
        if self.fmi_version == 2:
            from fmpy.fmi2 import FMU2Model, FMU2Slave

            from .fmi2_logger import callbacks

            self._fmu = (FMU2Slave if self.interface == "CoSimulation" else FMU2Model)(**kw)
            cb, keep = callbacks(self._log2)    # this instance's own logger (cosim/fmi2_logger.py)
            self._callbacks = (cb, keep)        # alive while the instance exists
            self._fmu.instantiate(callbacks=cb, loggingOn=self.logging)
        elif self.interface == "CoSimulation":
            from fmpy.fmi3 import FMU3Slave

            self._fmu = FMU3Slave(**kw)
            self._fmu.instantiate(loggingOn=self.logging, logMessage=self._log3,
                                  earlyReturnAllowed=self.early_return_allowed)
        else:
            from fmpy.fmi3 import FMU3Model

            self._fmu = FMU3Model(**kw)
            self._fmu.instantiate(loggingOn=self.logging, logMessage=self._log3)

    def _log2(self, env, instance, status, category, message):
        self.messages.append(message.decode(errors="replace"))
        self._logged[0] += 1

    def _log3(self, env, status, category, message):
        self.messages.append(message.decode(errors="replace"))
        self._logged[0] += 1

    def exit_initialization(self):
        self._require()
        self._call(f"fmi{self.fmi_version}ExitInitializationMode", self._fmu.exitInitializationMode)
        self._step_mode, self._set_since_step = True, False

    def set(self, values: Mapping[str, float]):
        if self.terminated is not None:
            return                      # asked to terminate: takes no more inputs (see the module)
        plan = self._set_plans.get(tuple(values))
        if type(plan) is Values:                # planned before: known Float64 inputs, a live instance
            given = list(values.values())
            if math.isfinite(sum(given)):
                plan.values[:] = given
                self._call(lambda: "set inputs " + ", ".join(f"{n} = {v}" for n, v in values.items()), plan)
                self._set_since_step = self._step_mode
                return
        self._require()
        if not self._input_set.issuperset(values):
            self._check_known([n for n in values if n not in self._input_set], "input")
        self._set_values(values, "set inputs")
        self._set_since_step = self._step_mode

    def get(self, names: Sequence[str]) -> np.ndarray:
        self._require()
        if self._set_since_step and not self.outputs_after_set:
            raise SlaveError(f"{self.name}: reading {', '.join(names)} after setting inputs without a doStep in "
                             "between: FMI 3.0 (4.2.1, Step Mode) forbids it; the outputs would be stale",
                             slave=self.name)
        plan = self._planned(names, False)
        if type(plan) is Values:             # Float64 scalars only: one direct call (cosim/fmi_direct.py)
            return self._call(plan.name, plan).copy()
        out = np.empty(len(names))
        for fn, vrs, n_values, pos, picks, what in plan:
            args = (vrs,) if self.fmi_version == 2 else (vrs, n_values)
            vals = self._call(what, fn, *args)
            out[pos] = np.asarray(vals, dtype=float)[picks]
        return out

    def _grouped(self, names, what, key) -> dict:
        """Positions in names by key(element), after checking every name is a known `what`."""
        unknown = [n for n in names if n not in self._elements]
        if unknown:
            self._check_known(unknown, what)
        groups: dict = {}
        for k, n in enumerate(names):
            groups.setdefault(key(self._elements[n]), []).append(k)
        return groups

    def _planned(self, names, setter: bool):
        """The Get (or Set) plan for names, made on first use: one direct call (Values) when they are all
        Float64 scalars of a live instance, else one call per FMI type."""
        plans, key = (self._set_plans if setter else self._plans), tuple(names)
        plan = plans.get(key)
        if plan is None:
            plan = plans[key] = self._direct_plan(key, setter) or (self._write_plan if setter else self._read_plan)(key)
        return plan

    def _direct_plan(self, names, setter: bool) -> Values | None:
        """One direct Get/Set call for names that are all Float64 (Real) scalars, else None."""
        if not allowed(self._fmu) or any(n not in self._elements for n in names):
            return None
        elements = [self._elements[n] for n in names]
        if any(e.index is not None or e.type not in ("Real", "Float64") for e in elements):
            return None
        if setter and len({e.vr for e in elements}) != len(elements):
            return None
        return Values(self._fmu, self.fmi_version, [e.vr for e in elements], setter)

    def _read_plan(self, names):
        """One getter call per FMI type: (function, vrs, nValues, positions, picks, description)."""
        by_type = self._grouped(names, "output", lambda e: e.type)
        plan = []
        for t, ks in by_type.items():
            vrs, offsets, picks, total = [], {}, [], 0
            for k in ks:
                e = self._elements[names[k]]
                if e.vr not in offsets:
                    offsets[e.vr], total = total, total + e.size
                    vrs.append(e.vr)
                picks.append(offsets[e.vr] + (e.index or 0))
            n_values = total
            fn = getattr(self._fmu, "get" + _NUMERIC[self.fmi_version][t][0])
            plan.append((fn, vrs, n_values, np.array(ks), np.array(picks), "get " + ", ".join(names[k] for k in ks)))
        return plan

    def do_step(self, t: float, h: float):
        self._require()
        v, n_before = self.fmi_version, len(self.messages)
        try:
            out = self._stepper()(t, h)
        except FMICallException as err:
            if err.status == 2 and v == 2 and self._fmi2_terminated():
                return self._terminated_at(self._fmi2_last_time(t), t, h, "fmi2DoStep returned fmi2Discard and "
                                           "fmi2GetBooleanStatus(fmi2Terminated) = fmi2True", "fmi2Discard (fmi2Terminated)",
                                           n_before)
            status = f"fmi{v}{_STATUS[err.status]}" if 0 <= err.status < len(_STATUS) else f"status {err.status}"
            what = " (the FMU rejected the step)" if err.status == 2 else ""
            call = f"fmi{v}DoStep(t = {t:.9g} s, h = {h:.9g} s)"
            raise SlaveError(f"{self.name}: {call} returned {status}{what}" + self._last_message(n_before),
                             slave=self.name, time=t, fmi_status=status) from None
        self._set_since_step = False
        self.t = t + h
        if v == 3:
            _event, terminate, early, last = out
            if terminate:
                self._terminated_at(float(last), t, h, "fmi3DoStep: terminateSimulation = true",
                                    "fmi3OK (terminateSimulation)", n_before)
            elif early:
                call = f"fmi{v}DoStep(t = {t:.9g} s, h = {h:.9g} s)"
                raise SlaveError(f"{self.name}: {call} returned early at t = {last:.9g} s (fmi3OK, earlyReturn = "
                                 "true); the master cannot continue the other slaves from there"
                                 + self._last_message(n_before), slave=self.name, time=float(last),
                                 fmi_status="fmi3OK (earlyReturn)")

    def _stepper(self):
        """The doStep callable of this instance: direct (cosim/fmi_direct.py) when allowed, else fmpy's."""
        if self._direct_step is None:
            self._direct_step = DoStep(self._fmu, self.fmi_version) if allowed(self._fmu) else self._fmu.doStep
        return self._direct_step

    def _fmi2_terminated(self) -> bool:
        """fmi2GetBooleanStatus(fmi2Terminated) after a Discard (False if the FMU cannot say)."""
        try:
            return bool(self._fmu.getBooleanStatus(3))          # fmi2Terminated
        except (FMICallException, AttributeError, OSError):
            return False

    def _fmi2_last_time(self, t: float) -> float:
        """fmi2GetRealStatus(fmi2LastSuccessfulTime); t if the FMU cannot say."""
        try:
            return float(self._fmu.getRealStatus(2))            # fmi2LastSuccessfulTime
        except (FMICallException, AttributeError, OSError):
            return t

    def _terminated_at(self, last: float, t: float, h: float, how: str, status: str, n_before: int = 0):
        """The FMU asked to end the simulation at `last` in the step (t, t + h): at its end, the
        request is kept in `terminated`; before it, raised (see the module)."""
        self._set_since_step = False
        end = t + h
        err = self._termination(last, how, status, self._last_message(n_before))
        self.t = last
        if abs(last - end) <= 1e-9 * max(1.0, abs(end)):
            self.t, self.terminated = end, err
            return
        raise err.inside_step(t, end)

    def _termination(self, time: float, how: str, status: str, said: str = "") -> Terminated:
        """The slave's request to end the simulation at `time` (`how`: the call that asked; `said`:
        the FMU's last message, quoted)."""
        return Terminated(f"{self.name} asked to terminate the simulation at t = {time:.9g} s ({how})" + said,
                          slave=self.name, time=float(time), fmi_status=status)

    def terminate(self):
        fmu, self._fmu = self._fmu, None
        self._plans, self._set_plans, self._direct_step = {}, {}, None
        if fmu is not None:
            try:
                fmu.terminate()
            except FMICallException:
                pass                          # terminating after an error: free the instance anyway
            fmu.freeInstance()                # also unloads the shared library
        if self._owns_unzipdir and self._unzipdir is not None:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            self._unzipdir, self._owns_unzipdir = None, False

    def __del__(self):
        # No FMU call from the garbage collector: an instance never terminated may log through
        # fmpy callbacks that the same collection already freed (seen as a segfault). Leaking the
        # instance is the lesser harm; the master terminates every slave it runs.
        if getattr(self, "_owns_unzipdir", False) and getattr(self, "_unzipdir", None) is not None:
            shutil.rmtree(self._unzipdir, ignore_errors=True)

    # -- helpers -------------------------------------------------------------------------------
    def _require(self):
        if self._fmu is None:
            raise SlaveError(f"{self.name}: not set up (call setup(t0) first)")

    def _type_problem(self, e: _Element, value: float) -> str | None:
        """What e's FMI type expects, if the finite `value` is not of it; None if it is."""
        kind = _NUMERIC[self.fmi_version][e.type][1]
        if kind == "bool":
            return None if value in (0.0, 1.0) else "0 or 1"
        if kind is not None and (value != round(value) or not kind[0] <= value <= kind[1]):
            return f"an integer in [{kind[0]}, {kind[1]}]"
        return None

    def _converted(self, e: _Element, value: float):
        kind = _NUMERIC[self.fmi_version][e.type][1]
        value = float(value)
        if not math.isfinite(value):
            raise SlaveError(f"{self.name}: {e.name} = {value} is not finite", slave=self.name, variable=e.name)
        if kind is None:
            return value
        problem = self._type_problem(e, value)
        if problem:
            raise SlaveError(f"{self.name}: {e.name} is {e.type}; got {value:g} (expected {problem})",
                             slave=self.name, variable=e.name)
        return bool(value) if kind == "bool" else int(value)

    def _set_values(self, values: Mapping[str, float], what):
        """Set elements by name: one setter call per FMI type (planned once per set of names); an
        array is set whole (FMI 3.0 2.2.6.3: the serialised values of all its elements)."""
        plan = self._planned(tuple(values), True)
        given = list(values.values())
        if type(plan) is Values:
            if not math.isfinite(sum(given)):     # cheap: a sum is finite unless a term is not
                for n, v in values.items():
                    self._converted(self._elements[n], v)
            plan.values[:] = given
            self._call(lambda: f"{what} " + ", ".join(f"{n} = {values[n]}" for n in values), plan)
            return
        for fn, vrs, picks, elements, is_float, arrays in plan:
            if arrays:
                for e, k in zip(elements, picks):
                    self._array_values[e.vr][e.index] = self._converted(e, given[k])
                vals = [self._converted(e, x) for e in arrays for x in self._array_values[e.vr]]
            elif is_float:
                vals = [float(given[k]) for k in picks]
                if not math.isfinite(sum(vals)):          # cheap: a sum is finite unless a term is not
                    for e, v in zip(elements, vals):
                        self._converted(e, v)
            else:
                vals = [self._converted(e, given[k]) for e, k in zip(elements, picks)]
            self._call(lambda: f"{what} " + ", ".join(f"{n} = {values[n]}" for n in values), fn, vrs, vals)

    def _write_plan(self, names):
        """(setter, vrs, positions in names, elements, all floats, arrays set whole) per group."""
        groups = self._grouped(names, "input", lambda e: (e.type, e.index is not None))
        plan = []
        for (t, is_array), ks in groups.items():
            fn = getattr(self._fmu, "set" + _NUMERIC[self.fmi_version][t][0])
            elements = [self._elements[names[k]] for k in ks]
            if is_array:
                arrays = list({e.vr: self._elements[self._by_variable[e.variable][0]] for e in elements}.values())
                plan.append((fn, [e.vr for e in arrays], ks, elements, False, arrays))
            else:
                plan.append((fn, [e.vr for e in elements], ks, elements,
                             _NUMERIC[self.fmi_version][t][1] is None, None))
        return plan

    def _call(self, what, fn, *args, **kw):
        """fn(*args) with an FMI error as a SlaveError; `what` (a string, or a callable giving one
        when needed) says which call failed."""
        n_before = len(self.messages)
        try:
            return fn(*args, **kw)
        except FMICallException as err:
            what = what() if callable(what) else what
            raise SlaveError(f"{self.name}: {what}: {err}" + self._last_message(n_before), slave=self.name) from None
        except Exception as err:              # fmpy raises plain Exception for instantiation failures
            if what != "instantiate":
                raise
            raise SlaveError(f"{self.name}: instantiation of {self.path.name} failed: {err}"
                             + self._last_message(n_before)) from None

    def _last_message(self, since=0):
        new = self.messages[since:]
        return f" (FMU says: {new[-1]})" if new else ""
