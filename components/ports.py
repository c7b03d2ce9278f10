"""Connectors. A port groups potential variables (equal across a connection) and flow variables
(summing to zero across a connection), as Modelica connectors do.

Sign rule for every flow: positive flow goes *into* the component that owns the port. So
`finger.tip.f` is the force the environment exerts on the finger at its tip frame, and for a
connection of two frames a.f + b.f = 0 (the third law).

Signal ports (joint sensors, joint torques) are causal: one output drives any number of inputs.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca


@dataclass
class PortVariable:
    name: str                 # e.g. "r", "f"
    size: int
    kind: str                 # "potential" | "flow" | "signal"
    unit: str
    description: str
    symbol: ca.SX = field(repr=False, default=None)


class Port:
    """A named connector instance on a component; its variables are symbols `component.port.var`."""

    type_name = "Port"
    variables: tuple[tuple[str, int, str, str, str], ...] = ()   # (name, size, kind, unit, description)
    direction: str | None = None                                   # signal ports: "input" | "output"

    def __init__(self, component: str, name: str, size: int | None = None, description: str = ""):
        self.component = component
        self.name = name
        self.description = description
        self.vars: dict[str, PortVariable] = {}
        for vname, vsize, kind, unit, desc in self.variables:
            n = size if vsize == 0 else vsize  # size 0: the port's size (number of joints)
            self.vars[vname] = PortVariable(vname, n, kind, unit, desc,
                                            ca.SX.sym(f"{component}.{name}.{vname}", n))
        self.size = size

    @property
    def path(self) -> str:
        """'component.port'."""
        return f"{self.component}.{self.name}"

    def __getattr__(self, item):
        try:
            return self.__dict__["vars"][item].symbol
        except KeyError:
            raise AttributeError(item) from None

    def __repr__(self):
        return f"{self.type_name}({self.path})"

    def compatible(self, other: "Port") -> str | None:
        """None if the two ports may be connected, else the reason."""
        if type(self).type_name != type(other).type_name:
            return f"a {self.type_name} port cannot be connected to a {other.type_name} port"
        if self.size != other.size:
            return f"sizes differ ({self.size} vs {other.size})"
        return None


class Frame2D(Port):
    """Planar frame: pose, its velocity and acceleration (potentials); force and moment (flows).

    Carrying velocity and acceleration lets a contact state its constraint at acceleration level
    from the kinematics each side computes of its own states (r = fk(q), v = J q', a = J q'' + J' q').
    """

    type_name = "Frame2D"
    variables = (
        ("r", 2, "potential", "m", "origin position in the base frame"),
        ("phi", 1, "potential", "rad", "orientation angle (axes r_X(phi), r_Y(phi))"),
        ("v", 2, "potential", "m/s", "origin velocity"),
        ("w", 1, "potential", "rad/s", "angular velocity"),
        ("a", 2, "potential", "m/s2", "origin acceleration"),
        ("dw", 1, "potential", "rad/s2", "angular acceleration"),
        ("f", 2, "flow", "N", "force on the owning component, at the origin"),
        ("t", 1, "flow", "N.m", "moment on the owning component, about the origin"),
    )

    def __init__(self, component, name, description=""):
        super().__init__(component, name, None, description)

    @property
    def position(self):
        """(r, phi) stacked."""
        return ca.vertcat(self.r, self.phi)

    @property
    def velocity(self):
        """(v, w) stacked."""
        return ca.vertcat(self.v, self.w)

    @property
    def acceleration(self):
        """(a, dw) stacked."""
        return ca.vertcat(self.a, self.dw)


class Frame3D(Port):
    """Spatial frame: pose, its velocity and acceleration (potentials); force and moment (flows).

    Orientation R is the rotation matrix body -> base, its 9 entries column by column (the frame's
    X, Y, Z axes; components/frames3d.py: flat/unflat). w, dw, t are base-frame vectors."""

    type_name = "Frame3D"
    variables = (
        ("r", 3, "potential", "m", "origin position in the base frame"),
        ("R", 9, "potential", "1", "orientation: axes X, Y, Z in base coordinates, column by column"),
        ("v", 3, "potential", "m/s", "origin velocity"),
        ("w", 3, "potential", "rad/s", "angular velocity (base frame)"),
        ("a", 3, "potential", "m/s2", "origin acceleration"),
        ("dw", 3, "potential", "rad/s2", "angular acceleration (base frame)"),
        ("f", 3, "flow", "N", "force on the owning component, at the origin"),
        ("t", 3, "flow", "N.m", "moment on the owning component, about the origin (base frame)"),
    )

    def __init__(self, component, name, description=""):
        super().__init__(component, name, None, description)


class JointSensorOutput(Port):
    """Joint angles q [rad] and velocities qd [rad/s] of a finger (signal output)."""

    type_name = "JointSensor"
    direction = "output"
    variables = (("q", 0, "signal", "rad", "joint angles"),
                 ("qd", 0, "signal", "rad/s", "joint angular velocities"))


class JointSensorInput(JointSensorOutput):
    """Joint angles and velocities read by a controller (signal input)."""

    direction = "input"


class JointTorqueInput(Port):
    """Joint torques u [N.m] driving a finger (signal input)."""

    type_name = "JointTorque"
    direction = "input"
    variables = (("u", 0, "signal", "N.m", "joint torques"),)


class JointTorqueOutput(JointTorqueInput):
    """Joint torques u [N.m] computed by a controller or a source (signal output)."""

    direction = "output"
