"""RigidObject3D: a thin rigid plate under gravity with two parallel flat faces (Sec. VI, Fig. 5)."""
from __future__ import annotations

import casadi as ca

from .component import Component
from .errors import ModelError
from .frames3d import E_Y, flat, skew
from .parameters import check_principal_moments, non_negative, positive
from .ports import Frame3D

_TINY = 1e-300          # |q|^2 floor: an unset quaternion (0) reads as the identity, not NaN, until
                        # the initial check refuses it by name


def quat_rotation(q):
    """R (body -> base) of the quaternion q = (w, x, y, z), normalised: R = I + 2 s [v]x + 2 [v]x^2
    for q/|q| = (s, v). Only q's direction matters, so the integrator's drift of |q| never enters."""
    u = q / ca.sqrt(ca.fmax(ca.dot(q, q), _TINY))
    S = skew(u[1:4])
    return ca.DM.eye(3) + 2 * u[0] * S + 2 * S @ S


def quat_rate(q, w):
    """q' = 1/2 (0, w) (x) q for w in the base frame (dR/dt = skew(w) R); d|q|^2/dt = 0 exactly."""
    s, v = q[0], q[1:4]
    return 0.5 * ca.vertcat(-ca.dot(w, v), s * w + ca.cross(w, v))


class RigidObject3D(Component):
    """Rigid plate under gravity (+y), Newton-Euler about the mass centre, all vectors in the base frame:
        M a = M g e_y + f_1 + f_2,      I_w w' + w x I_w w = sum_i (t_i + d_i x f_i),   I_w = R I R^T
    with d_i the offset of surface frame i from the mass centre. Orientation: the unit quaternion
    `quat` (w, x, y, z) body -> base, q' = 1/2 (0, w) (x) q, R = R(q/|q|) (quat_rotation).
    Body axes: X the faces' normal (towards face 2), Y along the height (down at rest), Z along the
    depth; the faces are the planes X = -l1 (face 1) and X = +l2 (face 2), h high and `depth` deep.
    Surface frame i sits at the foot of the normal from the mass centre, X axis = outward normal:
    surface1 at x - l1 X_obj with axes R diag(-1, -1, 1), surface2 at x + l2 X_obj with axes R (the
    2-D object's surface frames, theta0 = 0, embedded: with quat = (cos theta/2, 0, 0, -sin theta/2)
    it is RigidObject2D at angle theta, tests/test_bodies3d.py).
    Each face is the h x depth rectangle centred on its surface frame's origin: its tangent axes
    t_Y = -+Y_obj, t_Z = Z_obj carry the extents (h, depth) (face_extent), the edges of a tip on it.

    States:     x [m] mass centre (3), quat [1] orientation (4: w, x, y, z; unit length at t = 0),
                v [m/s] mass-centre velocity (3), w [rad/s] angular velocity (3, base frame).
    Algebraic:  a [m/s2] (3), dw [rad/s2] (3, base frame).
    Observed:   R [1] (9, axes X, Y, Z column by column), L [N.m.s] angular momentum about the mass
                centre (base frame), quat_norm [1] |quat|, K, P [J].
    Connectors: surface1 (face 1, the left one at rest), surface2 (face 2): Frame3D.
    Parameters: M [kg], inertia [kg.m2] principal moments (I_X, I_Y, I_Z) about the body axes,
                l1, l2 [m] mass centre to face 1 / face 2, h [m] height (face extent along Y),
                depth [m] (face extent along Z), g [m/s2].
    """

    type_name = "RigidObject3D"

    def __init__(self, name, M, inertia, l1, l2, h, depth, g=9.81):
        super().__init__(name)
        if not (isinstance(inertia, (list, tuple)) and len(inertia) == 3):
            raise ModelError(f"component '{name}' (RigidObject3D): parameter 'inertia' needs the three principal "
                             f"moments [I_X, I_Y, I_Z] about the body axes (X the faces' normal, Y the height, "
                             f"Z the depth), got {inertia!r}")
        # parameters
        M = self.parameter("M", M, "kg", "object mass", positive)
        I = self.parameter("inertia", inertia, "kg.m2",
                           "principal inertias (I_X, I_Y, I_Z) about the mass centre: X the faces' normal, "
                           "Y along the height, Z along the depth", positive, 3)
        check_principal_moments(f"component '{name}' (RigidObject3D)", "inertia", self.value("inertia"))
        l1 = self.parameter("l1", l1, "m", "distance from mass centre to face 1", positive)
        l2 = self.parameter("l2", l2, "m", "distance from mass centre to face 2", positive)
        self.parameter("h", h, "m", "height of the faces (extent along the body Y axis)", positive)
        self.parameter("depth", depth, "m", "depth of the faces (extent along the body Z axis)", positive)
        g = self.parameter("g", g, "m/s2", "gravity acceleration along +y", non_negative)
        # ports
        s1 = self.port(Frame3D, "surface1", description="face 1 (left), X axis = outward normal")
        s2 = self.port(Frame3D, "surface2", description="face 2 (right), X axis = outward normal")
        # variables
        x = self.state("x", 3, "m", "mass-centre position")
        q = self.state("quat", 4, "1", "orientation quaternion (w, x, y, z), body -> base")
        v = self.state("v", 3, "m/s", "mass-centre velocity")
        w = self.state("w", 3, "rad/s", "angular velocity (base frame)")
        a = self.algebraic("a", 3, "m/s2", "mass-centre acceleration")
        dw = self.algebraic("dw", 3, "rad/s2", "angular acceleration (base frame)")
        self.der(x, v)
        self.der(q, quat_rate(q, w))
        self.der(v, a)
        self.der(w, dw)
        # equations
        R = quat_rotation(q)
        Iw = R @ ca.diag(I) @ R.T
        moment = 0
        for port, d, axes in ((s1, -l1 * R[:, 0], R @ ca.diag(ca.DM([-1, -1, 1]))), (s2, l2 * R[:, 0], R)):
            wd = ca.cross(w, d)
            for var, expr in ((port.r, x + d), (port.R, flat(axes)), (port.v, v + wd), (port.w, w),
                              (port.a, a + ca.cross(dw, d) + ca.cross(w, wd)), (port.dw, dw)):
                self.define(var, expr)
            moment += port.t + ca.cross(d, port.f)
        self.equation(M * a - M * g * E_Y - s1.f - s2.f, "Newton: translation")
        self.equation(Iw @ dw + ca.cross(w, Iw @ w) - moment, "Euler: rotation about the mass centre")
        K = 0.5 * M * ca.dot(v, v) + 0.5 * ca.dot(w, Iw @ w)
        P = -M * g * x[1]
        self.energy = K + P
        self.observe("R", flat(R), "1")
        self.observe("L", Iw @ w, "N.m.s")
        self.observe("quat_norm", ca.norm_2(q), "1")
        self.observe("K", K, "J")
        self.observe("P", P, "J")
        self.invariant("unit_quat", ca.dot(q, q) - 1,
                       "the orientation quaternion quat = (w, x, y, z) must have unit length to 1e-9 (a yaw "
                       "a about the vertical: (cos a/2, 0, sin a/2, 0) written to 10 digits or more)")

    def face_extent(self, port: str):
        """(h, depth): the Parameters giving the extent of the face on `port` along its t_Y, t_Z."""
        if port not in ("surface1", "surface2"):
            return None
        return (*self.parameters["h"], *self.parameters["depth"])
