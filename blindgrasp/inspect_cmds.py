"""`blindgrasp validate` and `blindgrasp show`: a scenario checked and described, without simulating.

validate = load (extends, --set), build, flatten, the consistent initial state: everything a run
does before integrating, with the JIT off (nothing is compiled). show prints what validate checked:
components, ports, connections, parameters with units and the origin of each value, the
controller's knowledge of the plant (bound or mismatched), and the flattened DAE's sizes.
"""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass

import numpy as np

from blindgrasp.components import InitializationError, ModelError
from blindgrasp.solver import Prepared, consistent_state
from blindgrasp.solver import prepare as prepare_problem

from .errors import ScenarioError
from .runner import check_prepared
from .scenario import Scenario, constructor_parameters

CONTROLLERS = ("BlindGraspController", "BlindGraspController3D")    # the types that know the plant


@dataclass
class Checked:
    """A scenario that passed every check short of the simulation."""

    scenario: Scenario
    prepared: Prepared
    x0: np.ndarray | None = None
    init_error: str = ""

    def summary(self) -> str:
        flat = self.prepared.flat
        n_cap = sum(len(idx) for idx, _ in flat.captures)
        conds = self.scenario.model.initial.conditions
        init = (f"consistent initial state ({', '.join(conds)} = 0)" if conds else "initial state complete")
        return (f"{len(flat.x_names)} states, {len(flat.z_names)} algebraic variables, {len(flat.p_names)} "
                f"parameters ({n_cap} captured at t = 0), {len(self.prepared.system.connections)} "
                f"connections; {init}")


def check(path, overrides=(), initial: bool = True) -> Checked:
    """Load, build, flatten and (initial=True) solve the initial state; ScenarioError naming the
    file if anything fails. With initial=False an initialisation error is kept, not raised."""
    scenario = Scenario.load(path, overrides)
    problem = scenario.problem()
    problem = dataclasses.replace(problem, solver=dataclasses.replace(problem.solver, jit=False))
    try:
        prepared = prepare_problem(problem)
    except ModelError as err:
        raise ScenarioError(f"{scenario.source}: {err}") from None
    prepared.scenario = scenario
    check_prepared(scenario, prepared)
    checked = Checked(scenario, prepared)
    try:
        checked.x0 = consistent_state(prepared.flat, np.array(prepared.flat.p_values, float), problem.initial)[0]
    except InitializationError as err:
        checked.init_error = scenario.initial_where(err)
        if initial:
            raise ScenarioError(checked.init_error) from None
    return checked


def validate(args) -> int:
    from .system_file import is_system_file
    if is_system_file(args.scenario):
        from .system_report import validate as validate_system
        return validate_system(args.scenario, args.set)
    from .sweep import is_sweep_file
    if is_sweep_file(args.scenario):
        if args.set:
            raise ScenarioError(f"{args.scenario}: a sweep file takes no --set (write it in the file's set:)")
        from .sweep.cli import validate_sweep
        return validate_sweep(args.scenario)
    checked = check(args.scenario, args.set)
    print(f"OK {checked.scenario.source} ({checked.scenario.model.name}): {checked.summary()}")
    return 0


# -- show --------------------------------------------------------------------------------------
def show(args) -> int:
    from .system_file import is_system_file
    if is_system_file(args.scenario):
        from .system_report import show as show_system
        return show_system(args.scenario, args.set)
    checked = check(args.scenario, args.set, initial=False)
    print("\n".join(describe(checked)))
    if checked.init_error:
        print(f"error: {checked.init_error}")
        return 2
    return 0


def describe(checked: Checked) -> list[str]:
    sc, system, flat = checked.scenario, checked.prepared.system, checked.prepared.flat
    out = [f"scenario {sc.model.name}" + (f": {sc.model.description}" if sc.model.description else "")]
    out.append(f"  file: {sc.source}" + (f" (extends {' <- '.join(reversed(sc.files[:-1]))})"
                                         if len(sc.files) > 1 else ""))
    for item in sc.overrides:
        out.append(f"  --set {item}")
    peers = _peers(system)
    out.append("")
    out.append("components")
    for comp in system.components.values():
        out.append(f"  {comp.name}: {comp.type_name}")
        out.append("    ports")
        for port in comp.ports.values():
            kind = port.type_name + (f" {port.direction}" if port.direction else "")
            kind += f"[{port.size}]" if port.size else ""
            out.append(f"      {port.name:<10} {kind:<22} {', '.join(peers.get(port.path, ['(unconnected)']))}")
        out.append("    parameters")
        rows = [_parameter_row(sc, comp, key, params) for key, params in comp.parameters.items()]
        w = [max((len(r[i]) for r in rows), default=0) for i in range(4)]
        for key, value, what, source in rows:
            out.append(f"      {key:<{w[0]}}  {value:<{w[1]}}  {source:<{w[3]}}  {what}")
        switches = _structural(sc, comp)
        if switches:
            out.append("    structural (choose the equations): " + ", ".join(switches))
    out += [""] + _knowledge(system)
    out.append("")
    out.append("connections")
    for a, b in system.connections:
        if a.direction == "input" or b.direction == "output":
            a, b = b, a
        arrow = "->" if a.direction else "--"
        out.append(f"  {a.path} {arrow} {b.path}")
    n_cap = sum(len(idx) for idx, _ in flat.captures)
    out.append("")
    out.append("flattened DAE")
    out.append(f"  {len(flat.x_names)} differential states x, {len(flat.z_names)} algebraic variables z, "
               f"{flat.alg.numel()} algebraic equations, {len(flat.p_names)} parameters p "
               f"({n_cap} captured at t = 0), {len(flat.observed)} observed variables")
    out.append(f"  x: {', '.join(flat.x_names)}")
    out.append(f"  z: {', '.join(flat.z_names)}")
    sim = sc.model.simulation
    out.append(f"  horizon {sim.stop_time:g} s, samples every {sim.output_interval:g} s")
    out += [""] + _initial(checked)
    return out


def _initial(checked: Checked) -> list[str]:
    """The initial state: what the file gives, what the root-finder solved, the conditions."""
    ini, flat = checked.scenario.model.initial, checked.prepared.flat
    if checked.init_error:
        return ["initial state: FAILED (see the error below)"]
    out = ["initial state (consistent)"]
    given = sorted(set(checked.scenario.initial_spec().values))
    out.append(f"  given: {', '.join(given) or 'none'}; the other states start at 0")
    for name in checked.scenario.initial_spec().free:
        value = checked.x0[flat.x_names.index(name)]
        deg = f" ({math.degrees(value):.4g} deg)" if ".q[" in name or name.endswith("theta") else ""
        out.append(f"  solved: {name} = {value:.6g}{deg}")
    if ini.conditions:
        out.append(f"  so that {', '.join(ini.conditions)} = 0")
    return out


def _structural(sc: Scenario, comp) -> list[str]:
    """'key = value (origin)' of each structural choice of a component (handedness, base_joint,
    law, spin, gravity_compensation, ...): the words and switches that change its equations."""
    defaults = constructor_parameters(type(comp))
    keys = [k for k in ("handedness", *getattr(type(comp), "structural", ())) if k in defaults]
    out = []
    for key in dict.fromkeys(keys):
        given = getattr(comp, "arguments", {}).get(key)
        value = defaults[key] if given is None else given
        text = ("true" if value else "false") if isinstance(value, bool) else str(value)
        out.append(f"{key} = {text} ({_source(sc, ('components', comp.name, key))})")
    return out


def _peers(system) -> dict[str, list[str]]:
    peers: dict[str, list[str]] = {}
    for a, b in system.connections:
        peers.setdefault(a.path, []).append(b.path)
        peers.setdefault(b.path, []).append(a.path)
    return peers


def _fmt(values, unit) -> str:
    text = f"{values[0]:g}" if len(values) == 1 else "[" + ", ".join(f"{v:g}" for v in values) + "]"
    text += "" if unit in ("", "1") else f" {unit}"
    if unit == "rad" and len(values) == 1 and values[0]:
        text += f" ({math.degrees(values[0]):g} deg)"
    return text


def _parameter_row(sc: Scenario, comp, key, params):
    """(key, value with unit, description, origin); knowledge of the plant says bound or own."""
    values = [p.value for p in params]
    bound = [getattr(p, "binding", None) for p in params]
    described = [getattr(p, "describes", None) for p in params]
    if any(b is not None for b in bound):
        source = f"bound to {', '.join(_names(b for b in bound if b is not None))}"
    else:
        source = _source(sc, ("components", comp.name, *key.split(".")))
        if any(d is not None for d in described):
            source += f" (own value; plant: {', '.join(_names(d for d in described if d is not None))})"
    return key, _fmt(values, params[0].unit), params[0].description, source


def _names(items) -> list[str]:
    """Names of bound/described plant parameters, in order, each once (a Parameter or its name);
    the entries of one vector, finger1.lengths[1..3], are named once as finger1.lengths."""
    names = [getattr(b, "name", None) or str(b) for b in items]
    bases = [re.sub(r"\[\d+\]$", "", n) for n in names]
    out = []
    for n, b in zip(names, bases):
        name = b if bases.count(b) > 1 else n
        if name not in out:
            out.append(name)
    return out


def _source(sc: Scenario, path) -> str:
    """Where a parameter's value came from: this file, a base it extends, --set, or the default.
    path is ('components', name, key, ...): a nested key (a controller's own finger model,
    finger2: {lengths: ...}) takes the origin of the innermost entry written."""
    o = next((sc.origins[path[:k]] for k in range(len(path), 2, -1) if path[:k] in sc.origins), None)
    items = [f"[{p[-1] + 1}] --set {v.override}" for p, v in sc.origins.items()
             if len(p) == len(path) + 1 and p[:len(path)] == path and v.override]
    if o is None:
        text = "default"
    elif o.override:
        text = f"--set {o.override}"
    elif o.file == sc.source:
        text = f"line {o.line}"
    else:
        text = f"extends {o.file}:{o.line}"
    return "; ".join([text] + items)


def _knowledge(system) -> list[str]:
    """The controller's model of the plant: each parameter bound to the plant's, or its own value."""
    ctrls = [c for c in system.components.values() if c.type_name in CONTROLLERS]
    if not ctrls:
        return [f"controller knowledge: no {' or '.join(CONTROLLERS)}"]
    out = []
    for c in ctrls:
        bound = [k for k, ps in c.parameters.items() if any(getattr(p, "binding", None) for p in ps)]
        own = [k for k, ps in c.parameters.items() if any(getattr(p, "describes", None) for p in ps)
               and not any(getattr(p, "binding", None) for p in ps)]
        out.append(f"controller knowledge ({c.name})")
        if not bound and not own:
            out.append("  its model of the plant: copies of the plant values taken when it was built")
        else:
            out.append(f"  bound to the plant: {', '.join(bound) or 'none'}")
            out.append(f"  own values: {', '.join(own) or 'none'}")
    mismatches = getattr(system, "mismatches", None)
    found = list(mismatches()) if callable(mismatches) else []
    out.append("  mismatched (own value differs from the plant's): " + ("none" if not found else ""))
    for m in found:
        if isinstance(m, dict) and {"name", "value", "plant", "plant_value"} <= set(m):
            out.append(f"    {m['name']} = {m['value']:g}, but {m['plant']} = {m['plant_value']:g}")
        else:
            out.append(f"    {m}")
    return out
