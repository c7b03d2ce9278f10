"""PlanarFinger: a serial chain of n rigid links in the vertical plane, ending in a tip hemisphere."""
from __future__ import annotations

import casadi as ca

from . import kinematics as kin
from .component import Component
from .errors import ModelError
from .parameters import finite, non_negative, positive
from .ports import Frame2D, JointSensorOutput, JointTorqueInput


def joint_rate(expr, q, qd, qdd):
    """d/dt of an expression of q and q' (a velocity J q' -> the acceleration J q'' + J' q')."""
    return ca.jtimes(expr, q, qd) + ca.jtimes(expr, qd, qdd)


def frame_motion(r, phi, q, qd, qdd):
    """Velocity and acceleration of a pose that is a function of q: v = J q', a = J q'' + J' q'."""
    v, w = ca.jtimes(r, q, qd), ca.jtimes(phi, q, qd)
    return v, w, joint_rate(v, q, qd, qdd), joint_rate(w, q, qd, qdd)


def lagrange_lhs(K, P, q, qd, qdd):
    """d/dt dK/dqd - dK/dq + dP/dq = H(q) qdd + (dp/dq) qd - dK/dq + dP/dq, p = dK/dqd (eq. 14)."""
    p_mom = ca.gradient(K, qd)
    return ca.jacobian(p_mom, qd) @ qdd + ca.jtimes(p_mom, q, qd) - ca.gradient(K, q) + ca.gradient(P, q)


def store_energy(finger, K, P, qd, u):
    """A finger's stored energy K + P, its input power qd . u (the passivity check), K and P observed."""
    finger.energy = K + P
    finger.power_in = ca.dot(qd, u)
    finger.observe("K", K, "J")
    finger.observe("P", P, "J")


class PlanarFinger(Component):
    """Serial planar finger; Lagrange's equations H(q) q'' + (1/2 H' + S) q' + g(q) = u + J_0^T f + e_phi t.

    States:     q [rad] joint angles, qd [rad/s] joint velocities.
    Algebraic:  qdd [rad/s2].
    Connectors: tip (Frame2D at the hemisphere centre x_0i, angle = handedness * sum(q)),
                sensor (JointSensor output: q, qd), torque (JointTorque input: u).
    Parameters: lengths [m], masses [kg], inertias [kg.m2] about each link's mass centre,
                com [-] mass-centre fraction along each link (default 0.5), base [m] (x, y),
                g [m/s2]; handedness (+1, or -1 to mirror the joint sense, structural).
    """

    type_name = "PlanarFinger"

    def __init__(self, name, lengths, masses, inertias, base=(0.0, 0.0), com=None, g=9.81,
                 handedness=1):
        super().__init__(name)
        n = len(lengths) if isinstance(lengths, (list, tuple)) else 0
        if n < 1:
            raise ModelError(f"component '{name}' (PlanarFinger): parameter 'lengths' must list "
                             f"one length per link, got {lengths!r}")
        if handedness not in (1, -1):
            raise ModelError(f"component '{name}' (PlanarFinger): parameter 'handedness' must be "
                             f"+1 or -1, got {handedness!r}")
        self.n = n
        # parameters
        l = self.parameter("lengths", lengths, "m", "link lengths", positive, n)
        m = self.parameter("masses", masses, "kg", "link masses", positive, n)
        I = self.parameter("inertias", inertias, "kg.m2", "link inertias about their mass centres",
                           positive, n)
        c = self.parameter("com", [0.5] * n if com is None else com, "1",
                           "mass-centre position along each link, fraction of its length", finite, n)
        b = self.parameter("base", list(base), "m", "first joint centre (x, y)", finite, 2)
        gr = self.parameter("g", g, "m/s2", "gravity acceleration along +y", non_negative)
        self.geometry = kin.ChainGeometry(l, c, b, handedness)
        self.masses, self.inertias, self.g = m, I, gr
        # ports
        tip = self.port(Frame2D, "tip", description="tip hemisphere centre x_0")
        sensor = self.port(JointSensorOutput, "sensor", size=n)
        torque = self.port(JointTorqueInput, "torque", size=n)
        # variables
        q = self.state("q", n, "rad", "joint angles")
        qd = self.state("qd", n, "rad/s", "joint angular velocities")
        qdd = self.algebraic("qdd", n, "rad/s2", "joint angular accelerations")
        self.der(q, qd)
        self.der(qd, qdd)
        # equations: Lagrange, d/dt dK/dqd - dK/dq + dP/dq = Q
        K = kin.kinetic_energy(self.geometry, m, I, q, qd)
        P = kin.gravity_potential(self.geometry, m, gr, q)
        x0 = kin.tip_position(self.geometry, q)
        phi = kin.tip_angle(self.geometry, q)
        Q = torque.u + ca.jacobian(x0, q).T @ tip.f + ca.jacobian(phi, q).T @ tip.t
        self.equation(lagrange_lhs(K, P, q, qd, qdd) - Q, "Lagrange equations of the links (eq. 14)")
        v, w, a, dw = frame_motion(x0, phi, q, qd, qdd)
        for var, expr in ((tip.r, x0), (tip.phi, phi), (tip.v, v), (tip.w, w), (tip.a, a), (tip.dw, dw),
                          (sensor.q, q), (sensor.qd, qd)):
            self.define(var, expr)
        store_energy(self, K, P, qd, torque.u)
