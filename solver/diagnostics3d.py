"""The 3-D grasp's analysis quantities (Sec. VI, eqs. 51-56) as expressions of the flattened DAE.

For plots, result tables and tests, never inputs of the controller. docs/derivation-3d.md derives
them: each Delta is the deviation of a contact force (or of an estimator) from the value at which
finger, object and controller balance, so the closed loop reads
    H q'' + (H'/2 + S + C) q' = J_0^T dF - (dM g/2) J_0^T e_y - rho J_w^T (n x dLambda) - r dN e - r_2 dN_0 e_0
    M x'' = -sum dF_i,      d/dt(I w) = -sum (c_i - x) x dF_i + S
with dF_i = df_i n_i + dlambda_Yi t_Y + dlambda_Zi t_Z (and the tips' spin couples m_ni n_i, which
vanish at rest). In planar motion (q_20 = 0, object in
z = 0) every quantity equals its 2-D namesake of solver/diagnostics.py (delta_lambdaY_i =
delta_lambda_i, S_Z = S, theta = theta, dY = dY), and at rest the object's force balance pairs
them as eq. (51) says: delta_f1 = delta_f2, delta_lambdaY1 = -delta_lambdaY2, delta_lambdaZ1 =
-delta_lambdaZ2 (the columns pair_f, pair_lambdaY, pair_lambdaZ vanish).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from blindgrasp.components import kinematics3d as kin3
from blindgrasp.components.errors import ModelError
from blindgrasp.components.frames3d import E_Y, E_Z, rot_y, unflat
from blindgrasp.components.system import FlatSystem, System

from .diagnostics import GraspRoles, controller_storage

CONTROLLER, FINGER, TIP, OBJECT = "BlindGraspController3D", "SpatialFinger", "SoftTip3D", "RigidObject3D"

# The Fig. 6/7 panels (face3d plots them): (title, [columns], unit). eq. (51)'s pairs share a panel.
PANELS_3D = [
    ("(a) normal forces f_i", ["f1", "f2"], "N"),
    ("(b) tangential forces lambda_Yi", ["lambdaY1", "lambdaY2"], "N"),
    ("(c) tangential forces lambda_Zi", ["lambdaZ1", "lambdaZ2"], "N"),
    ("(d) Delta f_i", ["delta_f1", "delta_f2"], "N"),
    ("(e) Delta lambda_Yi", ["delta_lambdaY1", "delta_lambdaY2"], "N"),
    ("(f) Delta lambda_Zi", ["delta_lambdaZ1", "delta_lambdaZ2"], "N"),
    ("(g) Delta M", ["delta_M"], "kg"),
    ("(h) Delta N_i, Delta N_0", ["delta_N1", "delta_N2", "delta_N0"], "N"),
    ("(i) S_Y, S_Z", ["S_Y", "S_Z"], "N.m"),
    ("(j) object orientation", ["theta", "psi", "phi"], "rad"),
    ("(k) object position", ["x_obj", "y_obj", "z_obj"], "m"),
    ("(l) energy W (eq. 30)", ["W"], "J"),
]

UNITS_3D = {
    **{f"{k}{i}": "N" for k in ("f", "lambdaY", "lambdaZ", "delta_f", "delta_lambdaY", "delta_lambdaZ",
                                "delta_N", "N_Y", "N_Z") for i in (1, 2)},
    "delta_N0": "N", "delta_M": "kg", "pair_f": "N", "pair_lambdaY": "N", "pair_lambdaZ": "N",
    "S_X": "N.m", "S_Y": "N.m", "S_Z": "N.m", "theta": "rad", "psi": "rad", "phi": "rad",
    "x_obj": "m", "y_obj": "m", "z_obj": "m", "dY": "m", "dZ": "m",
    "friction_ratio1": "1", "friction_ratio2": "1", "W": "J", "E": "J",
}


def has_3d_diagnostics(columns) -> bool:
    """A result's columns hold the 3-D grasp's (grasp_diagnostics_3d), not the 2-D ones."""
    return "S_Z" in columns


@dataclass(frozen=True)
class GraspRoles3D(GraspRoles):
    """Fingers, tips, object and controller of a 3-D grasp (i = 1 left, planar; 2 right, spatial)."""

    @classmethod
    def infer(cls, system: System) -> "GraspRoles3D":
        r = GraspRoles.infer(system, controller=CONTROLLER, tip=TIP)
        kinds = {system.components[f].type_name for f in r.fingers} | {system.components[r.object].type_name}
        if kinds != {FINGER, OBJECT}:
            raise ModelError(f"3-D grasp diagnostics: {CONTROLLER} needs {FINGER} fingers touching one "
                             f"{OBJECT}; got {', '.join(sorted(kinds))}")
        return cls(r.fingers, r.tips, r.object, r.controller)


def object_angles(R):
    """(theta, psi, phi) with R = rot_y(psi) planar(theta) rot_x(phi): yaw psi about the vertical
    y, then the 2-D angle theta (about z, in the 2-D sense), then roll phi about the face normal X.
    In planar motion psi = phi = 0 and theta is the 2-D theta."""
    theta = ca.asin(-R[1, 0])
    psi = ca.atan2(-R[2, 0], R[0, 0])
    phi = ca.atan2(-R[1, 2], R[1, 1])
    return theta, psi, phi


def _vec(e, name, n):
    return ca.vertcat(*[e(f"{name}[{k + 1}]") for k in range(n)])


def grasp_diagnostics_3d(flat: FlatSystem, roles: GraspRoles3D) -> dict[str, ca.SX]:
    """The columns of a 3-D grasp (module docstring; names in UNITS_3D)."""
    e, par = flat.expr, flat.parameter
    o, c = roles.object, roles.controller
    R = unflat(_vec(e, f"{o}.R", 9))
    x = _vec(e, f"{o}.x", 3)
    M, g = par(f"{o}.M"), par(f"{o}.g")
    r = [par(f"{c}.radii[1]"), par(f"{c}.radii[2]")]
    kf = par(f"{c}.f_d") / (r[0] + r[1])
    x0 = [_vec(e, f"{f}.tip.r", 3) for f in roles.fingers]
    d = x0[0] - x0[1]
    tY, tZ = R[:, 1], R[:, 2]                    # the paper's tangents: the plate's Y and Z axes
    n = [-R[:, 0], R[:, 0]]                      # outward normals of faces 1, 2
    N_hat = [e(f"{c}.N_hat1"), e(f"{c}.N_hat2")]
    out = {}
    moment = ca.SX.zeros(3)
    for i in range(2):
        k, tip, finger = i + 1, roles.tips[i], flat.components[roles.fingers[i]]
        B = (-1) ** k * kf * d - M * g / 2 * E_Y             # the force the law balances at tip i
        F = _vec(e, f"{tip}.force", 3)                       # contact force on the finger
        f_i = e(f"{tip}.f")
        lamY, lamZ = ca.dot(F, tY), ca.dot(F, tZ)
        rho = r[i] - e(f"{tip}.dx")
        # the chain plane's normal: the rolling moment of B about the tip centre, seen by the planar joints
        geom = finger.geometry
        q = _vec(e, f"{finger.name}.q", finger.n)
        nu = rot_y(geom.planar_joints(q)[0]) @ E_Z
        nxB = ca.cross(n[i], B)
        out[f"f{k}"], out[f"lambdaY{k}"], out[f"lambdaZ{k}"] = f_i, lamY, lamZ
        out[f"delta_f{k}"] = f_i + ca.dot(B, n[i])
        out[f"delta_lambdaY{k}"] = lamY + ca.dot(B, tY)
        out[f"delta_lambdaZ{k}"] = lamZ + ca.dot(B, tZ)
        out[f"N_Y{k}"], out[f"N_Z{k}"] = ca.dot(B, tY), ca.dot(B, tZ)
        out[f"delta_N{k}"] = N_hat[i] + geom.handedness * rho / r[i] * ca.dot(nu, nxB)
        if geom.base_joint:
            out["delta_N0"] = e(f"{c}.N_hat0") - rho / r[i] * ca.dot(E_Y, nxB)
        out[f"friction_ratio{k}"] = ca.if_else(f_i > 0, ca.sqrt(lamY ** 2 + lamZ ** 2) / f_i, float("nan"))
        moment += ca.cross(_vec(e, f"{tip}.contact", 3) - x, B)
    out.setdefault("delta_N0", ca.SX(0))
    out["delta_M"] = e(f"{c}.M_hat") - M
    out["pair_f"] = out["delta_f1"] - out["delta_f2"]
    out["pair_lambdaY"] = out["delta_lambdaY1"] + out["delta_lambdaY2"]
    out["pair_lambdaZ"] = out["delta_lambdaZ1"] + out["delta_lambdaZ2"]
    S = R.T @ moment                                         # in the plate's axes; S_Z = the 2-D S
    out["S_X"], out["S_Y"], out["S_Z"] = S[0], S[1], S[2]
    out["theta"], out["psi"], out["phi"] = object_angles(R)
    out["x_obj"], out["y_obj"], out["z_obj"] = x[0], x[1], x[2]
    out["dY"] = ca.dot(x0[0] - x0[1], tY)                  # Y_1 - Y_2 (eq. 4), and its depth analogue
    out["dZ"] = ca.dot(x0[0] - x0[1], tZ)
    out["W"] = closed_loop_energy_3d(flat, roles, x0, M, g, kf, out["delta_M"], N_hat)
    out["E"] = flat.energy
    return out


def closed_loop_energy_3d(flat, roles, x0, M, g, kf, dM, N_hat):
    """W of eq. (30) in 3-D (docs/derivation-3d.md): dW/dt = -sum q'^T C q' - sum xi dx'^2 <= 0.

    W = E - P_ctrl + k_f/2 |x01 - x02|^2 + gamma_M/2 dM^2 + sum gamma_Ni/2 N^_i^2 + gamma_N0/2 N^_0^2
        + Mg/2 (y01 + y02), with E the plant's energy (kinetic, gravity incl. -Mgy, tips) and
    P_ctrl the finger gravity potential the law compensates (0 without gravity_compensation: then
    the fingers' own potential stays in W). Holds for any controller knowledge: P_ctrl is the law's."""
    c = roles.controller
    ctrl = flat.components[c]
    par = flat.parameter
    P_ctrl = ca.SX(0)
    if ctrl.gravity_compensation:
        gc = par(f"{c}.g")
        for i, f in enumerate(roles.fingers):
            q = _vec(flat.expr, f"{f}.q", flat.components[f].n)
            P_ctrl += kin3.gravity_potential(ctrl.geometries[i], ctrl.link_masses[i], gc, q)
        P_ctrl = flat.bind(P_ctrl)     # the controller's finger model, in the DAE's symbols
    return flat.energy - P_ctrl + controller_storage(flat, c, x0, M, g, kf, dM, N_hat, flat.expr(f"{c}.N_hat0"))
