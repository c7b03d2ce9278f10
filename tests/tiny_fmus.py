"""Small FMUs the master's tests build themselves: C models (tests/fmus/*.h) compiled with the
FMI 2 or FMI 3 engine of tests/fmus/ (Model Exchange and Co-Simulation in one binary), and a
modelDescription.xml written here. Only local sources and fmpy's FMI headers are used.

    build(tmp_path, "mass", fmi=2)  ->  path of mass_fmi2.fmu
"""
from __future__ import annotations

import dataclasses
import os
import subprocess
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import fmpy

HERE = Path(__file__).parent / "fmus"
HEADERS = Path(fmpy.__file__).parent / "c-code"


@dataclass
class Var:
    name: str
    type: str                  # FMI 3 type name (Float64, Int32, UInt8, Boolean, Enumeration, String, Clock)
    causality: str             # input | output | parameter | local
    vr: int                    # FMI 2: per type; FMI 3: global
    start: object = None       # a number, or a list for an array
    variability: str | None = None
    derivative_of: str | None = None
    depends: list[str] | None = None     # outputs: the inputs/states they depend on (None: not given)
    size: int | None = None    # FMI 3 arrays: a Dimension of this size
    vr3: int | None = None     # FMI 3 value reference where it differs from vr
    declared: str | None = None   # Enumeration: the name of its type (a key of Model.enumerations)
    min: object = None
    max: object = None
    unit: str | None = None    # Float64 variables: the unit attribute


@dataclass
class Model:
    header: str
    variables: list[Var]
    kinds: tuple[str, ...] = ("cs",)          # cs, me; se: FMI 3 Scheduled Execution (nothing else)
    indicators: int = 0
    states: list[str] = field(default_factory=list)
    default_experiment: dict = field(default_factory=dict)
    enumerations: dict[str, list[tuple[str, int]]] = field(default_factory=dict)   # type -> (item, value)


def _f(name, causality, vr, start=None, **kw):
    return Var(name, "Float64", causality, vr, start, **kw)


MODE = {"Mode": [("off", 1), ("slow", 2), ("fast", 3)]}      # an Enumeration type

MODELS = {
    "mass": Model("mass.h", [
        _f("x", "output", 0, 1.0, depends=[], unit="m"), _f("v", "output", 1, 0.0, depends=[], unit="m/s"),
        _f("F", "input", 2, 0.0, unit="N"), _f("der(x)", "local", 3, derivative_of="x"),
        _f("der(v)", "local", 4, derivative_of="v"), _f("m", "parameter", 5, 1.0, unit="kg"),
        _f("k", "parameter", 6, 1.0, unit="N/m")], ("cs", "me"), states=["x", "v"]),
    "coupler": Model("coupler.h", [
        _f("x2", "output", 0, 0.0, depends=[], unit="m"), _f("v2", "local", 1, 0.0), _f("x1", "input", 2, 0.0, unit="m"),
        _f("F", "output", 3, depends=["x1", "x2"], unit="N"), _f("der(x2)", "local", 4, derivative_of="x2"),
        _f("der(v2)", "local", 5, derivative_of="v2"), _f("m", "parameter", 6, 1.0),
        _f("k", "parameter", 7, 1.0), _f("kc", "parameter", 8, 0.5)], ("cs", "me"), states=["x2", "v2"]),
    "counter": Model("counter.h", [
        Var("step", "Int32", "input", 0, 0), Var("count", "Int32", "output", 1, 0, depends=[]),
        Var("enable", "Boolean", "input", 0, False), Var("odd", "Boolean", "output", 1, False, depends=[]),
        _f("half", "output", 0, 0.0, variability="discrete", depends=[]),
        Var("label", "String", "output", 0, "a counter", depends=[])]),
    "ball": Model("ball.h", [
        _f("h", "output", 0, 1.0, depends=[]), _f("v", "output", 1, 0.0, depends=[]),
        _f("der(h)", "local", 2, derivative_of="h"), _f("der(v)", "local", 3, derivative_of="v"),
        _f("g", "parameter", 4, 9.81), _f("e", "parameter", 5, 0.7), _f("h0", "parameter", 6, 1.0),
        _f("t_late", "parameter", 7, 0.7), Var("late", "Boolean", "output", 0, False, depends=[], vr3=8)],
        ("me",), indicators=1, states=["h", "v"], default_experiment={"stopTime": "3", "stepSize": "0.01"}),
    "ticker": Model("ticker.h", [
        _f("x", "output", 0, 0.0, depends=[]), _f("der(x)", "local", 1, derivative_of="x"),
        _f("rate", "input", 2, 1.0), Var("n", "Int32", "output", 0, 0, depends=[]),
        Var("inc", "Int32", "input", 1, 1)], ("me",), states=["x"]),
    "arraygain": Model("arraygain.h", [
        _f("u", "input", 1, [0.0] * 3, size=3), _f("y", "output", 2, depends=["u"], size=3),
        _f("G", "parameter", 3, 2.0), Var("n", "Int32", "input", 4, 0), Var("m", "UInt8", "output", 5, depends=["n"]),
        Var("on", "Boolean", "input", 6, False), Var("off", "Boolean", "output", 7, depends=["on"]),
        _f("t_early", "parameter", 8, 1e300), Var("tick", "Clock", "input", 9)]),
    "feedthrough": Model("feedthrough.h", [
        _f("x", "output", 0, 0.0, depends=[]), _f("der(x)", "local", 1, derivative_of="x"),
        _f("real_c_in", "input", 2, 0.0), _f("real_d_in", "input", 3, 0.0, variability="discrete"),
        _f("real_c_out", "output", 4, depends=["real_c_in"]),
        _f("real_d_out", "output", 5, variability="discrete", depends=["real_d_in"]),
        Var("int_in", "Int32", "input", 0, 0, vr3=6), Var("int_out", "Int32", "output", 1, depends=["int_in"], vr3=7),
        Var("enum_in", "Enumeration", "input", 2, 1, vr3=8, declared="Mode"),
        Var("enum_out", "Enumeration", "output", 3, depends=["enum_in"], vr3=9, declared="Mode"),
        Var("bool_in", "Boolean", "input", 0, False, vr3=10),
        Var("bool_out", "Boolean", "output", 1, depends=["bool_in"], vr3=11)],
        ("cs", "me"), states=["x"], enumerations=MODE),
    "pattern": Model("pattern.h", [
        _f("y_c", "output", 0, depends=[]), _f("y_d", "output", 1, variability="discrete", depends=[]),
        Var("n", "Int32", "output", 0, depends=[], vr3=2),
        Var("mode", "Enumeration", "output", 1, depends=[], vr3=3, declared="Mode"),
        Var("flag", "Boolean", "output", 0, depends=[], vr3=4)],
        ("cs",), enumerations=MODE),
    "stopper": Model("stopper.h", [
        _f("x", "output", 0, 0.0, depends=[]), _f("der(x)", "local", 1, derivative_of="x"),
        _f("t_stop", "parameter", 2, 9.0, min=0.0, max=100.0),
        Var("stopped", "Boolean", "output", 0, False, depends=[], vr3=3),
        Var("code", "Int32", "parameter", 0, 0, vr3=4, min=-5, max=5),
        Var("level", "Enumeration", "parameter", 1, 1, vr3=5, declared="Mode"),
        Var("verbose", "Boolean", "parameter", 1, False, vr3=6),
        Var("by_step", "Boolean", "parameter", 2, False, vr3=7)],
        ("cs", "me"), states=["x"], enumerations=MODE),
}


def _fmi2_type(t):
    return {"Float64": "Real", "Int32": "Integer", "UInt8": "Integer", "Boolean": "Boolean", "String": "String",
            "Enumeration": "Enumeration"}[t]


def _type_attributes(v: Var) -> str:
    """declaredType, min and max, where given."""
    return "".join(f' {k}="{_value(x)}"' for k, x in (("declaredType", v.declared), ("min", v.min), ("max", v.max))
                   if x is not None)


def _enumerations(model: Model, fmi: int) -> list[str]:
    if not model.enumerations:
        return []
    out = ["<TypeDefinitions>"]
    for name, items in model.enumerations.items():
        body = "".join(f'<Item name="{i}" value="{k}"/>' for i, k in items)
        out.append(f'<SimpleType name="{name}"><Enumeration>{body}</Enumeration></SimpleType>' if fmi == 2
                   else f'<EnumerationType name="{name}">{body}</EnumerationType>')
    return out + ["</TypeDefinitions>"]


def _value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return " ".join(_value(x) for x in v)
    return str(v)


def _variability(v: Var):
    if v.variability:
        return v.variability
    if v.causality == "parameter":
        return "fixed"
    return "continuous" if v.type.startswith("Float") else "discrete"


def _initial(v: Var, states):
    if v.causality in ("input", "parameter") or v.type == "Clock":
        return None
    if v.derivative_of:
        return "calculated"
    return "exact" if v.name in states or v.start is not None else "calculated"


def model_description(name: str, model: Model, fmi: int, guid: str) -> str:
    de = " ".join(f'{k}="{v}"' for k, v in model.default_experiment.items())
    heads = []
    if "me" in model.kinds:
        heads.append(f'<ModelExchange modelIdentifier="{name}"/>')
    if "cs" in model.kinds:
        heads.append(f'<CoSimulation modelIdentifier="{name}" canHandleVariableCommunicationStepSize="true"/>')
    if "se" in model.kinds:
        heads.append(f'<ScheduledExecution modelIdentifier="{name}"/>')
    units = sorted({v.unit for v in model.variables if v.unit})
    if units:               # after the interface elements, before DefaultExperiment (FMI 2.0 2.2.1, 3.0 2.4.1)
        heads = heads + ["<UnitDefinitions>" + "".join(f'<Unit name="{u}"/>' for u in units) + "</UnitDefinitions>"]
    lines = []
    if fmi == 2:
        vars2 = [v for v in model.variables if v.type != "Clock"]
        index = {v.name: k + 1 for k, v in enumerate(vars2)}
        lines.append(f'<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{guid}" '
                     f'numberOfEventIndicators="{model.indicators}">')
        lines += heads + _enumerations(model, fmi)
        if de:
            lines.append(f"<DefaultExperiment {de}/>")
        lines.append("<ModelVariables>")
        for v in vars2:
            attrs = f'name="{v.name}" valueReference="{v.vr}" causality="{v.causality}" variability="{_variability(v)}"'
            ini = _initial(v, model.states)
            if ini:
                attrs += f' initial="{ini}"'
            inner = _type_attributes(v)
            if v.start is not None and ini != "calculated":
                inner += f' start="{_value(v.start)}"'
            if v.derivative_of:
                inner += f' derivative="{index[v.derivative_of]}"'
            if v.unit:
                inner += f' unit="{v.unit}"'
            lines.append(f"<ScalarVariable {attrs}><{_fmi2_type(v.type)}{inner}/></ScalarVariable>")
        lines.append("</ModelVariables><ModelStructure>")

        def unknowns(vs):
            out = []
            for v in vs:
                dep = "" if v.depends is None else f' dependencies="{" ".join(str(index[d]) for d in v.depends)}"'
                out.append(f'<Unknown index="{index[v.name]}"{dep}/>')
            return "".join(out)
        outputs = [v for v in vars2 if v.causality == "output"]
        ders = [v for v in vars2 if v.derivative_of]
        if outputs:
            lines.append(f"<Outputs>{unknowns(outputs)}</Outputs>")
        if ders:
            lines.append("<Derivatives>" + "".join(f'<Unknown index="{index[v.name]}"/>' for v in ders) + "</Derivatives>")
        init = [v for v in vars2 if (v.causality == "output" and _initial(v, model.states) == "calculated")
                or v.derivative_of]
        if init:
            lines.append("<InitialUnknowns>" + "".join(f'<Unknown index="{index[v.name]}"/>' for v in init)
                         + "</InitialUnknowns>")
        lines.append("</ModelStructure></fmiModelDescription>")
    else:
        vr3 = {v.name: v.vr if v.vr3 is None else v.vr3 for v in model.variables}
        lines.append(f'<fmiModelDescription fmiVersion="3.0" modelName="{name}" instantiationToken="{guid}">')
        lines += heads + _enumerations(model, fmi)
        if de:
            lines.append(f"<DefaultExperiment {de}/>")
        lines.append("<ModelVariables>")
        lines.append('<Float64 name="time" valueReference="100" causality="independent" variability="continuous"/>')
        for v in model.variables:
            attrs = f'name="{v.name}" valueReference="{vr3[v.name]}" causality="{v.causality}"'
            if v.type == "Clock":
                lines.append(f'<Clock {attrs} intervalVariability="triggered"/>')
                continue
            attrs += f' variability="{_variability(v)}"' + _type_attributes(v)
            ini = _initial(v, model.states)
            if ini:
                attrs += f' initial="{ini}"'
            if v.start is not None and ini != "calculated":
                attrs += f' start="{_value(v.start)}"'
            if v.derivative_of:
                attrs += f' derivative="{vr3[v.derivative_of]}"'
            if v.unit:
                attrs += f' unit="{v.unit}"'
            dim = f'<Dimension start="{v.size}"/>' if v.size else ""
            lines.append(f"<{v.type} {attrs}>{dim}</{v.type}>")
        lines.append("</ModelVariables><ModelStructure>")
        for v in model.variables:
            if v.causality == "output":
                dep = "" if v.depends is None else f' dependencies="{" ".join(str(vr3[d]) for d in v.depends)}"'
                lines.append(f'<Output valueReference="{vr3[v.name]}"{dep}/>')
        for v in model.variables:
            if v.derivative_of:
                lines.append(f'<ContinuousStateDerivative valueReference="{vr3[v.name]}"/>')
        for v in model.variables:
            if (v.causality == "output" and _initial(v, model.states) == "calculated") or v.derivative_of:
                lines.append(f'<InitialUnknown valueReference="{vr3[v.name]}"/>')
        for k in range(model.indicators):
            lines.append(f'<EventIndicator valueReference="{vr3[model.states[k]]}"/>')
        lines.append("</ModelStructure></fmiModelDescription>")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + "\n".join(lines) + "\n"


def _compile(name: str, model: Model, fmi: int, out: Path):
    engine = HERE / f"fmi{fmi}_engine.c"
    inc = ["-I", str(HEADERS), "-I", str(HERE), f'-DMODEL_FILE="{model.header}"']
    obj = out.with_suffix(".o")
    subprocess.run(["cc", "-c", "-fPIC", "-O1", "-std=c99", "-Wall", "-Wextra", "-Wno-type-limits", "-Wno-unused-function", "-Werror", *inc, str(engine),
                    "-o", str(obj)], check=True, capture_output=True, text=True)
    # every entry point fmpy binds must exist: the ones the engine leaves out return fmi3Error
    header = (HEADERS / f"fmi{fmi}FunctionTypes.h").read_text()
    import re
    wanted = sorted(set(re.findall(rf"\b(fmi{fmi}\w+)TYPE\b", header)) - {f"fmi{fmi}Status", f"fmi{fmi}Component"})
    nm = subprocess.run(["nm", "-g", "--defined-only", str(obj)], check=True, capture_output=True, text=True).stdout
    defined = {line.split()[-1] for line in nm.splitlines() if line.strip()}
    stubs = out.with_name(out.stem + "_stubs.c")
    stubs.write_text("".join(f"int {f}(void) {{ return 3; }}\n" for f in wanted if f not in defined
                             and not f.endswith("Callback") and "Callback" not in f))
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(out), str(obj), str(stubs), "-lm"], check=True,
                   capture_output=True, text=True)


def build(directory: str | os.PathLike, model: str, fmi: int = 2, name: str | None = None,
          **changes) -> Path:
    """Compile the model `model` (a key of MODELS) as an FMI `fmi` FMU in `directory`; `changes`
    replace fields of its Model (kinds=("se",), default_experiment={"tolerance": "1e-3"}, ...)."""
    m = dataclasses.replace(MODELS[model], **changes)
    name = name or model
    directory = Path(directory)
    work = directory / f"{name}_fmi{fmi}_build"
    work.mkdir(parents=True, exist_ok=True)
    platform = fmpy.platform if fmi == 2 else fmpy.platform_tuple
    lib = work / f"{name}.so"
    _compile(name, m, fmi, lib)
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"{name}/{fmi}")) + "}"
    path = directory / f"{name}_fmi{fmi}.fmu"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", model_description(name, m, fmi, guid))
        z.write(lib, f"binaries/{platform}/{name}.so")
    return path
