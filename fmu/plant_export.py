"""Export the plant ODE (blindgrasp.fmu.plant) as an FMU: FMI 2.0 / 3.0, Model Exchange or Co-Simulation.

Variables (ModelVariables order; value references in brackets, i = 0-based position in the group):
  inputs       <finger>.u[k]          [1 + i]     joint torques, N.m, start 0
  outputs      tip<i>.f, tip<i>.lambda [1001 + i] tip normal and rolling forces, N (calculated), the
               tip<i>.dx, ..._indicator           penetrations and the event indicators
  parameters   the plant's parameters [2001 + i]  tunable (ME: in Event Mode; CS: between steps)
  settings     inner_step, newton_tol [6001 + i]  CS only, fixed: the integrator's inner step [s]
                                                  and its Newton tolerance (relative)
  states       x                      [4001 + i]  initial="exact", start = the consistent initial
                                                  state; joint angles/velocities and the object
                                                  pose have causality output, the object's
                                                  velocities are local
  derivatives  der(x)                 [5001 + i]  local, calculated
  discrete     tip<i>.separated, ...  [7001 + i]  the discrete states d (local, discrete, calculated):
                                                  rolling tips hold them; coulomb tips switch them
  time         [0] (FMI 3 only)
Event indicators (ME): rolling tips, the contact's (dx + margin: outputs tip<i>.contact_indicator);
coulomb tips, every zero crossing (outputs <tip>.<event>_indicator), each with its margin (> 0 where
its mode begins: fmu/plant.py indicator_margin) (FMI 2: numberOfEventIndicators; FMI 3: those
outputs as EventIndicator). Directional derivatives (both kinds, CasADi's forward derivative in
the generated C): ME d(x', y)/d(x, u), CS dy/du. ModelStructure dependencies are read off the CasADi Jacobian
sparsity: in ME the knowns are the states and inputs; in CS the inputs only (no output of the
plant but the rolling forces depends on the torques directly).

Co-Simulation steps the ODE in the generated C with SDIRK2 (see templates/plant_core.inc): no
Python at run time, only libc and libm.

Contact modes (coulomb tips): the event indicators are every zero crossing of the tips
(<tip>.<event>_indicator outputs: contact, friction, edge); the next discrete states after each
one's crossing and the modes at the start are generated C (`modes`, `initial`, from the rules of
components/contact.py). ME: fmi2NewDiscreteStates / fmi3UpdateDiscreteStates switch the modes
whose indicator crossed; CS: the FMU locates the crossings inside its inner steps and switches there.
"""
from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from string import Template

import casadi as ca
import fmpy

from blindgrasp.solver import Problem
from blindgrasp.solver.ida import shared

from . import codegen
from .export import _content_token, _zip, binary_dir
from .model_description import _common_head, _finish, _num, build_description_xml
from .plant import PlantOde, plant_ode
from .spec import GROUP_SIZE, FmuExportError, FmuVariable

__all__ = ["DEFAULT_INNER_STEP", "DEFAULT_NEWTON_TOL", "VR", "config_header", "description_xml", "export_plant"]

VR = {"time": 0, "input": 1, "output": 1001, "parameter": 2001, "state": 4001, "derivative": 5001,
      "setting": 6001, "discrete": 7001}
KINDS = ("me", "cs")
DEFAULT_INNER_STEP = 1e-4       # [s]
DEFAULT_NEWTON_TOL = 1e-10
_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
WRAPPERS = {2: "fmi2_plant.c", 3: "fmi3_plant.c"}
CORE = ("plant_core.inc",)


def export_plant(problem: Problem, output: str | os.PathLike, fmi_version: int = 2, kind: str = "cs", *,
                 inner_step: float = DEFAULT_INNER_STEP, newton_tol: float = DEFAULT_NEWTON_TOL,
                 compile: bool = True, cflags: tuple[str, ...] = ()) -> Path:
    """The problem's plant (everything but the controller) as an FMU at ``output``.

    kind "me": Model Exchange, the ODE x' = F(x, u, p) for the importer's integrator;
    kind "cs": Co-Simulation with its own L-stable implicit integrator (SDIRK2, equal inner steps
    no longer than ``inner_step``, simplified Newton to ``newton_tol``); both are parameters of the
    FMU. Start values are the problem's consistent initial state. Returns the path.
    """
    if fmi_version not in (2, 3):
        raise FmuExportError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    if kind not in KINDS:
        raise FmuExportError(f"kind must be 'me' (Model Exchange) or 'cs' (Co-Simulation), got {kind!r}")
    for name, v in (("inner_step", inner_step), ("newton_tol", newton_tol)):
        if not (isinstance(v, (int, float)) and v > 0 and v < float("inf")):
            raise FmuExportError(f"{name} must be a finite number > 0, got {v!r}")
    model = plant_ode(problem)
    for group in ("inputs", "outputs", "parameters", "states"):
        if len(getattr(model, group)) >= GROUP_SIZE:
            raise FmuExportError(f"too many {group} for the value-reference scheme (max {GROUP_SIZE - 1})")
    settings = [FmuVariable("inner_step", "longest inner step of the implicit integrator (SDIRK2)", "s",
                            float(inner_step)),
                FmuVariable("newton_tol", "Newton tolerance of the stages, relative to 1 + |x|", "1",
                            float(newton_tol))] if kind == "cs" else []
    path = Path(output)
    with tempfile.TemporaryDirectory(prefix="blindgrasp_plant_fmu_") as tmp:
        root = Path(tmp)
        sources = root / "sources"
        sources.mkdir()
        wrapper = codegen.copy_static_sources(sources, fmi_version, WRAPPERS[fmi_version], CORE)
        _generate_ode(model, sources, kind)

        def xml(token: str) -> str:
            return description_xml(model, settings, kind, fmi_version, token, [wrapper])

        token = _content_token(sources, xml(_PLACEHOLDER))
        (sources / "plant_config.h").write_text(config_header(model, settings, kind, fmi_version, token))
        (root / "modelDescription.xml").write_text(xml(token), encoding="utf-8")
        if fmi_version == 3:
            (sources / "buildDescription.xml").write_text(build_description_xml(model.name, [wrapper]))
        if compile:
            so = root / "binaries" / binary_dir(fmi_version) / (model.name + fmpy.sharedLibraryExtension)
            codegen.compile_shared(sources, [wrapper], so, tuple(cflags), separate=f"{model.name}_ode.inc")
        _zip(root, path)
    return path


# ------------------------------------------------------------------------------------------- C


def _generate_ode(model: PlantOde, sources: Path, kind: str) -> None:
    """The (x, u, p) functions as <model>_ode.inc, a fragment #included by plant_core.inc; the
    directional derivatives (fwd) for both kinds, the dense Jacobian (90 % of the code) only for
    Co-Simulation, whose integrator needs it. Common subexpressions merged (solver/ida.py shared:
    paper_2d's CS plant 653 kB of C instead of 864 kB, the same numbers)."""
    functions = []
    modes = (model.modes, model.initial) if model.modes is not None else ()
    for f in (model.rhs, model.out, model.ind, model.fwd) + ((model.jac,) if kind == "cs" else ()) + modes:
        args = f.sx_in()
        functions.append(ca.Function(f"{model.name}_{f.name()}", args, shared(*f.call(args)), f.name_in(),
                                     f.name_out()))
    codegen.generate_inc(f"{model.name}_ode", functions, sources)


def _c_list(items, empty="0"):
    return ", ".join(items) if items else empty


def config_header(model: PlantOde, settings, kind: str, fmi_version: int, token: str) -> str:
    s_start = [v.start for v in settings] or [DEFAULT_INNER_STEP, DEFAULT_NEWTON_TOL]

    def names(vs):
        return _c_list([codegen._c_string(v.name) for v in vs], '""')

    return Template((codegen.TEMPLATES / "plant_config.h").read_text()).substitute(
        model=model.name, token=token, ode=f"{model.name}_ode",
        has_me=int(kind == "me"), has_cs=int(kind == "cs"), has_time=int(fmi_version == 3),
        nx=len(model.states), nu=len(model.inputs), ny=len(model.outputs), np=len(model.parameters),
        ni=len(model.indicators), nd=len(model.discretes), has_modes=int(model.modes is not None),
        group_size=GROUP_SIZE,
        vr_u=VR["input"], vr_y=VR["output"], vr_p=VR["parameter"], vr_x=VR["state"], vr_dx=VR["derivative"],
        vr_s=VR["setting"], vr_d=VR["discrete"],
        d_start=_c_list([repr(v.start) for v in model.discretes], "0.0"), d_name=names(model.discretes),
        owner=_c_list([str(k) for k in model.owners]),
        x_start=_c_list([repr(v.start) for v in model.states], "0.0"),
        u_start=_c_list([repr(v.start) for v in model.inputs], "0.0"),
        p_start=_c_list([repr(v.start) for v in model.parameters], "0.0"),
        s_start=_c_list([repr(float(v)) for v in s_start]),
        indicator_output=_c_list([str(k) for k in model.indicators]),
        x_name=names(model.states), dx_name=names(_derivatives(model)), u_name=names(model.inputs),
        y_name=names(model.outputs), p_name=names(model.parameters),
        s_name=names(settings) if settings else '"inner_step", "newton_tol"',
    )


# ------------------------------------------------------------------------------- description


def _derivatives(model: PlantOde) -> list[FmuVariable]:
    return [FmuVariable(f"der({v.name})", f"time derivative of {v.name}",
                        _rate_unit(v.unit)) for v in model.states]


def _rate_unit(unit: str | None) -> str | None:
    """rad -> rad/s, m/s -> m/s2 (the states' units are X or X/s)."""
    if not unit or unit == "1":
        return "1/s"
    return f"{unit}2" if unit.endswith("/s") else f"{unit}/s"


def _variables(model: PlantOde, settings):
    """[(group, index, variable, causality, variability, initial)] in ModelVariables order."""
    rows = [("input", i, v, "input", "continuous", None) for i, v in enumerate(model.inputs)]
    rows += [("output", i, v, "output", "continuous", "calculated") for i, v in enumerate(model.outputs)]
    rows += [("parameter", i, v, "parameter", "tunable", "exact") for i, v in enumerate(model.parameters)]
    rows += [("setting", i, v, "parameter", "fixed", "exact") for i, v in enumerate(settings)]
    rows += [("state", i, v, "output" if model.is_output[i] else "local", "continuous", "exact")
             for i, v in enumerate(model.states)]
    rows += [("derivative", i, v, "local", "continuous", "calculated") for i, v in enumerate(_derivatives(model))]
    rows += [("discrete", i, v, "local", "discrete", "calculated") for i, v in enumerate(model.discretes)]
    return rows


def _dependencies(f: ca.Function, kind: str) -> list[tuple[list[int], list[int]]]:
    """Per output element of f(x, u, p): (states, inputs) it structurally depends on."""
    n = f.sparsity_out(0).nnz()
    deps = []
    sx = [set() for _ in range(n)]
    su = [set() for _ in range(n)]
    for iind, sets in ((0, sx), (1, su)):
        if f.nnz_in(iind) == 0:
            continue
        r, c = f.sparsity_jac(iind, 0).get_triplet()
        for i, j in zip(r, c):
            sets[i].add(j)
    for i in range(n):
        deps.append((sorted(sx[i]) if kind == "me" else [], sorted(su[i])))
    return deps


def description_xml(model: PlantOde, settings, kind: str, fmi_version: int, token: str,
                    sources: list[str]) -> str:
    rows = _variables(model, settings)
    index = {(g, i): k for k, (g, i, *_) in enumerate(rows, start=1)}   # FMI 2: 1-based positions
    vr = {(g, i): VR[g] + i for g, i, *_ in rows}
    ref = index if fmi_version == 2 else vr
    units = list(dict.fromkeys((["s"] if fmi_version == 3 else []) + [r[2].unit for r in rows if r[2].unit]))
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0" if fmi_version == 2 else "3.0",
        "modelName": model.name,
        ("guid" if fmi_version == 2 else "instantiationToken"): token,
        "description": "Plant of the blind grasp (fingers, soft tips, object) as an ODE: accelerations "
                       "and rolling multipliers eliminated by a symbolic linear solve",
        "generationTool": "blindgrasp",
        "variableNamingConvention": "structured",
        **({"numberOfEventIndicators": str(len(model.indicators) if kind == "me" else 0)}
           if fmi_version == 2 else {}),
    })
    common = {"modelIdentifier": model.name, "canBeInstantiatedOnlyOncePerProcess": "false"}
    if fmi_version == 2:
        common.update({"canNotUseMemoryManagementFunctions": "false", "canGetAndSetFMUstate": "false",
                       "canSerializeFMUstate": "false", "providesDirectionalDerivative": "true"})
        if kind == "me":
            el = ET.SubElement(root, "ModelExchange", {**common, "completedIntegratorStepNotNeeded": "true"})
        else:
            el = ET.SubElement(root, "CoSimulation", {**common, "canHandleVariableCommunicationStepSize": "true"})
        files = ET.SubElement(el, "SourceFiles")
        for f in sources:
            ET.SubElement(files, "File", name=f)
    else:
        common.update({"canGetAndSetFMUState": "false", "canSerializeFMUState": "false",
                       "providesDirectionalDerivatives": "true", "providesAdjointDerivatives": "false"})
        if kind == "me":
            ET.SubElement(root, "ModelExchange", {**common, "needsCompletedIntegratorStep": "false"})
        else:
            ET.SubElement(root, "CoSimulation", {**common, "canHandleVariableCommunicationStepSize": "true",
                                                 "hasEventMode": "false"})
    _common_head(root, units, model.default_experiment,
                 f" Value references: {'time 0, ' if fmi_version == 3 else ''}inputs 1+i, outputs 1001+i, "
                 "parameters 2001+i, states 4001+i, derivatives 5001+i, settings 6001+i "
                 "(i = 0-based position in its group). ")

    mv = ET.SubElement(root, "ModelVariables")
    if fmi_version == 3:
        ET.SubElement(mv, "Float64", name="time", valueReference="0", description="Simulation time",
                      causality="independent", variability="continuous", unit="s")
    for g, i, v, causality, variability, initial in rows:
        attrs = {"name": v.name, "valueReference": str(vr[(g, i)])}
        if v.description:
            attrs["description"] = v.description
        attrs.update(causality=causality, variability=variability)
        if initial:
            attrs["initial"] = initial
        typ = {}
        if v.unit:
            typ["unit"] = v.unit
        if g == "derivative":
            typ["derivative"] = str(ref[("state", i)])
        if initial != "calculated":
            typ["start"] = _num(v.start)
        if fmi_version == 2:
            sv = ET.SubElement(mv, "ScalarVariable", attrs)
            ET.SubElement(sv, "Real", typ)
        else:
            ET.SubElement(mv, "Float64", {**attrs, **typ})

    out_deps = _dependencies(model.out, kind)
    der_deps = _dependencies(model.rhs, kind)

    def dep_str(states, inputs):
        return " ".join(str(k) for k in sorted([ref[("state", j)] for j in states]
                                               + [ref[("input", j)] for j in inputs]))

    outputs = []   # (reference, dependencies) of every causality="output", in ModelVariables order
    for g, i, v, causality, *_ in rows:
        if causality != "output":
            continue
        if g == "output":
            outputs.append((ref[(g, i)], dep_str(*out_deps[i])))
        else:  # a state: known in ME, in CS no direct dependence on any input
            outputs.append((ref[(g, i)], dep_str([i] if kind == "me" else [], [])))
    derivatives = [(ref[("derivative", i)], dep_str(*der_deps[i])) for i in range(len(model.states))]
    initial = [ref[("output", i)] for i in range(len(model.outputs))] + [d for d, _ in derivatives]

    ms = ET.SubElement(root, "ModelStructure")
    if fmi_version == 2:
        for tag, items in (("Outputs", outputs), ("Derivatives", derivatives)):
            el = ET.SubElement(ms, tag)
            for k, deps in items:
                ET.SubElement(el, "Unknown", index=str(k), dependencies=deps)
        el = ET.SubElement(ms, "InitialUnknowns")
        for k in sorted(initial):
            ET.SubElement(el, "Unknown", index=str(k))      # no dependencies: on every known
    else:
        for k, deps in outputs:
            ET.SubElement(ms, "Output", valueReference=str(k), dependencies=deps)
        for k, deps in derivatives:
            ET.SubElement(ms, "ContinuousStateDerivative", valueReference=str(k), dependencies=deps)
        for k in sorted(initial):
            ET.SubElement(ms, "InitialUnknown", valueReference=str(k))
        if kind == "me":
            for j in model.indicators:
                ET.SubElement(ms, "EventIndicator", valueReference=str(vr[("output", j)]),
                              dependencies=dep_str(*out_deps[j]))
    return _finish(root)

