"""`blindgrasp components` and `blindgrasp schema`: the component types and the scenario schema,
drawn from the classes themselves (constructor signatures, docstrings, ports, a default instance).
"""
from __future__ import annotations

import inspect
import json
import re
import sys
from pathlib import Path

from blindgrasp.components import COMPONENT_TYPES

from blindgrasp.components import plausible
from .errors import ScenarioError
from .errors import suggest
from .quantities import PATTERN as QUANTITY_PATTERN
from .scenario import ScenarioModel, constructor_parameters

# Values for a type's required constructor arguments, to build the instance that shows its
# parameters' units: a 2-link finger, the paper's tip and object (Table I), unit gains.
EXAMPLE = {"lengths": [0.065, 0.065], "masses": [0.045, 0.040], "inertias": [1.584e-5, 1.408e-5],
           "r": 0.01, "k": 3.0e5, "c": 1.0, "M": 0.04, "I": 1.248e-5, "l1": 0.013, "l2": 0.023,
           "h": 0.05, "radii": 0.01, "f_d": 1.0, "gamma_M": 0.01, "gamma_N": 0.001, "u": 0.0}
# Where a type's argument has another shape than EXAMPLE's: per type, over EXAMPLE (Table III).
EXAMPLE_OF = {"SpatialFinger": {"inertias": [[1.613e-5, 5.625e-7, 1.613e-5], [1.254e-5, 4.375e-7, 1.254e-5]]},
              "RigidObject3D": {"M": 6.667e-3, "inertia": [1.89e-6, 5.14e-7, 1.40e-6], "l1": 2.5e-3,
                                "l2": 2.5e-3, "depth": 0.03}}
EXAMPLE_OF["BlindGraspController3D"] = {"c_q20": 0.006, "gamma_N0": 0.001}      # Table IV


def _arguments(cls):
    """The example's keyword arguments for cls's required constructor parameters, or None."""
    kwargs = {}
    values = {**EXAMPLE, **EXAMPLE_OF.get(cls.type_name, {})}
    for name, default in constructor_parameters(cls).items():
        if name in getattr(cls, "references", ()):
            kwargs[name] = _fingers(cls)
        elif default is inspect.Parameter.empty:
            if name not in values:
                return None
            kwargs[name] = values[name]
    return kwargs


def _fingers(cls):
    """Two example fingers of the type a controller knows; the second with a base joint if the
    type has one (the paper's 3-D pair: a planar finger and a spatial one)."""
    finger = COMPONENT_TYPES[getattr(cls, "finger_type", "PlanarFinger")]
    kwargs = _arguments(finger)
    based = "base_joint" in constructor_parameters(finger)
    return [finger(f"finger{i}", **kwargs, **({"base_joint": True} if based and i == 2 else {}))
            for i in (1, 2)]


def example(cls):
    """A default instance of a component type, or None if it cannot be made from EXAMPLE."""
    try:
        kwargs = _arguments(cls)
        return None if kwargs is None else cls("example", **kwargs)
    except Exception:         # noqa: BLE001 - a type we cannot build still gets its signature listed
        return None


_EQ = re.compile(r"eqs?\.\s*\(?(\d+)\)?(?:\s*[-\u2013]\s*\(?(\d+)\)?)?")
_LABEL = re.compile(r"(?<=\s)\(([1-9]\d?)\)\s*$", re.M)     # an equation label ending a line: "... (18)"
# Constructor arguments that are not parameters (no symbol, no unit): what they mean.
OPTIONS = {"handedness": "+1, or -1 to mirror the joint sense (structural)",
           "theta0_deg": "theta0 given in degrees (the same as theta0: '-15 deg')",
           "base_joint": "true: a base joint q_0 about the vertical axis comes first (structural)",
           "gravity_compensation": "true: the law adds the fingers' gravity g_i(q_i) as eq. (18) does "
                                   "(structural)",
           "spin": "viscous | free | locked: the moment about the contact normal (structural)"}


def equations(cls, instance=None) -> list[str]:
    """The paper's equation numbers a type cites (docstrings, equation descriptions): ['1', '5-7']."""
    texts = [inspect.getdoc(cls) or "", inspect.getmodule(cls).__doc__ or ""]
    if instance is not None:
        texts += [d for _, d in instance.equations]
        texts += [p.description for p in instance.parameter_list()]
    found = set()
    for text in texts:
        for a, b in _EQ.findall(text):
            found.add(f"{a}-{b}" if b else a)
        found.update(_LABEL.findall(text))
    singles = {f for f in found if "-" not in f}
    ranges = {f for f in found if "-" in f}
    covered = {str(n) for r in ranges for n in range(int(r.split("-")[0]), int(r.split("-")[1]) + 1)}
    return sorted(ranges | (singles - covered), key=lambda f: int(f.split("-")[0]))


def _port_lines(ports) -> list[str]:
    out = []
    for port in ports.values():
        kind = port.type_name + (f" {port.direction}" if port.direction else "")
        out.append(f"    {port.name:<10} {kind:<20} {port.description}".rstrip())
        groups = {}
        for name, size, vkind, unit, _ in type(port).variables:
            dim = "" if size == 1 else ("[n]" if size == 0 else f"[{size}]")
            groups.setdefault(vkind, []).append(f"{name}{dim} {unit}")
        text = "; ".join(f"{k}s: {', '.join(v)}" for k, v in groups.items())
        out.append(f"    {'':<10} {text}")
    return out


def _default_text(default, params) -> str:
    if default == "bound":
        return default
    if default is inspect.Parameter.empty:
        return "required"
    if isinstance(default, bool):
        return "true" if default else "false"       # as YAML spells it
    if default is None and params and any(v != v for v in (p.value for p in params)):   # NaN until bound
        return "bound"
    if default is None and params:
        values = {p.value for p in params}
        return f"{params[0].value:g}" + (" each" if len(params) > 1 else "") if len(values) == 1 else "derived"
    if isinstance(default, (list, tuple)):
        return "[" + ", ".join(f"{v:g}" for v in default) + "]"
    return f"{default:g}" if isinstance(default, float) else repr(default)


def _subkeys(params, name) -> list[str]:
    """Parameters `name.key` of an instance: the constructor argument `name` is a mapping of keys."""
    return [k.split(".", 1)[1] for k in params if k.startswith(name + ".")]


def _per_link(name, ps, params) -> str:
    """' (one per link)' for a per-link vector, ' (3 per link)' for the 3-D inertia triples."""
    links = len(params.get("lengths", []))
    if name not in ("lengths", "masses", "inertias", "com") or not links or len(ps) % links:
        return ""
    return " (one per link)" if len(ps) == links else f" ({len(ps) // links} per link)"


def summary(cls) -> str:
    """One line on a type: its docstring's first line, or its module's when that is an equation."""
    lines = (inspect.getdoc(cls) or "").splitlines()
    first = lines[0] if lines else ""
    if re.match(r"^\w+\s*=", first):
        module = (inspect.getmodule(cls).__doc__ or "").strip().splitlines()
        first = module[0].split(": ", 1)[-1] if module else first
    return first


def describe(type_name: str, full: bool = False) -> list[str]:
    cls = COMPONENT_TYPES[type_name]
    inst = example(cls)
    doc = inspect.getdoc(cls) or ""
    out = [f"{type_name}: {summary(cls)}"]
    if full and doc:
        shown = doc.splitlines()[1:] if doc.splitlines()[0] == summary(cls) else doc.splitlines()
        out += [("    " + line).rstrip() for line in shown]
    eqs = equations(cls, inst)
    if eqs:
        out.append(f"  paper equations: {', '.join(eqs)}")
    if inst is None:
        out.append("  (no default instance: parameters listed from the constructor only)")
    else:
        out.append("  ports:")
        out += _port_lines(inst.ports)
    out.append("  parameters (scenario keys):")
    accepted = constructor_parameters(cls)
    params = inst.parameters if inst is not None else {}
    rows = []
    for name, default in accepted.items():
        ps = params.get(name, [])
        if name in getattr(cls, "references", ()):
            unit, what = "", "names of the components it refers to"
        elif ps:
            unit, what = ps[0].unit, ps[0].description + _per_link(name, ps, params)
        elif _subkeys(params, name):
            unit, what = "", f"a mapping of {', '.join(_subkeys(params, name))} (below)"
            default = "bound" if default is None else default
        else:
            unit, what = "", OPTIONS.get(name, "structural option (a word or a switch, not a parameter)")
        rng = plausible.range_of(type_name, name)
        doubt = plausible.DOUBTFUL.get((type_name, name))
        plaus = (f"; plausible {rng[0]:g} .. {rng[1]:g}" if rng else "") + \
            (f" (a warning above {doubt[0]:g}: {doubt[1]})" if doubt else "")
        rows.append((name, "" if unit == "1" else unit, _default_text(default, ps), what + plaus))
    derived = [(k, ps) for k, ps in params.items() if k not in accepted]
    for k, ps in derived:
        head = k.split(".")[0]
        note = (f" (scenario key {head}: {{{k.split('.', 1)[1]}: ...}})" if head in accepted else
                " (not a scenario key: taken from the components it refers to)")
        bound = any(getattr(p, "binding", None) for p in ps)
        rows.append((k, "" if ps[0].unit == "1" else ps[0].unit, "bound" if bound else "derived",
                     ps[0].description + note))
    if not rows:
        out.append("    none")
    w = [max((len(r[i]) for r in rows), default=0) for i in range(3)]
    for r in rows:
        out.append(f"    {r[0]:<{w[0]}}  {r[1]:<{w[1]}}  {r[2]:<{w[2]}}  {r[3]}")
    if inst is not None:
        states = [f"{v.name.split('.', 1)[1]}[{v.symbol.numel()}] {v.unit}" if v.symbol.numel() > 1
                  else f"{v.name.split('.', 1)[1]} {v.unit}" for v, _ in inst.states]
        algs = [f"{v.name.split('.', 1)[1]} {v.unit}" for v in inst.algebraics]
        if states or algs:
            out.append(f"  states: {', '.join(states) or 'none'}; algebraic: {', '.join(algs) or 'none'}")
    return out


def components(args) -> int:
    if args.type is None:
        for k, name in enumerate(COMPONENT_TYPES):
            print(("\n" if k else "") + "\n".join(describe(name)))
        print("\n`blindgrasp components TYPE` prints one type with its full docstring.")
        return 0
    if args.type not in COMPONENT_TYPES:
        raise ScenarioError(f"no component type '{args.type}'{suggest(args.type, COMPONENT_TYPES)}; known "
                            f"types: {', '.join(COMPONENT_TYPES)}")
    print("\n".join(describe(args.type, full=True)))
    return 0


# -- schema ------------------------------------------------------------------------------------
_QUANTITY = {"anyOf": [{"type": "number"}, {"type": "string", "pattern": QUANTITY_PATTERN}]}


def _component_schema(type_name: str) -> dict:
    cls = COMPONENT_TYPES[type_name]
    inst = example(cls)
    doc = (inspect.getdoc(cls) or "").splitlines()
    props = {"type": {"const": type_name}}
    required = ["type"]
    for name, default in constructor_parameters(cls).items():
        ps = inst.parameters.get(name, []) if inst is not None else []
        subkeys = _subkeys(inst.parameters, name) if inst is not None else []
        if name in getattr(cls, "references", ()):
            prop = {"type": "array", "items": {"type": "string"}, "description": "component names"}
        elif subkeys and not ps:
            item = {"anyOf": [_QUANTITY, {"type": "array", "items": _QUANTITY}]}
            prop = {"type": "object", "properties": {k: item for k in subkeys}, "additionalProperties": False}
        elif name == "handedness":
            prop = {"enum": [1, -1], "description": "joint sense: +1, or -1 mirrored"}
        elif isinstance(default, bool):
            prop = {"type": "boolean", "description": OPTIONS.get(name, "a switch (structural)")}
        elif name in getattr(cls, "structural", ()) or isinstance(default, str):
            prop = {"type": "string", "description": "a word that chooses the equations (structural)"}
        elif _nested(EXAMPLE_OF.get(type_name, {}).get(name)):        # one tuple per link: [[...], ...]
            n = len(EXAMPLE_OF[type_name][name][0])
            prop = {"type": "array", "items": {"type": "array", "items": _QUANTITY, "minItems": n, "maxItems": n}}
            if ps:
                prop["description"] = f"{ps[0].description} [{ps[0].unit}]"
        else:
            prop = {"anyOf": [_QUANTITY, {"type": "array", "items": _QUANTITY}]}
            if ps:
                prop["description"] = f"{ps[0].description} [{ps[0].unit}]"
        if default is inspect.Parameter.empty:
            required.append(name)
        elif isinstance(default, (int, float, list, tuple)) and not isinstance(default, bool):
            prop["default"] = list(default) if isinstance(default, tuple) else default
        props[name] = prop
    return {"type": "object", "title": type_name, "description": doc[0] if doc else "",
            "properties": props, "required": required, "additionalProperties": False}


def _nested(value) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, list) for v in value)


def _nullable(prop: dict) -> dict:
    return {"anyOf": [prop, {"type": "null"}]}


def schema_dict() -> dict:
    """JSON Schema (2020-12) of a scenario file, one sub-schema per component type. A file with
    `extends` is a partial scenario: nothing is required, a component may give only some of its
    keys, and null (remove the base's entry) is allowed at the top level and in components."""
    full = ScenarioModel.model_json_schema()
    defs = full.pop("$defs", {})
    types = [_component_schema(t) for t in COMPONENT_TYPES]
    full["properties"]["components"]["additionalProperties"] = {"oneOf": types}
    partial_types = [{**t, "properties": {k: _nullable(v) for k, v in t["properties"].items()}}
                     for t in types]
    for t in partial_types:
        t.pop("required")
    partial = {"type": "object", "additionalProperties": False,
               "properties": {k: _nullable(v) for k, v in full["properties"].items()}}
    partial["properties"]["components"] = {"type": "object", "additionalProperties": _nullable(
        {"anyOf": partial_types})}
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": "blindgrasp scenario",
            "description": full.get("description", ""), "type": "object", "$defs": defs,
            "if": {"required": ["extends"]}, "then": partial, "else": full}


def schema(args) -> int:
    text = json.dumps(schema_dict(), indent=2) + "\n"
    if args.output in (None, "-"):
        sys.stdout.write(text)
    else:
        Path(args.output).parent.mkdir(parents=True, exist_ok=True)
        Path(args.output).write_text(text)
        print(f"wrote {args.output}")
    return 0
