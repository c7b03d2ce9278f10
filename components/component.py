"""The component base: parameters, ports, variables, equations, in that order (as MTKStdLib reads).

A component is symbolic. It owns
- parameters (checked, with units) -> symbols of the flattened DAE's p,
- ports (connectors) whose variables are unknowns until flattening eliminates them,
- differential states with their derivatives, algebraic variables,
- equations: residuals 0 = g(...), and *definitions* v = expr that flattening substitutes away
  (they stay available as observed outputs),
- energy, dissipation and input power, which the system sums for the energy and passivity checks,
- captures: parameters set from the consistent initial state (the controller's q_i(0)),
- hybrid modes: discrete states (constant between events), zero-crossing indicators (> 0 while the
  mode is valid) and the component's own rule for the next mode (`initial_modes`, `switch`); the
  solver locates the crossings in time and re-initialises the algebraic variables.
"""
from __future__ import annotations

import functools
import inspect
from dataclasses import dataclass

import casadi as ca

from .errors import ModelError
from .plausible import key_of, range_of
from .parameters import Parameter, declare, finite
from .ports import Port


@dataclass
class Variable:
    name: str
    symbol: ca.SX
    unit: str
    description: str


class Component:
    """Base of every component. `arguments` keeps the constructor arguments as given (defaults left
    out), so a system built in Python can write itself out as a scenario file (`spec`)."""

    type_name = "Component"
    references: tuple[str, ...] = ()     # constructor arguments that name other components

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        init = cls.__dict__.get("__init__")
        if init is None:
            return
        sig = inspect.signature(init)

        @functools.wraps(init)
        def recorded(self, *args, **kwargs):
            if "arguments" not in self.__dict__:          # the outermost constructor records
                given = sig.bind(self, *args, **kwargs).arguments
                extra = {k for k, p in sig.parameters.items() if p.kind is p.VAR_KEYWORD}
                args_ = {k: v for k, v in given.items() if k not in ("self", "name") and k not in extra}
                for k in extra:
                    args_.update(given.get(k, {}))
                self.__dict__["arguments"] = args_
            init(self, *args, **kwargs)

        cls.__init__ = recorded

    def __init__(self, name: str):
        if not name or not name.replace("_", "").isalnum():
            raise ModelError(f"component name {name!r}: expected letters, digits and '_'")
        self.name = name
        self.parameters: dict[str, list[Parameter]] = {}
        self.ports: dict[str, Port] = {}
        self.states: list[tuple[Variable, ca.SX]] = []      # (x, dx/dt)
        self.algebraics: list[Variable] = []
        self.equations: list[tuple[ca.SX, str]] = []
        self.definitions: list[tuple[ca.SX, ca.SX]] = []
        self.observed: dict[str, ca.SX] = {}
        self.observed_units: dict[str, str] = {}            # observed name -> unit (results' units sidecar)
        self.energy = ca.SX(0)        # stored energy (kinetic + potential) [J]
        self.dissipation = ca.SX(0)   # power dissipated inside [W], >= 0
        self.power_in = ca.SX(0)      # power entering through signal ports (q'.u) [W]
        self.captures: list[tuple[str, ca.SX, ca.SX]] = []   # (name, parameter symbols, expression at t = 0)
        self.monitors: list[tuple[str, ca.SX, str]] = []      # (name, expression > 0 while valid, event)
        self.invariants: list[tuple[str, ca.SX, str]] = []    # (name, expression = 0 at t = 0, meaning)
        self.discretes: list[str] = []                         # discrete states (der = 0), full names
        self.integral: set[str] = set()                        # those of them that take integer values
        self.zero_crossings: list[tuple[str, ca.SX, str]] = []  # (name, indicator > 0 in the mode, meaning)
        self.frequent_events = False     # True: switches are routine (friction), not the end of a run

    # -- declarations ------------------------------------------------------------------------
    def parameter(self, name, value, unit, description, check=finite, size=None):
        """Declare a checked parameter `component.name` (a vector of `size` if given); its symbol(s)."""
        params = declare(self.name, name, value, unit, description, check, size,
                         range_of(self.type_name, key_of(self.name, f"{self.name}.{name}")))
        self.parameters[name] = params
        syms = [p.symbol for p in params]
        return ca.vertcat(*syms) if size is not None else syms[0]

    def port(self, cls, name, **kw) -> Port:
        """Declare a port (connector) of type cls named `name`."""
        p = cls(self.name, name, **kw)
        self.ports[name] = p
        return p

    def variable(self, name, size, unit, description):
        """A named symbol `component.name` with unit and description (not yet a state or algebraic)."""
        return Variable(f"{self.name}.{name}", ca.SX.sym(f"{self.name}.{name}", size), unit, description)

    def state(self, name, size, unit, description):
        """Declare a differential state; give its derivative with der()."""
        v = self.variable(name, size, unit, description)
        self.states.append((v, None))
        return v.symbol

    def der(self, x, dx):
        """dx/dt of the state x declared before."""
        for k, (v, d) in enumerate(self.states):
            if v.symbol is x:
                self.states[k] = (v, dx)
                return
        raise ModelError(f"{self.name}: der() of an undeclared state")

    def algebraic(self, name, size, unit, description):
        """Declare an algebraic variable (an unknown of the residuals, e.g. an acceleration)."""
        v = self.variable(name, size, unit, description)
        self.algebraics.append(v)
        return v.symbol

    def equation(self, residual, description):
        """A residual equation 0 = residual."""
        self.equations.append((ca.SX(residual), f"{self.name}: {description}"))

    def define(self, var, expr):
        """var = expr, a definition flattening substitutes (var is a port or observed variable)."""
        self.definitions.append((var, ca.SX(expr)))

    def observe(self, name, expr, unit=None):
        """An observed output `component.name` = expr (sampled in results, never an unknown); unit:
        its unit for the results' units sidecar, e.g. "N", "1" for a ratio."""
        self.observed[f"{self.name}.{name}"] = ca.SX(expr)
        if unit is not None:
            self.observed_units[f"{self.name}.{name}"] = unit

    def monitor(self, name, expr, event):
        """expr must stay > 0 for t > 0; when it does not, the run reports `event at t = ...`."""
        self.monitors.append((f"{self.name}.{name}", ca.SX(expr), event))

    def invariant(self, name, expr, meaning):
        """expr must vanish in the initial state (e.g. a velocity-level constraint): checked at t = 0."""
        self.invariants.append((f"{self.name}.{name}", ca.SX(expr), meaning))

    def discrete(self, name, unit, description, integral=True, size=1):
        """A discrete state: constant between events (x' = 0), changed only by `switch`; integral:
        a mode or flag that takes integer values only (snapped to them after each segment); size > 1:
        a vector (name[1], name[2], ...; a 3-D tip's slip direction)."""
        x = self.state(name, size, unit, description)
        self.der(x, ca.SX.zeros(size))
        names = [f"{self.name}.{name}"] if size == 1 else [f"{self.name}.{name}[{k + 1}]" for k in range(size)]
        self.discretes += names
        if integral:
            self.integral.update(names)
        return x

    def zero_crossing(self, name, indicator, meaning):
        """An event: `indicator` (of x, z, p) is > 0 while the current mode is valid; when it
        reaches 0 the solver calls `switch(name, ctx)` at the located crossing time."""
        self.zero_crossings.append((f"{self.name}.{name}", ca.SX(indicator), meaning))

    # -- hybrid modes: the solver calls these with a context that evaluates this component's
    #    observed variables at the current state and can try other discrete values (z re-solved)
    def initial_modes(self, ctx):
        """The discrete states at t = 0: -> ({local name: value}, why) or None to keep them."""
        return None

    def switch(self, event, ctx):
        """The discrete states after the zero crossing `event` (local name): -> ({name: value}, why)."""
        raise NotImplementedError(f"{self.type_name} '{self.name}' declares events but no switch")

    def mode_name(self, ctx) -> str:
        """The current mode in words (for the event log)."""
        return ""

    def capture(self, name, expr):
        """A parameter `component.name` whose value is expr at the consistent initial state."""
        symbols = ca.SX.sym(f"{self.name}.{name}", ca.SX(expr).numel())
        self.captures.append((f"{self.name}.{name}", symbols, ca.SX(expr)))
        return symbols

    def bind(self, system) -> None:
        """Resolve bindings that depend on the system's connections (called after each add/connect)."""

    # -- access --------------------------------------------------------------------------------
    def __getitem__(self, port_name) -> Port:
        try:
            return self.ports[port_name]
        except KeyError:
            raise ModelError(f"component '{self.name}' ({self.type_name}) has no port '{port_name}'; "
                             f"its ports are: {', '.join(self.ports)}") from None

    def parameter_list(self) -> list[Parameter]:
        """Every scalar parameter, in declaration order."""
        return [p for ps in self.parameters.values() for p in ps]

    def numeric(self, expr):
        """expr with this component's parameters replaced by their values (for testing parts alone)."""
        ps = self.parameter_list()
        return ca.substitute(ca.SX(expr), ca.vertcat(*[p.symbol for p in ps]), ca.DM([p.value for p in ps]))

    def parameter_values(self) -> dict[str, float]:
        """Full name -> value of every scalar parameter."""
        return {p.name: p.value for ps in self.parameters.values() for p in ps}

    def value(self, name):
        """Numeric value(s) of a parameter: float, or list for vector parameters."""
        ps = self.parameters[name]
        return [p.value for p in ps] if len(ps) > 1 or ps[0].name.endswith("]") else ps[0].value

    def spec(self) -> dict:
        """{'type': ..., constructor arguments as given}: this component as a scenario-file entry."""
        out = {"type": self.type_name}
        for key, value in getattr(self, "arguments", {}).items():
            if value is None:
                continue                        # None means "the default"
            if key in self.references:
                value = [c.name for c in value] if isinstance(value, (list, tuple)) else value.name
            out[key] = _plain(value)
        return out

    def __repr__(self):
        n = sum(len(ps) for ps in self.parameters.values())
        return f"{self.type_name}({self.name!r}, {len(self.ports)} ports, {n} parameters)"


def _plain(value):
    """Numbers, lists and dicts as YAML writes them (tuples and numpy scalars/arrays to lists/floats)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, bool) or isinstance(value, (int, str)) or value is None:
        return value
    return float(value)
