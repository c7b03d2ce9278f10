"""Numbers in scenario files, bare (SI) or with a unit: '65 deg', '13 mm', '40 g', '3.0e5 N/m2'.

A value with a unit is converted to SI and must have the dimension of the parameter (or state) it
sets: '65 deg' for a link length is refused, naming both ("is an angle; expected a length in m"),
rather than taken as 1.134 m and failing much later in the initial solve. Besides the units below,
a value may carry the parameter's own unit spelled as the component declares it (`blindgrasp
components TYPE` lists them): '3.0e5 N/m2' for SoftTip.k.
"""
from __future__ import annotations

import math
import re

from .errors import ScenarioError

# unit -> (dimension, its value in SI); a decimal unit divides (65 mm -> 65 / 1000 = 0.065 exactly as
# written in SI: the same DAE, bit for bit)
UNITS = {
    "rad": ("angle", float), "deg": ("angle", math.radians),
    "m": ("length", float), "cm": ("length", lambda v: v / 100), "mm": ("length", lambda v: v / 1000),
    "kg": ("mass", float), "g": ("mass", lambda v: v / 1000),
    "s": ("time", float), "ms": ("time", lambda v: v / 1000),
    "N": ("force", float), "mN": ("force", lambda v: v / 1000),
    "1": ("dimensionless", float),
}
_NAMED = {"angle": "an angle", "length": "a length", "mass": "a mass", "time": "a time", "force": "a force",
          "dimensionless": "a dimensionless number"}
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?i:nan|inf|infinity)"   # nan, inf: refused as not physical, naming the parameter
_VALUE = re.compile(rf"^\s*({_NUMBER})\s*([A-Za-z][A-Za-z0-9./]*)?\s*$")
PATTERN = _VALUE.pattern          # the JSON schema's (blindgrasp/catalog.py)


def parse(value, where: str) -> tuple[float, str | None]:
    """(value in SI, the unit it was given in or None): a number, or a string '<number> [unit]'."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value), None
    m = _VALUE.match(value) if isinstance(value, str) else None
    if m is None:
        raise ScenarioError(f"{where}: expected a number, or a number and a unit ('65 deg', '13 mm'), "
                            f"got {value!r}")
    number, unit = float(m.group(1)), m.group(2)    # YAML 1.1 reads 3.0e5 as text: a bare number here
    return UNITS.get(unit, (None, float))[1](number), unit


def check(unit: str | None, value, expected: str, where: str):
    """ScenarioError unless `unit` (as given with `value`) has the dimension of `expected`, the unit
    of the parameter or state it sets (a unit outside UNITS must be spelled as `expected`)."""
    if unit is None or unit == expected:
        return
    given, wanted = UNITS.get(unit, (None,))[0], UNITS.get(expected, (None,))[0]
    if given is not None and given == wanted:
        return
    what = _NAMED[given] if given else f"in unknown unit '{unit}' (known: {', '.join(u for u in UNITS if u != '1')})"
    need = f"{_NAMED[wanted]} in {expected}" if wanted else f"a value in {expected}"
    raise ScenarioError(f"{where}: {value!r} is {what}; expected {need}")


def numbers(value, where: str, units: list, at=()):
    """A parameter's value (a number, a list, a mapping of them) in SI; (path within it, unit, value
    as given) of each entry given with a unit appended to `units`, for check_given once the
    component has declared the parameter (and so its unit)."""
    if isinstance(value, dict):          # e.g. a controller's own model of a finger: {lengths: [...]}
        return {k: numbers(v, f"{where}.{k}", units, at + (k,)) for k, v in value.items()}
    if isinstance(value, list):
        return [numbers(v, f"{where}[{k + 1}]", units, at + (k + 1,)) for k, v in enumerate(value)]
    number, unit = parse(value, where)
    if unit is not None:
        units.append((at, unit, value))
    return number


def check_given(component, key: str, units: list, where: str):
    """Each entry of parameter `key` given with a unit (numbers' list) has its parameter's dimension;
    one that sets no declared parameter may carry a known unit only."""
    for at, unit, value in units:
        name = ".".join([key] + [a for a in at if isinstance(a, str)])
        index = [a for a in at if isinstance(a, int)]
        params = component.parameters.get(name)
        if not params:
            if unit not in UNITS:
                raise ScenarioError(f"{where}: {value!r} is in unknown unit '{unit}' (known: "
                                    f"{', '.join(u for u in UNITS if u != '1')})")
            continue
        par = params[index[0] - 1 if index and len(params) > 1 else 0]
        check(unit, value, par.unit, f"{where}: component '{component.name}': parameter '{par.name.partition('.')[2]}'")
