"""The unit of every result column, from the components themselves (variables, port variables,
parameters, observed outputs) and, for what the solver adds, from the table below."""
from __future__ import annotations

from blindgrasp.components.system import FlatSystem

from .diagnostics3d import UNITS_3D

# Columns the solver adds: time, the integrated balances and the paper's analysis quantities
# (solver/diagnostics.py). Units as in the component library: "1" for a dimensionless ratio.
DIAGNOSTIC_UNITS = {
    "time": "s", "event": "1",     # the event rows' marker (solver/events.py)
    "work_in": "J", "dissipated": "J", "damping_work": "J", "passivity_residual": "J",
    "theta": "rad", "dY": "m", "delta_M": "kg", "S": "N.m", "W": "J", "E": "J",
    **{f"{q}{i}": "N" for q in ("delta_f", "delta_lambda", "delta_N", "N", "f", "lambda") for i in (1, 2)},
    "friction_ratio1": "1", "friction_ratio2": "1",
    **UNITS_3D,                  # the 3-D grasp's columns (solver/diagnostics3d.py)
}


def _scalars(name: str, size: int) -> list[str]:
    return [name] if size == 1 else [f"{name}[{k + 1}]" for k in range(size)]


def column_units(flat: FlatSystem) -> dict[str, str]:
    """name -> unit for every variable a run of `flat` can write (states, algebraics, port variables,
    observed outputs, parameters) and the solver's own columns."""
    units = dict(DIAGNOSTIC_UNITS)
    for comp in flat.components.values():
        for par in comp.parameter_list():
            units[par.name] = par.unit
        for var in [v for v, _ in comp.states] + list(comp.algebraics):
            for n in _scalars(var.name, var.symbol.numel()):
                units[n] = var.unit
        for port in comp.ports.values():
            for v in port.vars.values():
                for n in _scalars(f"{port.path}.{v.name}", v.symbol.numel()):
                    units[n] = v.unit
        for name, unit in comp.observed_units.items():
            for n in _scalars(name, comp.observed[name].numel()):
                units[n] = unit
    return units
