"""BlindGraspController3D: the blind-grasp law of the 3-D pinch (Sec. VI), eqs. (52)-(56).

The same law as in 2-D (components/controller.py), for two SpatialFingers: a planar finger
(e_1 = (1, 1), e_01 = (0, 0)) and a finger whose base joint q_20 turns its plane about the vertical
(e_2 = (0, 1, 1), e_02 = (1, 0, 0)). The base joint gets its own damping c_q20 and the estimator N^_0
of the moment about the vertical. It still reads only the joint sensors and knows only the finger
kinematics and the tip radii (components/knowledge.py).

Why it works (eq. 30 in 3-D): with qd = 0 the law is u_i = -dV/dq_i of one scalar potential
    V(q) = f_d/(2(r_1+r_2)) |x_01 - x_02|^2 + gamma_M/2 M^^2 + sum_i gamma_Ni/2 N^_i^2
           + gamma_N0/2 N^_0^2  [- P(q) with gravity compensation]
(M^, N^_i, N^_0 are functions of q by eqs. 53, 54, 56), so q'^T u = -dV/dt - q'^T C q': the
controller adds no energy to the closed loop beyond the potential it stores.
"""
from __future__ import annotations

import casadi as ca

from . import kinematics3d as kin
from .errors import ModelError
from .knowledge import GraspController
from .parameters import finite, non_negative, positive


class BlindGraspController3D(GraspController):
    """u_i = -C_i q_i' + (-1)^i f_d/(r_1+r_2) J_i^T (x_01 - x_02) - M^ g/2 (dy_0i/dq_i)^T
             - r_i N^_i e_i - r_b N^_0 e_0i  [+ g_i(q_i) with gravity_compensation]            (52)
    M^   = M^(0) + g/(2 gamma_M) sum_i (y_0i - y_0i(0))                                       (53)
    N^_i = N^_i(0) + r_i/gamma_Ni e_i^T (q_i - q_i(0))                                         (54)
    N^_0 = N^_0(0) + r_b/gamma_N0 (q_b0 - q_b0(0))                                             (56)

    J_i = dx_0i/dq_i (3 x n_i), x_0i the tip centre by components/kinematics3d (the code path of
    SpatialFinger). e_i is 1 on a finger's planar joints and 0 on its base joint, e_0i is 1 on the
    base joint only (from each finger's base_joint flag: e_1 = (1, 1), e_2 = (0, 1, 1), e_01 = (0, 0),
    e_02 = (1, 0, 0) for the paper's fingers); C_i = diag(c_i on the planar joints, c_q20 on the base
    joint). b is the finger with the base joint (finger 2 in the paper, r_b = r_2); at most one finger
    may have one. Eq. (56) is integrated from t = 0 like (53)-(54): N^_0 = N^_0(0) at t = 0 whatever
    q_20(0) is (the printed q_20(t) is the same when q_20(0) = 0, as in the paper's runs).
    With gravity_compensation, g_i(q_i) = dP_i/dq_i of the controller's model of the fingers is added
    as in eq. (18); eq. (52) as printed has none (the default).

    Connectors: sensor1, sensor2 (JointSensor inputs), torque1, torque2 (JointTorque outputs), one
                entry per joint of the finger (the base joint first).
    Parameters: f_d [N], c [N.m.s/rad] per finger (planar joints), c_q20 [N.m.s/rad] (base joint),
                gamma_M [-], gamma_N [-] per finger, gamma_N0 [-], M_hat0 [kg] = M^(0),
                N_hat0 [N] = (N^_1(0), N^_2(0), N^_0(0)), g [m/s2]; gravity_compensation (bool,
                structural); q_i(0) are captured from the sensors at t = 0.
    Knowledge of the plant, bound by default (GraspController): finger<i>.lengths [m],
                .masses [kg], .com [-] per planar link and .base [m] (x, y, z) of the i-th of
                `fingers` (SpatialFinger); radii[i] [m] = r of the tip on finger i's tip frame.
                Each finger's handedness and base_joint are structural: taken from the finger.
    Observed:   M_hat [kg], N_hat1, N_hat2, N_hat0 [N], damping_power [W] = sum_i q_i'^T C_i q_i'.
    The law is one CasADi Function law(y, p, c): y = (q_1, q_1', q_2, q_2'), p = every parameter
    above in parameter_list() order, c = (q_1(0), q_2(0)); used in the DAE and exported to the FMU.
    """

    type_name = "BlindGraspController3D"
    law_equations = ("(52)-(56)", "52", "53-56")     # the law, its torques, its estimators
    finger_type = "SpatialFinger"
    base_size = 3
    structural = ("gravity_compensation",)     # a switch: it changes the law's expression

    def __init__(self, name, fingers, f_d, c, c_q20, gamma_M, gamma_N, gamma_N0, M_hat0=0.0,
                 N_hat0=0.0, g=9.81, radii=None, gravity_compensation=False, finger1=None, finger2=None):
        super().__init__(name)
        where = f"component '{name}' (BlindGraspController3D)"
        self._check_fingers(fingers, kin.SpatialChainGeometry)
        if not isinstance(gravity_compensation, bool):
            raise ModelError(f"{where}: 'gravity_compensation' must be true or false, got "
                             f"{gravity_compensation!r}")
        based = [f.name for f in fingers if f.geometry.base_joint]
        if len(based) > 1:
            raise ModelError(f"{where}: fingers {' and '.join(based)} both have a base joint; the law "
                             "(eq. 52) has one base-joint estimator N^_0, so at most one finger may have one")
        self.gravity_compensation = gravity_compensation
        fd = self.parameter("f_d", f_d, "N", "desired internal force", positive)
        cs = self.parameter("c", c, "N.m.s/rad", "joint damping gains c_i (planar joints)", non_negative, 2)
        cb = self.parameter("c_q20", c_q20, "N.m.s/rad", "damping gain of the base joint q_20",
                            non_negative)
        gM = self.parameter("gamma_M", gamma_M, "1", "mass-estimator gain gamma_M", positive)
        gN = self.parameter("gamma_N", gamma_N, "1", "N-estimator gains gamma_Ni", positive, 2)
        gN0 = self.parameter("gamma_N0", gamma_N0, "1", "base-joint estimator gain gamma_N0", positive)
        M0 = self.parameter("M_hat0", M_hat0, "kg", "initial mass estimate M^(0)", finite)
        N0 = self.parameter("N_hat0", N_hat0, "N",
                            "initial estimates N^_1(0), N^_2(0), N^_0(0)", finite, 3)
        g = self.parameter("g", g, "m/s2", "gravity acceleration", non_negative)
        r = self._radii(radii)
        sensors, torques, q0s = self._fingers(      # q0s: q_i(0) of eqs. 53-56
            fingers, (finger1, finger2),
            lambda s, f: kin.SpatialChainGeometry(s["lengths"], s["com"], s["base"], f.geometry.handedness,
                                                  f.geometry.base_joint))
        u, est, damping = self._law(sensors, q0s, fd, cs, cb, gM, gN, gN0, M0, N0, g, r)
        self._install_law("blind_grasp_law_3d", sensors, torques, q0s, u)
        for k, name_ in enumerate(("M_hat", "N_hat1", "N_hat2", "N_hat0")):
            self.observe(name_, est[k], "kg" if k == 0 else "N")
        self.observe("damping_power", damping, "W")

    def _law(self, sensors, q0s, fd, cs, cb, gM, gN, gN0, M0, N0, g, r):
        q = [s.q for s in sensors]
        qd = [s.qd for s in sensors]
        base = [geom.base_joint for geom in self.geometries]
        # e_i: 1 on the planar joints; e_0i: 1 on the base joint (the base joint comes first in q_i)
        e = [ca.DM([0.0] * b + [1.0] * (qi.shape[0] - b)) for b, qi in zip(base, q)]
        e0 = [ca.DM([1.0] * b + [0.0] * (qi.shape[0] - b)) for b, qi in zip(base, q)]
        x0 = [kin.tip_position(self.geometries[i], q[i]) for i in range(2)]
        y0_init = [kin.tip_position(self.geometries[i], q0s[i])[1] for i in range(2)]
        M_hat = M0 + g / (2 * gM) * (x0[0][1] + x0[1][1] - y0_init[0] - y0_init[1])                 # (53)
        N_hat = [N0[i] + r[i] / gN[i] * ca.dot(e[i], q[i] - q0s[i]) for i in range(2)]              # (54)
        b = base.index(True) if True in base else None
        N_hat0 = N0[2] + (r[b] / gN0 * ca.dot(e0[b], q[b] - q0s[b]) if b is not None else 0)      # (56)
        kf = fd / (r[0] + r[1])
        u, damping = [], 0
        for i in range(2):
            sign = -1 if i == 0 else 1                                                              # (-1)^i
            J = ca.jacobian(x0[i], q[i])
            C = cs[i] * e[i] + cb * e0[i]                # diagonal of C_i
            ui = (-C * qd[i] + sign * kf * J.T @ (x0[0] - x0[1]) - M_hat * g / 2 * J[1, :].T
                  - r[i] * N_hat[i] * e[i])                                                          # (52)
            if i == b:
                ui = ui - r[b] * N_hat0 * e0[i]
            if self.gravity_compensation:                # g_i(q_i) = dP_i/dq_i, as in eq. (18)
                P = kin.gravity_potential(self.geometries[i], self.link_masses[i], g, q[i])
                ui = ui + ca.gradient(P, q[i])
            u.append(ui)
            damping = damping + ca.dot(C * qd[i], qd[i])
        return ca.vertcat(*u), ca.vertcat(M_hat, *N_hat, N_hat0), damping
