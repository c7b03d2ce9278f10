"""Assembly: components, connect(a.port, b.port) with Modelica semantics, and flattening into one
semi-explicit DAE  x' = f(x, z, p), 0 = g(x, z, p).

Connection semantics: in a connection set, potentials (and signals) are equal and flows sum to zero.
Flattening eliminates every variable that a definition or a connection makes explicit (alias
elimination); what it eliminates stays available as an observed expression of (x, z, p).
"""
from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import bindings as bnd
from .component import Component
from .errors import ModelError
from .ports import Port


def _scalar_names(name: str, size: int) -> list[str]:
    return [name] if size == 1 else [f"{name}[{k + 1}]" for k in range(size)]


def _split(sym: ca.SX, name: str):
    names = _scalar_names(name, sym.numel())
    return [(names[k], sym[k]) for k in range(sym.numel())]


class System:
    """A set of named components and the connections between their ports.

    Build it with `add(component)` and `connect(a, b)` (ports or 'component.port' paths), then
    `flatten()` into one DAE. `to_dict()` writes it out in the scenario-file schema;
    `mismatches()` and `parameter_table()` say what the controller's knowledge is bound to.
    """

    def __init__(self, name: str = "system"):
        self.name = name
        self.components: dict[str, Component] = {}
        self.connections: list[tuple[Port, Port]] = []

    def add(self, component: Component) -> Component:
        """Add a component (names are unique); returns it."""
        if component.name in self.components:
            raise ModelError(f"system '{self.name}': two components are named '{component.name}'")
        self.components[component.name] = component
        self.rebind()
        return component

    def rebind(self):
        """Resolve every component's bindings against this system (components may be shared with
        another system, e.g. a plant made of them, which rebinds them to itself)."""
        for comp in self.components.values():
            comp.bind(self)

    def parameters(self) -> dict:
        """Full name -> Parameter, of every component."""
        return bnd.all_parameters(self.components)

    def mismatches(self) -> list[dict]:
        """Knowledge parameters given a value of their own that differs from the plant parameter
        they describe: [{name, value, plant, plant_value}]. Equal own values are not listed."""
        return bnd.mismatches(self.parameters())

    def parameter_table(self) -> list[dict]:
        """One row per scalar parameter: name, value, unit, description, describes (the plant
        parameter it is knowledge of, or None), binding, knowledge ('bound to tip1.r',
        'own value, equal to tip1.r', 'own value, tip1.r = 0.015 (mismatch)' or '')."""
        params = self.parameters()
        return [{"name": p.name, "value": p.value, "unit": p.unit, "description": p.description,
                 "describes": p.describes, "binding": p.binding, "knowledge": bnd.knowledge_note(p, params)}
                for p in params.values()]

    def to_dict(self) -> dict:
        """The system as a scenario file's `name`, `components` and `connections` (the schema of
        blindgrasp/scenario.py): constructor arguments as given, so bound knowledge stays bound."""
        return {"name": self.name,
                "components": {n: c.spec() for n, c in self.components.items()},
                "connections": [[a.path, b.path] for a, b in self.connections]}

    def __repr__(self):
        return (f"System({self.name!r}: {len(self.components)} components, "
                f"{len(self.connections)} connections)")

    def port(self, path: str) -> Port:
        """'component.port' -> the port, with a clear error for unknown names."""
        comp, _, port = path.partition(".")
        if comp not in self.components:
            raise ModelError(f"connection '{path}': unknown component '{comp}'; components are: "
                             f"{', '.join(self.components)}")
        if not port:
            raise ModelError(f"connection '{path}': expected 'component.port'")
        return self.components[comp][port]

    def connect(self, a: Port | str, b: Port | str):
        """Connect two ports (objects or 'component.port'): potentials equal, flows sum to zero."""
        a = self.port(a) if isinstance(a, str) else a
        b = self.port(b) if isinstance(b, str) else b
        for p in (a, b):
            if self.components.get(p.component) is None or p not in self.components[p.component].ports.values():
                raise ModelError(f"connect({a.path}, {b.path}): port {p.path} is not in system '{self.name}'")
        why = a.compatible(b)
        if why is None and a.direction is not None and a.direction == b.direction:
            why = f"both are signal {a.direction}s"
        if why:
            raise ModelError(f"connect({a.path}, {b.path}): {why}")
        self.connections.append((a, b))
        self.rebind()

    def flatten(self) -> "FlatSystem":
        """One semi-explicit index-1 DAE (FlatSystem); ModelError naming what does not fit."""
        return _flatten(self)


@dataclass
class FlatSystem:
    """The flattened DAE and everything needed to read its solution back in the components' terms."""

    x: ca.SX
    z: ca.SX
    p: ca.SX
    ode: ca.SX
    alg: ca.SX
    x_names: list[str]
    z_names: list[str]
    p_names: list[str]
    p_values: list[float]
    alg_descriptions: list[str]
    observed: dict[str, ca.SX]          # every variable of every component, as an expression of (x, z, p)
    energy: ca.SX                       # plant + controller stored energy (sum of components)
    dissipation: ca.SX
    power_in: ca.SX
    captures: list[tuple[list[int], ca.SX]] = field(default_factory=list)  # p indices <- expr(x) at t = 0
    monitors: list[tuple[str, ca.SX, str]] = field(default_factory=list)   # (name, expr > 0, event)
    invariants: list[tuple[str, ca.SX, str]] = field(default_factory=list)  # (name, expr = 0 at t = 0, meaning)
    components: dict[str, Component] = field(default_factory=dict)
    bindings: dict[str, str] = field(default_factory=dict)   # bound parameter -> plant parameter in p
    zero_crossings: list[tuple[str, ca.SX, str]] = field(default_factory=list)  # (name, indicator > 0, meaning)
    aliases: dict[str, str] = field(default_factory=dict)    # port variable -> the connected one holding its
                                                             # value ('-name': a flow's other side); _aliases
    memo: dict = field(default_factory=dict, repr=False, compare=False)   # functions built once, by users

    def expr(self, name: str) -> ca.SX:
        """The expression of a variable (state, algebraic, port or observed) in (x, z, p)."""
        if name in self.observed:
            return self.observed[name]
        raise ModelError(f"no variable '{name}' in the flattened system")

    def p_index(self, name: str) -> int:
        """Index of a parameter in p; a bound parameter's name is an error naming its plant parameter."""
        if name in self.p_names:
            return self.p_names.index(name)
        bnd.p_vector(self.p_names, self.p_values, {name: 0.0}, self.bindings)   # raises, with hints
        raise ModelError(f"unknown parameter '{name}'")

    def parameter(self, name: str) -> ca.SX:
        """The symbol of a parameter in p, following a binding (controller.radii[1] -> tip1.r)."""
        return self.p[self.p_index(self.bindings.get(name, name))]

    def bind(self, expr) -> ca.SX:
        """expr in the components' own symbols (e.g. the controller's finger model) -> in p's symbols."""
        own, plant = bnd.substitution(bnd.all_parameters(self.components), self.bindings)
        return ca.substitute(ca.SX(expr), own, plant) if self.bindings else ca.SX(expr)

    def p_vector(self, given=None) -> np.ndarray:
        """p from the defaults and `given`: None, a full vector (order of p_names), or a mapping
        name -> value ('tip1.r': 0.015, 'finger1.lengths[2]': 0.04 or 'finger1.lengths': [...]).
        Unknown names raise ModelError with close matches; a bound name says what to set instead;
        captured parameters (the controller's q_i(0)) are set from the initial state, not here."""
        if isinstance(given, Mapping):
            captured = {self.p_names[k] for idx, _ in self.captures for k in idx}
            for name in given:
                if name in captured or any(c.startswith(f"{name}[") for c in captured):
                    raise ModelError(f"parameter '{name}' is captured from the initial state at t = 0 "
                                     "(eqs. 19-20); set the initial state instead")
        p = bnd.p_vector(self.p_names, self.p_values, given, self.bindings)
        if given is not None:
            for k, par in self._checked_parameters:
                par.validate(float(p[k]))
        return p

    @functools.cached_property
    def _checked_parameters(self) -> list:
        """(index in p, Parameter) of every declared parameter that p holds but the captured ones
        (set from the initial state): what a given p is checked against."""
        params = bnd.all_parameters(self.components)
        captured = {k for idx, _ in self.captures for k in idx}
        return [(k, params[n]) for k, n in enumerate(self.p_names) if n in params and k not in captured]

    def mismatches(self, p=None) -> list[dict]:
        """Own-valued knowledge differing from the plant, judged with the values in p (default p_values)."""
        params = bnd.all_parameters(self.components)
        values = None if p is None else {n: float(v) for n, v in zip(self.p_names, p)}
        return bnd.mismatches(params, values)

    def __repr__(self):
        return (f"FlatSystem({self.x.numel()} states, {self.z.numel()} algebraic, {self.p.numel()} "
                f"parameters, {len(self.bindings)} bound, {len(self.observed)} observed)")

    def function(self, name, exprs) -> ca.Function:
        """A CasADi Function (x, z, p) -> the expressions, stacked."""
        return ca.Function(name, [self.x, self.z, self.p], [ca.vertcat(*exprs)], ["x", "z", "p"], ["out"])

    @functools.cached_property
    def consistency(self) -> ca.Function:
        """(x, z, p) -> (g, dg/dz, x'): what a consistent start needs; built once per system."""
        return ca.Function("consistency", [self.x, self.z, self.p],
                           [self.alg, ca.jacobian(self.alg, self.z), self.ode])

    @functools.cached_property
    def monitor_values(self) -> ca.Function | None:
        """(x, z, p) -> the monitored expressions (each must stay > 0), or None if there are none."""
        return self.function("monitors", [e for _, e, _ in self.monitors]) if self.monitors else None


class _Sets:
    """Union-find over scalar port variables."""

    def __init__(self):
        self.parent = {}

    def find(self, k):
        self.parent.setdefault(k, k)
        while self.parent[k] != k:
            self.parent[k] = self.parent[self.parent[k]]
            k = self.parent[k]
        return k

    def union(self, a, b):
        self.parent[self.find(a)] = self.find(b)


def _check_connected(system: System):
    connected = {p.path for c in system.connections for p in c}
    loose = [f"{port.path} ({port.type_name} of {comp.type_name} '{comp.name}')"
             for comp in system.components.values() for port in comp.ports.values()
             if port.path not in connected and port.direction != "output"]   # outputs may dangle
    if loose:
        raise ModelError(f"unconnected port{'s' if len(loose) > 1 else ''} {', '.join(loose)}: connect "
                         "each (a FreeFrame or a source component closes a port on purpose)")


def _port_scalars(system: System):
    """Every scalar port variable: name -> symbol, name -> kind, name -> defining expression."""
    sym, kind, defs = {}, {}, {}
    for comp in system.components.values():
        for port in comp.ports.values():
            for v in port.vars.values():
                for n, s in _split(v.symbol, f"{port.path}.{v.name}"):
                    sym[n], kind[n] = s, v.kind
    by_symname = {s.name(): n for n, s in sym.items()}
    for comp in system.components.values():
        for var, expr in comp.definitions:
            for k in range(var.numel()):
                if var[k].name() not in by_symname:
                    raise ModelError(f"{comp.name}: define() applies to port variables only")
                defs[by_symname[var[k].name()]] = expr[k]
    return sym, kind, defs


def _connection_sets(system: System, names):
    sets = _Sets()
    for a, b in system.connections:
        for vname, va in a.vars.items():
            for (na, _), (nb, _) in zip(_split(va.symbol, f"{a.path}.{vname}"),
                                        _split(b.vars[vname].symbol, f"{b.path}.{vname}")):
                sets.union(na, nb)
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(sets.find(n), []).append(n)
    return [sorted(g) for g in groups.values()]


def _eliminate(groups, sym, kind, defs):
    """Connection semantics as eliminations: in a set, potentials take the one defined value
    (two definitions: a residual), flows sum to zero (one undefined flow is solved for).
    -> (name -> expression, extra residuals, their descriptions, names left unknown)."""
    elim: dict[str, ca.SX] = {}
    extra_res, extra_desc, unknowns = [], [], []
    for members in groups:
        defined = [m for m in members if m in defs]
        free = [m for m in members if m not in defs]
        for m in defined:
            elim[m] = defs[m]
        if kind[members[0]] == "flow":
            total = sum((defs[m] for m in defined), ca.SX(0))
            if not free:
                extra_res.append(total)
                extra_desc.append(f"flow balance at {', '.join(members)}")
                continue
            unknowns += free[1:]
            elim[free[0]] = -(total + sum((sym[m] for m in free[1:]), ca.SX(0)))
        else:
            if not defined:
                unknowns.append(free[0])
                ref = sym[free[0]]
                free = free[1:]
            else:
                ref = defs[defined[0]]
                for m in defined[1:]:
                    extra_res.append(defs[m] - ref)
                    extra_desc.append(f"{m} = {defined[0]}")
            for m in free:
                elim[m] = ref
    return elim, extra_res, extra_desc, unknowns


def _aliases(groups, kind, defs) -> dict[str, str]:
    """Each connected variable once: in a connection set of potentials (or signals) every member
    equals the one its component defines (the finger's tip frame pose, the finger's sensor); of a
    flow pair, the other side is the negated defined one. No defined member: the first by name.
    Exact equalities only: a set with two definitions (equal through a residual, to the solver's
    tolerance) or a flow set of three or more keeps every member. -> member -> name or '-name'."""
    out = {}
    for members in groups:
        flow = kind[members[0]] == "flow"
        if len(members) < 2 or (flow and len(members) > 2) or sum(m in defs for m in members) > 1:
            continue
        owner = next((m for m in members if m in defs), members[0])
        out.update({m: ("-" if flow else "") + owner for m in members if m != owner})
    return out


def _resolver(elim, sym):
    """A function substituting every eliminated variable by its expression in the unknowns."""
    names = list(elim)
    if not names:
        return lambda e: ca.SX(e)
    esyms = ca.vertcat(*[sym[n] for n in names])
    eexpr = ca.vertcat(*[elim[n] for n in names])
    for _ in range(len(names) + 1):           # chains of definitions: one level per pass
        if not ca.depends_on(eexpr, esyms):
            break
        eexpr = ca.substitute(eexpr, esyms, eexpr)
    else:
        raise ModelError("the definitions form an algebraic loop; flattening cannot order them")
    return lambda e: ca.substitute(ca.SX(e), esyms, eexpr)


def _flatten(system: System) -> FlatSystem:
    comps = system.components
    _check_connected(system)
    system.rebind()
    params = bnd.all_parameters(comps)
    bindings = bnd.resolve(params)                  # bound knowledge -> the plant's parameter
    sym, kind, defs = _port_scalars(system)
    groups = _connection_sets(system, sym)
    elim, extra_res, extra_desc, unknowns = _eliminate(groups, sym, kind, defs)
    resolve_ports = _resolver(elim, sym)
    own, plant = bnd.substitution(params, bindings)

    def resolve(e):
        e = resolve_ports(e)
        return ca.substitute(e, own, plant) if bindings else e

    x_syms, x_names, ode = [], [], []
    z_syms, z_names = [], []
    p_syms, p_names, p_values = [], [], []
    res, desc = [], []
    observed, captures, monitors, invariants, zeros = {}, [], [], [], []
    energy = dissipation = power_in = ca.SX(0)
    for comp in comps.values():
        for v, d in comp.states:
            if d is None:
                raise ModelError(f"{comp.name}: state {v.name} has no derivative")
            x_syms.append(v.symbol)
            x_names += _scalar_names(v.name, v.symbol.numel())
            ode.append(d)
        for v in comp.algebraics:
            z_syms.append(v.symbol)
            z_names += _scalar_names(v.name, v.symbol.numel())
        for par in comp.parameter_list():
            if par.name in bindings:
                continue                            # one symbol: the plant's
            p_syms.append(par.symbol)
            p_names.append(par.name)
            p_values.append(par.value)
        for cname, csyms, cexpr in comp.captures:
            idx = list(range(len(p_names), len(p_names) + csyms.numel()))
            p_syms.append(csyms)
            p_names += _scalar_names(cname, csyms.numel())
            p_values += [float("nan")] * csyms.numel()
            captures.append((idx, cexpr))
        for e, dsc in comp.equations:
            res.append(e)
            desc += [dsc] * e.numel()
        for k, e in comp.observed.items():
            for j, name in enumerate(_scalar_names(k, e.numel())):
                observed[name] = e[j]
        monitors += comp.monitors
        invariants += comp.invariants
        zeros += comp.zero_crossings
        energy += comp.energy
        dissipation += comp.dissipation
        power_in += comp.power_in
    for n in unknowns:
        z_syms.append(sym[n])
        z_names.append(n)
    res += extra_res
    desc += extra_desc
    for n in sym:
        observed[n] = sym[n] if n not in elim else None
    x = ca.vertcat(*x_syms)
    z = ca.vertcat(*z_syms)
    p = ca.vertcat(*p_syms)
    allv = ca.vertcat(x, z)
    for k, v in enumerate(x_names):
        observed[v] = x[k]
    for k, v in enumerate(z_names):
        observed.setdefault(v, z[k])
    # resolve observed port variables and expressions
    keys = list(observed)
    vals = ca.vertcat(*[sym[k] if observed[k] is None else observed[k] for k in keys])
    vals = resolve(vals)
    observed = {k: vals[i] for i, k in enumerate(keys)}

    alg = resolve(ca.vertcat(*res))
    ode = resolve(ca.vertcat(*ode))
    energy, dissipation, power_in = resolve(energy), resolve(dissipation), resolve(power_in)
    captures = [(idx, resolve(e)) for idx, e in captures]
    monitors = [(n, resolve(e), ev) for n, e, ev in monitors]
    invariants = [(n, resolve(e), m) for n, e, m in invariants]
    zeros = [(n, resolve(e), m) for n, e, m in zeros]
    if alg.numel() != z.numel():
        raise ModelError(f"system '{system.name}' is not square: {alg.numel()} equations for "
                         f"{z.numel()} algebraic unknowns ({', '.join(z_names)})")
    known = ca.vertcat(allv, p)
    for what, e in (("equations", alg), ("derivatives", ode)):
        stray = [s for s in ca.symvar(e) if not ca.depends_on(s, known)] if e.numel() else []
        if stray:
            raise ModelError(f"system '{system.name}': {what} reference undetermined variables "
                             f"{', '.join(str(s) for s in stray)}")
    return FlatSystem(x, z, p, ode, alg, x_names, z_names, p_names, p_values, desc, observed,
                      energy, dissipation, power_in, captures, monitors, invariants, dict(comps),
                      bindings=bindings, zero_crossings=zeros, aliases=_aliases(groups, kind, defs))

