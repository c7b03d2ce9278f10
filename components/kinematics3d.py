"""Kinematics of a spatial finger: an optional base joint about the vertical axis, then a planar chain.

Shared by SpatialFinger (the plant) and the 3-D controller (which knows the finger kinematics,
eq. 52), so that both use one code path, as components/kinematics.py does in 2-D.

Joint coordinates: q = (q_0, q_1, ..., q_n) with the base joint q_0 (the paper's q_20, e_02 =
(1, 0, 0)) when `base_joint` is set, else q = (q_1, ..., q_n) (the planar left finger, e_1 = (1, 1)).
The planar links turn about the chain plane's normal: link j has the frame
    R_j = rot_y(q_0) R(phi_j),   phi_j = handedness * (q_1 + ... + q_j)   (R(phi) of frames3d)
and points along its Y axis R_j e_y (q = 0 hangs straight down, as in 2-D). With q_0 = 0 every
point, velocity and energy equals the 2-D chain's (components/kinematics.py) embedded in z = 0.
Link inertias are principal moments about the link frame's axes: X (across the link, in the chain
plane), Y (along the link), Z (normal to the chain plane: the 2-D inertia).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .frames3d import angular_velocity, planar, rot_y

Y_DOWN = 1   # index of y (pointing down, along gravity) in a position: potential = -g m y


@dataclass
class SpatialChainGeometry:
    """Symbols (or numbers) describing a spatial chain; lengths/com have one entry per planar link."""

    lengths: ca.SX        # (n,)
    com: ca.SX            # (n,) mass-centre position along each link, fraction of its length
    base: ca.SX           # (3,) first joint centre
    handedness: int = 1
    base_joint: bool = False

    def planar_joints(self, q):
        """(q_0 or 0, the planar joint angles)."""
        return (q[0], q[1:]) if self.base_joint else (ca.SX(0), q)


def link_frames(geom: SpatialChainGeometry, q):
    """[(R_j, joint position p_j, mass-centre position c_j)] for each planar link, and the tip x_0."""
    q0, qp = geom.planar_joints(q)
    Rb = rot_y(q0)
    p, phi, out = geom.base, 0, []
    for j in range(qp.shape[0]):
        phi = phi + geom.handedness * qp[j]
        R = Rb @ planar(phi)
        d = R[:, 1]
        out.append((R, p, p + geom.com[j] * geom.lengths[j] * d))
        p = p + geom.lengths[j] * d
    return out, p


def tip_position(geom, q):
    """x_0: the tip hemisphere's centre."""
    return link_frames(geom, q)[1]


def tip_rotation(geom, q):
    """The last link's frame (the tip frame's orientation)."""
    return link_frames(geom, q)[0][-1][0]


def gravity_potential(geom, masses, g, q):
    """P(q) of the planar links under gravity along +y (y points down)."""
    frames, _ = link_frames(geom, q)
    return -g * sum(masses[j] * frames[j][2][Y_DOWN] for j in range(len(frames)))


def kinetic_energy(geom, masses, inertias, q, qd):
    """K = 1/2 sum m_j |c_j'|^2 + w_j^T R_j diag(I_j) R_j^T w_j; inertias[j] = (I_X, I_Y, I_Z)."""
    frames, _ = link_frames(geom, q)
    K = 0
    for j, (R, _, c) in enumerate(frames):
        v = ca.jtimes(c, q, qd)
        w = R.T @ angular_velocity(R, q, qd)          # in link axes
        I = inertias[j]
        K += 0.5 * masses[j] * ca.dot(v, v) + 0.5 * (I[0] * w[0] ** 2 + I[1] * w[1] ** 2 + I[2] * w[2] ** 2)
    return K
