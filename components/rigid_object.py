"""RigidObject2D: a rigid body in the vertical plane with two flat, possibly inclined, surfaces."""
from __future__ import annotations

import math

import casadi as ca

from .component import Component
from .frames import moment, r_X
from .parameters import finite, non_negative, positive
from .ports import Frame2D


class RigidObject2D(Component):
    """Rigid object under gravity (+y), Newton-Euler: M x'' = M g e_y + sum f_s, I theta'' = sum moments.

    Surface i is the plane at distance l_i from the mass centre with outward normal
    n_1 = -r'_X1 = -r_X(theta - theta0), n_2 = r'_X2 = r_X(theta + theta0) (eqs. 40-41); theta0 = 0 gives
    parallel surfaces. Surface frame i has its origin at the foot of the normal from the mass centre
    and its X axis along n_i.

    Faces have edges: face i is the segment of its surface within h_i/2 of its centre, the surface
    frame's origin (the foot of the normal), with h_i = h unless h1 / h2 is given (faces of different
    lengths). A tip on face i reads h_i through face_extent (components/contact.py) and leaves the
    face when its contact point crosses an edge.

    States:     x [m] (x, y) mass centre, theta [rad], v [m/s], w [rad/s].
    Algebraic:  a [m/s2], dw [rad/s2].
    Connectors: surface1 (left), surface2 (right): Frame2D.
    Parameters: M [kg], I [kg.m2], l1, l2 [m], h [m] height (extent of the faces along them),
                theta0 [rad] inclination, g [m/s2]; h1, h2 [m] (optional) the extent of face 1 / 2
                where it differs from h.
    """

    type_name = "RigidObject2D"

    def __init__(self, name, M, I, l1, l2, h, theta0=0.0, g=9.81, theta0_deg=None, h1=None, h2=None):
        super().__init__(name)
        if theta0_deg is not None:
            theta0 = math.radians(theta0_deg)
        M = self.parameter("M", M, "kg", "object mass", positive)
        I = self.parameter("I", I, "kg.m2", "inertia about the mass centre", positive)
        l1 = self.parameter("l1", l1, "m", "distance from mass centre to surface 1", positive)
        l2 = self.parameter("l2", l2, "m", "distance from mass centre to surface 2", positive)
        self.parameter("h", h, "m", "height of the object (face extent)", positive)
        self._faces = {}
        for port, extent in (("surface1", h1), ("surface2", h2)):
            key = f"h{port[-1]}"
            if extent is not None:
                self.parameter(key, extent, "m", f"extent of face {port[-1]} about its centre (the foot of "
                               "the normal from the mass centre)", positive)
            self._faces[port] = key if extent is not None else "h"
        th0 = self.parameter("theta0", theta0, "rad", "inclination of the surfaces (eqs. 40-41)", finite)
        g = self.parameter("g", g, "m/s2", "gravity acceleration along +y", non_negative)
        s1 = self.port(Frame2D, "surface1", description="left surface, X axis = outward normal")
        s2 = self.port(Frame2D, "surface2", description="right surface, X axis = outward normal")
        x = self.state("x", 2, "m", "mass-centre position")
        th = self.state("theta", 1, "rad", "object angle")
        v = self.state("v", 2, "m/s", "mass-centre velocity")
        w = self.state("w", 1, "rad/s", "angular velocity")
        a = self.algebraic("a", 2, "m/s2", "mass-centre acceleration")
        dw = self.algebraic("dw", 1, "rad/s2", "angular acceleration")
        self.der(x, v)
        self.der(th, w)
        self.der(v, a)
        self.der(w, dw)

        torque = 0
        for port, l, phi in ((s1, l1, th + ca.pi - th0), (s2, l2, th + th0)):
            offset = l * r_X(phi)
            pos = x + offset
            d_offset = w * ca.vertcat(offset[1], -offset[0])
            self.define(port.r, pos)
            self.define(port.phi, phi)
            self.define(port.v, v + d_offset)
            self.define(port.w, w)
            self.define(port.a, a + dw * ca.vertcat(offset[1], -offset[0]) - w ** 2 * offset)
            self.define(port.dw, dw)
            torque += port.t + moment(offset, port.f)
        self.equation(M * a - M * g * ca.vertcat(0, 1) - s1.f - s2.f, "Newton: translation")
        self.equation(I * dw - torque, "Euler: rotation")
        self.energy = 0.5 * M * ca.dot(v, v) + 0.5 * I * w ** 2 - M * g * x[1]

    def face_extent(self, port: str):
        """(h_i,): the Parameter giving the extent of the face on `port` (surface1 | surface2)."""
        return tuple(self.parameters[self._faces[port]]) if port in self._faces else None
