"""The paper's analysis quantities (eqs. 21-22, 31, 42-50) as expressions of the flattened DAE.

They are for plots and tests, never inputs of the controller. Definitions follow
docs/derivation-2d.md, which derives them from the closed loop: each "Delta" is the deviation of a
contact force from the value at which finger, object and controller balance, so the closed loop reads
H z'' + ... = [A, D] Delta and every Delta vanishes at rest. With theta0 = 0 they reduce to eqs. 21-22.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from blindgrasp.components.errors import ModelError
from blindgrasp.components.frames import moment, r_X, r_Y
from blindgrasp.components.system import FlatSystem, System
from blindgrasp.components import kinematics as kin

E_Y = ca.DM([0, 1])   # gravity direction (y points down)
TIPS_2D = ("SoftTip", "RigidTip")                 # the 2-D tips: the same ports and observed names
TIP_TYPES = (*TIPS_2D, "SoftTip3D")               # every tip a run reports on (summary, judgement)


@dataclass(frozen=True)
class GraspRoles:
    """Which components play finger i, tip i, the object and the controller (i = 1 left, 2 right)."""

    fingers: tuple[str, str]
    tips: tuple[str, str]
    object: str
    controller: str

    @classmethod
    def infer(cls, system: System, controller="BlindGraspController", tip=TIPS_2D) -> "GraspRoles":
        """The roles from the connections: controller is the type name to look for, tip one or a
        tuple of tip type names."""
        tip = (tip,) if isinstance(tip, str) else tuple(tip)
        ctrl = [c for c in system.components.values() if c.type_name == controller]
        if len(ctrl) != 1:
            raise ModelError(f"grasp diagnostics need exactly one {controller}")
        fingers = tuple(ctrl[0].finger_names)
        peer = {}
        for a, b in system.connections:
            peer.setdefault(a.path, []).append(b)
            peer.setdefault(b.path, []).append(a)
        tips, objs = [], []
        for i, f in enumerate(fingers, start=1):
            on_tip = [p.component for p in peer.get(f"{f}.tip", [])
                      if system.components[p.component].type_name in tip]
            if len(on_tip) != 1:
                raise ModelError(f"grasp diagnostics: {f}.tip must connect to one {' or '.join(tip)}")
            surf = peer.get(f"{on_tip[0]}.frame_b", [])
            if len(surf) != 1 or surf[0].name != f"surface{i}":
                raise ModelError(f"grasp diagnostics: {on_tip[0]}.frame_b must connect to the object's surface{i}")
            tips.append(on_tip[0])
            objs.append(surf[0].component)
        if objs[0] != objs[1]:
            raise ModelError("grasp diagnostics: both tips must touch the same object")
        return cls(fingers, tuple(tips), objs[0], ctrl[0].name)


def _par(flat: FlatSystem, name):
    return flat.parameter(name)        # a bound controller parameter is the plant's symbol


def grasp_diagnostics(flat: FlatSystem, roles: GraspRoles) -> dict[str, ca.SX]:
    e = flat.expr
    o, c = roles.object, roles.controller
    vec = lambda name: ca.vertcat(e(f"{name}[1]"), e(f"{name}[2]"))
    th, th0 = e(f"{o}.theta"), _par(flat, f"{o}.theta0")
    M, g = _par(flat, f"{o}.M"), _par(flat, f"{o}.g")
    x = vec(f"{o}.x")
    fd = _par(flat, f"{c}.f_d")
    r = [_par(flat, f"{c}.radii[1]"), _par(flat, f"{c}.radii[2]")]
    kf = fd / (r[0] + r[1])
    x0 = [vec(f"{f}.tip.r") for f in roles.fingers]
    dvec = x0[0] - x0[1]
    cp = [vec(f"{t}.contact") for t in roles.tips]
    n = [-r_X(th - th0), r_X(th + th0)]          # outward normals (eq. 40)
    t = [r_Y(th - th0), r_Y(th + th0)]           # the paper's tangents r'_Yi (eq. 41)
    M_hat = e(f"{c}.M_hat")
    N_hat = [e(f"{c}.N_hat1"), e(f"{c}.N_hat2")]
    out = {"theta": th}
    for i in range(2):
        sign = -1 if i == 0 else 1                                   # (-1)^i
        f_i = e(f"{roles.tips[i]}.f")
        lam = ca.dot(vec(f"{roles.tips[i]}.force"), t[i])            # tangential force on finger along r'_Yi
        target = sign * kf * dvec - M * g / 2 * E_Y                  # what the controller balances
        df = f_i + ca.dot(target, n[i])                              # eq. 42
        dl = lam + ca.dot(target, t[i])                              # eq. 43, corrected
        N_i = ca.dot(target, t[i])                                   # eq. 45
        rho_over_r = 1 - e(f"{roles.tips[i]}.dx") / r[i]
        # sign of the rolling moment in finger i's joint-angle sense: +1 for the paper's handedness
        kappa = flat.components[roles.fingers[i]].geometry.handedness * (1 if i == 0 else -1)
        k = i + 1
        out[f"delta_f{k}"] = df
        out[f"delta_lambda{k}"] = dl
        out[f"delta_N{k}"] = N_hat[i] - kappa * rho_over_r * N_i     # eq. 44
        out[f"N{k}"] = N_i
        out[f"f{k}"] = f_i
        out[f"lambda{k}"] = lam
        out[f"friction_ratio{k}"] = ca.if_else(f_i > 0, ca.fabs(lam) / f_i, float("nan"))
    out["delta_M"] = M_hat - M
    # S': moment on the object of the balancing forces, sign of eq. 28 (I theta'' + ... + S = 0)
    out["S"] = -kf * moment(cp[1] - cp[0], dvec) + M * g / 2 * moment(cp[0] + cp[1] - 2 * x, E_Y)
    # Y'_i: tip-centre coordinate along face i (eq. 4 with r'_Yi); eq. 48 as printed only approximates it
    Yp = [ca.dot(x0[i] - x, t[i]) for i in range(2)]
    out["dY"] = Yp[0] - Yp[1]
    out["W"] = closed_loop_energy(flat, roles, x0, x, M, g, kf, M_hat, N_hat)
    out["E"] = flat.energy
    return out


TIP_LAMBDA = ("tangential force on the finger along the tangent t = r_Y(phi_b) of the surface the tip touches "
              "(its frame_b's Y axis), positive along t")


def lambda_conventions(tips, roles: GraspRoles | None) -> dict[str, str]:
    """The sign of tipK.lambda and of the paper's lambda_i (eqs. 7, 14-16: F_i = f_i n_i + lambda_i r'_Yi
    on finger i), for results.units.json. RigidObject2D's surface1 has t = -r'_Y1 (its frame turns
    by pi: X = n_1 = -r'_X1), surface2 t = +r'_Y2, so lambda1 = -tip1.lambda, lambda2 = +tip2.lambda."""
    out = {f"{tip}.lambda": TIP_LAMBDA for tip in tips}
    for i, tip in enumerate(roles.tips if roles else (), start=1):
        sign = "-" if i == 1 else "+"
        out[f"{tip}.lambda"] = (f"{TIP_LAMBDA}; on {roles.object}.surface{i} t = {sign}r'_Y{i}, so the paper's "
                                f"lambda_{i} (column lambda{i}) = {sign}{tip}.lambda")
        out[f"lambda{i}"] = (f"the paper's lambda_{i} (eqs. 7, 14-16): tangential force on finger {i} along "
                             f"r'_Y{i} = r_Y(theta {'-' if i == 1 else '+'} theta0) (eq. 41), F_{i} . r'_Y{i}; "
                             f"= {sign}{tip}.lambda")
    return out


def closed_loop_energy(flat, roles, x0, x, M, g, kf, M_hat, N_hat):
    """W of eq. 31, corrected (docs/derivation-2d.md): dW/dt = -sum c_i |q_i'|^2 + xi_i dx_i'^2.

    W = E - P_fingers^ctrl + f_d/(2(r1+r2)) |x01 - x02|^2 + gamma_M/2 dM^2 + sum gamma_Ni/2 N^_i^2
        + Mg/2 (y01 + y02), with E the plant energy (kinetic, gravity incl. -Mgy, tip deformation)
    and P_fingers^ctrl the finger gravity potential that the controller's g_i(q_i) compensates."""
    c = roles.controller
    ctrl = flat.components[c]
    gc = _par(flat, f"{c}.g")
    P_ctrl = 0
    for i, f in enumerate(roles.fingers):
        q = ca.vertcat(*[flat.expr(f"{f}.q[{k + 1}]") for k in range(flat.components[f].n)])
        P_ctrl += kin.gravity_potential(ctrl.geometries[i], ctrl.link_masses[i], gc, q)
    P_ctrl = flat.bind(P_ctrl)         # the controller's finger model, in the DAE's symbols
    return flat.energy - P_ctrl + controller_storage(flat, c, x0, M, g, kf, M_hat - M, N_hat)


def controller_storage(flat, c, x0, M, g, kf, dM, N_hat, N0=None):
    """The law's share of W (2-D eq. 31, 3-D eq. 30): the virtual spring k_f/2 |x01 - x02|^2, the
    estimators' gamma_M/2 dM^2 + sum gamma_Ni/2 N^_i^2 (+ gamma_N0/2 N^_0^2 with a base joint's N0),
    and Mg/2 (y01 + y02), the work of the law's load share."""
    gN = [_par(flat, f"{c}.gamma_N[{i + 1}]") for i in range(2)]
    out = (kf / 2 * ca.sumsqr(x0[0] - x0[1]) + _par(flat, f"{c}.gamma_M") / 2 * dM ** 2
           + sum(gN[i] / 2 * N_hat[i] ** 2 for i in range(2)))
    if N0 is not None:
        out += _par(flat, f"{c}.gamma_N0") / 2 * N0 ** 2
    return out + M * g / 2 * (x0[0][1] + x0[1][1])
