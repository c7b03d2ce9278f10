"""Small boundary components for testing parts alone (Modelica's sources and fixed ends)."""
from __future__ import annotations

import casadi as ca

from .component import Component
from .parameters import finite
from .ports import Frame2D, Frame3D, JointTorqueOutput


class ConstantTorque(Component):
    """Joint torques u = const. Connector: torque (JointTorque output). Parameter: u [N.m]."""

    type_name = "ConstantTorque"

    def __init__(self, name, u):
        super().__init__(name)
        u = list(u) if isinstance(u, (list, tuple)) else [u]
        val = self.parameter("u", u, "N.m", "joint torques", finite, len(u))
        out = self.port(JointTorqueOutput, "torque", size=len(u))
        self.define(out.u, val)


class FreeFrame(Component):
    """A frame end on which nothing acts: zero force and moment. Connector: frame (Frame2D)."""

    type_name = "FreeFrame"

    def __init__(self, name):
        super().__init__(name)
        fr = self.port(Frame2D, "frame")
        self.define(fr.f, ca.DM.zeros(2))
        self.define(fr.t, 0)


class FreeFrame3D(Component):
    """A spatial frame end on which nothing acts: zero force and moment. Connector: frame (Frame3D)."""

    type_name = "FreeFrame3D"

    def __init__(self, name):
        super().__init__(name)
        fr = self.port(Frame3D, "frame")
        self.define(fr.f, ca.DM.zeros(3))
        self.define(fr.t, ca.DM.zeros(3))
