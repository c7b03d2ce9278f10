"""Spatial frame algebra, the 2-D convention extended (x right, y down, gravity along +y, z = x cross y).

The 2-D model lives in the plane z = 0: a planar angle phi is the rotation
    R(phi) = [r_X(phi), r_Y(phi), e_z] = Rz(-phi)
(columns are the frame's axes in the base frame), so every 2-D quantity embeds unchanged: a point
(x, y) is (x, y, 0), a planar angular rate phi' is the angular velocity (0, 0, -phi'), a planar
moment m (in the sense of phi) is the moment (0, 0, -m).

Orientations are rotation matrices R (body axes as columns, body -> base). Angular velocity w and
moments are base-frame vectors: dR/dt = skew(w) R.
"""
import casadi as ca

E_X = ca.DM([1, 0, 0])
E_Y = ca.DM([0, 1, 0])          # gravity direction (down)
E_Z = ca.DM([0, 0, 1])


def skew(a):
    """skew(a) b = a x b."""
    return ca.vertcat(ca.horzcat(0, -a[2], a[1]), ca.horzcat(a[2], 0, -a[0]), ca.horzcat(-a[1], a[0], 0))


def unskew(S):
    """a with skew(a) = S (the antisymmetric part of S)."""
    return 0.5 * ca.vertcat(S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1])


def rot_z(angle):
    """Rotation by `angle` about +z (x towards y)."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def rot_y(angle):
    """Rotation by `angle` about +y, the vertical (z towards x): the spatial finger's base joint q_20."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def planar(phi):
    """R(phi) = [r_X(phi), r_Y(phi), e_z]: the 2-D frame at angle phi, embedded."""
    return rot_z(-phi)


def flat(R):
    """The 9 entries of R, column by column (axis X, then Y, then Z): a Frame3D port's R."""
    return ca.vertcat(R[:, 0], R[:, 1], R[:, 2])


def unflat(r9):
    """The 3x3 matrix from its 9 entries column by column (inverse of flat)."""
    return ca.horzcat(r9[0:3], r9[3:6], r9[6:9])


def angular_velocity(R, q, qd):
    """w with dR/dt = skew(w) R, for R a function of q (dR/dt = sum dR/dq_k q'_k)."""
    Rd = ca.reshape(ca.jtimes(ca.reshape(R, 9, 1), q, qd), 3, 3)
    return unskew(Rd @ R.T)
