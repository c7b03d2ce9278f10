"""SpatialFinger: a base joint about the vertical axis (optional), then a planar chain of n links."""
from __future__ import annotations

import casadi as ca

from . import kinematics3d as kin
from .component import Component
from .errors import ModelError
from .finger import joint_rate, lagrange_lhs, store_energy
from .frames3d import angular_velocity, flat
from .parameters import check_principal_moments, finite, non_negative, positive
from .ports import Frame3D, JointSensorOutput, JointTorqueInput


def frame_motion3d(r, w, q, qd, qdd):
    """v = J_v q', a = J_v q'' + J_v' q'; dw likewise from w = J_w q' (w already linear in q')."""
    v = ca.jtimes(r, q, qd)
    return v, joint_rate(v, q, qd, qdd), joint_rate(w, q, qd, qdd)


class SpatialFinger(Component):
    """Spatial finger (Sec. VI, Fig. 5); Lagrange: d/dt dK/dq' - dK/dq + dP/dq = u + J_v^T f + J_w^T t.

    Joints q = (q_0, q_1, ..., q_n): q_0 (the paper's q_20, e_02 = (1, 0, 0)) turns the whole chain
    plane about the vertical axis y through the base; q_1..q_n are the planar joints (the 2-D
    finger's). Without `base_joint` q = (q_1..q_n): the planar left finger placed in 3-D (e_1 = (1, 1)).
    Link j has the frame R_j = rot_y(q_0) R(phi_j), phi_j = handedness (q_1 + ... + q_j), and points
    along its Y axis (components/kinematics3d.py). K and P are the links' (kinematics3d) plus the
    base-joint body's 1/2 I_0 q_0'^2: Table III's l_20 = 0 puts that body's mass centre on the
    vertical axis, so its mass (the stray "m_13 = 0.020 kg") never moves and only its inertia about
    the axis, `base_inertia`, enters. The tip frame's generalised force: x_0 = tip position, its
    angular velocity w = J_w q' (dR/dt = skew(w) R of the last link's frame), Q = u + J_v^T f + J_w^T t.
    With q_0 = 0 every trajectory equals PlanarFinger's embedded in z = 0 (tests/test_bodies3d.py).

    States:     q [rad] joint angles (q_0 first if base_joint), qd [rad/s] joint velocities.
    Algebraic:  qdd [rad/s2].
    Connectors: tip (Frame3D at the hemisphere centre x_0, R = the last link's frame),
                sensor (JointSensor output: q, qd), torque (JointTorque input: u), size n + base_joint.
    Parameters: lengths [m], masses [kg] per planar link; inertias [kg.m2] principal moments about
                each link's mass centre, one triple (I_X, I_Y, I_Z) per link: X across the link in
                the chain plane, Y along the link, Z normal to the chain plane (the 2-D inertia);
                Table III's I_xx (about the link axis) is our I_Y. com [-] mass-centre fraction along
                each link (default 0.5), base [m] (x, y, z) of the first joint, g [m/s2];
                base_inertia [kg.m2] of the base-joint body about the vertical axis (must be 0 without
                base_joint).
    Structural: handedness (+1, or -1 to mirror the planar joints' sense), base_joint (true: q_0 exists).
    Attributes: geometry (kinematics3d.SpatialChainGeometry), masses, inertias (a triple per link), g,
                n (joints, n_q = links + base_joint), links (planar links).
    """

    type_name = "SpatialFinger"
    structural = ("handedness", "base_joint")      # they change the equations, not numbers in them

    def __init__(self, name, lengths, masses, inertias, base=(0.0, 0.0, 0.0), com=None, g=9.81,
                 handedness=1, base_joint=False, base_inertia=0.0):
        super().__init__(name)
        where = f"component '{name}' (SpatialFinger)"
        n = len(lengths) if isinstance(lengths, (list, tuple)) else 0
        if n < 1:
            raise ModelError(f"{where}: parameter 'lengths' must list one length per link, got {lengths!r}")
        if handedness not in (1, -1) or isinstance(handedness, bool):
            raise ModelError(f"{where}: parameter 'handedness' must be +1 or -1, got {handedness!r}")
        if not isinstance(base_joint, bool):
            raise ModelError(f"{where}: parameter 'base_joint' must be true or false, got {base_joint!r}")
        if not base_joint and base_inertia not in (0, 0.0, None):
            raise ModelError(f"{where}: parameter 'base_inertia' = {base_inertia!r} needs base_joint: true "
                             "(it is the inertia of the body the base joint turns)")
        triples = _triples(where, inertias, n)
        nq = n + int(base_joint)
        self.n, self.links = nq, n                  # joints (the ports' size), planar links
        # parameters
        l = self.parameter("lengths", lengths, "m", "link lengths", positive, n)
        m = self.parameter("masses", masses, "kg", "link masses", positive, n)
        I = self.parameter("inertias", triples, "kg.m2",
                           "principal inertias (I_X, I_Y, I_Z) of each link about its mass centre: X across "
                           "the link in the chain plane, Y along it, Z normal to the plane",
                           positive, 3 * n)
        c = self.parameter("com", [0.5] * n if com is None else com, "1",
                           "mass-centre position along each link, fraction of its length", finite, n)
        b = self.parameter("base", list(base) if isinstance(base, (list, tuple)) else base, "m",
                           "first joint centre (x, y, z)", finite, 3)
        gr = self.parameter("g", g, "m/s2", "gravity acceleration along +y", non_negative)
        Ib = self.parameter("base_inertia", 0.0 if base_inertia is None else base_inertia, "kg.m2",
                            "inertia of the base-joint body about the vertical axis (0 without base_joint)",
                            non_negative)
        self.geometry = kin.SpatialChainGeometry(l, c, b, handedness, base_joint)
        self.masses, self.g = m, gr
        self.inertias = [I[3 * j:3 * j + 3] for j in range(n)]
        for j in range(n):           # link j's triple
            check_principal_moments(where, "inertias", self.value("inertias")[3 * j:3 * j + 3], f" of link {j + 1}")
        # ports
        tip = self.port(Frame3D, "tip", description="tip hemisphere centre x_0, axes of the last link")
        sensor = self.port(JointSensorOutput, "sensor", size=nq)
        torque = self.port(JointTorqueInput, "torque", size=nq)
        # variables
        q = self.state("q", nq, "rad", "joint angles" + (" (q_0 about the vertical first)" if base_joint else ""))
        qd = self.state("qd", nq, "rad/s", "joint angular velocities")
        qdd = self.algebraic("qdd", nq, "rad/s2", "joint angular accelerations")
        self.der(q, qd)
        self.der(qd, qdd)
        # equations: Lagrange, d/dt dK/dqd - dK/dq + dP/dq = Q
        K = kin.kinetic_energy(self.geometry, m, self.inertias, q, qd)
        P = kin.gravity_potential(self.geometry, m, gr, q)
        if base_joint:
            # Turning about the vertical through the base changes no link's speed or height: K and P
            # do not depend on q_0. Evaluated at q_0 = 0 they are the same functions with 2.6x fewer
            # operations in Lagrange's equations (tests/test_bodies3d.py checks the identity).
            K = ca.substitute(K, q[0], 0) + 0.5 * Ib * qd[0] ** 2
            P = ca.substitute(P, q[0], 0)
        x0 = kin.tip_position(self.geometry, q)
        R = kin.tip_rotation(self.geometry, q)
        w = angular_velocity(R, q, qd)
        Q = torque.u + ca.jacobian(x0, q).T @ tip.f + ca.jacobian(w, qd).T @ tip.t
        self.equation(lagrange_lhs(K, P, q, qd, qdd) - Q, "Lagrange equations of the base joint and the links")
        v, a, dw = frame_motion3d(x0, w, q, qd, qdd)
        for var, expr in ((tip.r, x0), (tip.R, flat(R)), (tip.v, v), (tip.w, w), (tip.a, a), (tip.dw, dw),
                          (sensor.q, q), (sensor.qd, qd)):
            self.define(var, expr)
        store_energy(self, K, P, qd, torque.u)


def _triples(where, inertias, n):
    """[[I_X, I_Y, I_Z]] * n -> the flat list I_X1, I_Y1, I_Z1, I_X2, ... (clear error otherwise)."""
    ok = (isinstance(inertias, (list, tuple)) and len(inertias) == n
          and all(isinstance(t, (list, tuple)) and len(t) == 3 for t in inertias))
    if not ok:
        raise ModelError(f"{where}: parameter 'inertias' needs one triple [I_X, I_Y, I_Z] per link "
                         f"({n} link{'s' if n > 1 else ''}: X across the link, Y along it, Z normal to the "
                         f"chain plane), got {inertias!r}")
    return [v for t in inertias for v in t]
