"""Named, documented, checked parameters; each becomes a CasADi symbol of the flattened DAE.

Parameters are symbols (not numbers) so that one compiled DAE serves a whole parameter sweep.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca

from .errors import ModelError

positive = (lambda v: v > 0, "> 0")
non_negative = (lambda v: v >= 0, ">= 0")
finite = (lambda v: True, "finite")


@dataclass
class Parameter:
    """One scalar parameter: `component.name` (or `component.name[k]` for vector parameters, 1-based).

    A parameter that is another component's knowledge of the plant (the controller's model of a tip
    radius or a link length) names the plant parameter it `describes`. Unless it was given a value
    of its own, it is *bound* to it (`binding` = that name, like Modelica's `r = tip1.r`): it takes
    the plant's value, and flattening identifies its symbol with the plant's, so one entry of the
    DAE's p serves both.
    """

    name: str
    value: float
    unit: str
    description: str
    symbol: ca.SX = field(repr=False)
    describes: str | None = None    # full name of the plant parameter this one is knowledge of
    binding: str | None = None      # = describes when bound (shares the plant's value and symbol)
    check: tuple = field(default=finite, repr=False, compare=False)   # (ok(v), what is expected)
    plausible: tuple | None = field(default=None, repr=False, compare=False)   # (low, high, what): plausible.py

    def bind(self, target: "Parameter"):
        """Share target's value (and, in the flattened DAE, its symbol)."""
        self.describes = self.binding = target.name
        self.value = target.value

    def validate(self, v: float):
        """ModelError naming this parameter unless v is finite and what its check expects (the same
        message wherever a value enters: the component's constructor, a scenario, simulate(p))."""
        ok, expected = self.check
        component, _, label = self.name.partition(".")
        if not math.isfinite(v) or not ok(v):
            raise ModelError(f"component '{component}': parameter '{label}' = {v!r} [{self.unit}] "
                             f"is not physical: expected {expected} ({self.description})")
        if self.plausible is not None and not self.plausible[0] <= v <= self.plausible[1]:
            low, high, what = self.plausible
            unit = "" if self.unit in ("1", "") else f" {self.unit}"
            raise ModelError(f"component '{component}': parameter '{label}' = {v:g}{unit} is implausible for "
                             f"{what}: expected {low:g} to {high:g}{unit}")

    def __repr__(self):
        bound = f" = {self.binding}" if self.binding else ""
        return f"Parameter({self.name}{bound}: {self.value:g} [{self.unit}])"


def declare(component: str, name: str, value, unit: str, description: str,
            check=finite, size: int | None = None, plausible: tuple | None = None) -> list[Parameter]:
    """Check a user value and create its symbol(s). `size` given: a vector parameter of that length;
    `plausible` (low, high, what): the range a value must also lie in (components/plausible.py)."""
    values = _as_list(component, name, value, size, description)
    ok, expected = check
    params = []
    for k, v in enumerate(values):
        label = f"{name}[{k + 1}]" if size is not None else name
        params.append(Parameter(f"{component}.{label}", float(v), unit, description,
                                ca.SX.sym(f"{component}.{label}"), check=check, plausible=plausible))
        params[-1].validate(v)
    return params


def _as_list(component, name, value, size, description=""):
    where = f"component '{component}': parameter '{name}'"
    if size is None:
        if isinstance(value, (list, tuple)):
            raise ModelError(f"{where} must be a number, got a list {value!r}")
        values = [value]
    else:
        if not isinstance(value, (list, tuple)):
            value = [value] * size
        if len(value) != size:
            what = "one per link" if "link" in description else description     # base: (x, y, z), ...
            raise ModelError(f"{where} needs {size} values ({what}), got {len(value)}: {value!r}")
        values = list(value)
    try:
        return [float(v) for v in values]
    except (TypeError, ValueError):
        raise ModelError(f"{where} must be numeric, got {value!r}") from None


def check_principal_moments(where: str, label: str, moments, of: str = ""):
    """ModelError unless the principal moments (I_X, I_Y, I_Z) of one rigid body satisfy the triangle
    inequalities I_X <= I_Y + I_Z (and cyclically): I_X = int (y^2 + z^2) dm and so on, so no moment
    exceeds the sum of the other two (equality for a lamina; 0.1 % slack for rounded values)."""
    for k in range(3):
        others = moments[(k + 1) % 3] + moments[(k + 2) % 3]
        if moments[k] > 1.001 * others:
            raise ModelError(f"{where}: parameter '{label}'{of} = {list(moments)!r} [kg.m2] is not a rigid body's: "
                             f"its {'XYZ'[k]} moment exceeds the sum of the other two ({others:.4g}); principal "
                             "moments satisfy I_X <= I_Y + I_Z, I_Y <= I_Z + I_X, I_Z <= I_X + I_Y")
