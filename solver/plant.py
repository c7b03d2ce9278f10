"""The plant of a problem: its system without the controller, the torques it drove left as inputs.

Used by the co-simulation's plant slave (blindgrasp.cosim) and by the plant FMU (blindgrasp.fmu).
"""
from __future__ import annotations

from collections.abc import Sequence

from blindgrasp.components import ConstantTorque, GraspController, ModelError, System
from blindgrasp.components.ports import JointTorqueInput

from .problem import Problem


def plant_system(problem: Problem, exclude: Sequence[str] | None = None) -> tuple[System, dict[str, str]]:
    """The problem's system without the components `exclude` (default: its blind-grasp controllers).

    Every joint-torque input those components drove gets a ConstantTorque source named
    `<component>_<port>`; sensor outputs they read stay open. Returns the system and the map
    input name `<component>.u[k]` -> parameter name of the source. ModelError for an unknown
    component or a connection across the cut that is not a joint torque."""
    full = problem.build()
    if exclude is None:
        exclude = [n for n, c in full.components.items() if isinstance(c, GraspController)]
    unknown = [n for n in exclude if n not in full.components]
    if unknown:
        raise ModelError(f"{problem.source}: cannot exclude unknown component(s) {', '.join(unknown)}")
    cut = set(exclude)
    plant = System(f"{full.name}_plant")
    for name, comp in full.components.items():
        if name not in cut:
            plant.add(comp)
    inputs: dict[str, str] = {}
    for a, b in full.connections:
        inside = [p for p in (a, b) if p.component not in cut]
        if len(inside) == 2:
            plant.connect(a, b)
        elif len(inside) == 1:
            port = inside[0]
            if port.direction == "output":
                continue                                   # a sensor the controller read: stays open
            if not isinstance(port, JointTorqueInput):
                raise ModelError(f"{problem.source}: connection {a.path} - {b.path} crosses the plant "
                                 f"boundary at {port.path} ({port.type_name}); only joint-torque inputs "
                                 "can be driven by the master")
            src = ConstantTorque(f"{port.component}_{port.name}", [0.0] * port.size)
            plant.add(src)
            plant.connect(src["torque"], port)
            for k in range(port.size):
                name = f"{port.component}.u[{k + 1}]"
                if name in inputs:
                    raise ModelError(f"{problem.source}: two torque inputs of '{port.component}' are cut; "
                                     "the input names would clash")
                inputs[name] = f"{src.name}.u[{k + 1}]"
    return plant, inputs
