"""BlindGraspController: the blind-grasp control law, eqs. (18)-(20).

It reads only the joint sensors and knows only the finger kinematics (link lengths, masses, mass
centres, bases, tip radii) and its gains: nothing about the object. The law is built once as the
CasADi function `law` (inputs y = joint signals, p = parameters, c = values captured at t = 0), and
that same function is used inside the monolithic DAE and generated into C for the FMU.
"""
from __future__ import annotations

import casadi as ca

from . import kinematics as kin
from .knowledge import GraspController
from .parameters import finite, non_negative, positive


class BlindGraspController(GraspController):
    """u_i = g_i(q_i) - c_i q_i' + (-1)^i f_d/(r_1+r_2) J_0i^T (x_01 - x_02)
             - M^ g/2 (dy_0i/dq_i)^T - r_i N^_i e_i                                          (18)
    M^   = M^(0) + g/(2 gamma_M) (y_01 + y_02 - y_01(0) - y_02(0))                            (19)
    N^_i = r_i/gamma_Ni e_i^T (q_i - q_i(0))                                                   (20)

    Connectors: sensor1, sensor2 (JointSensor inputs), torque1, torque2 (JointTorque outputs).
    Parameters: f_d [N], c [N.m.s/rad] per finger, gamma_M [-], gamma_N [-] per finger,
                M_hat0 [kg], g [m/s2]; q_i(0) are captured from the sensors at t = 0.
    Knowledge of the plant (eq. 18 needs the finger kinematics and the tip radii), bound by default:
                finger<i>.lengths [m], .masses [kg], .com [-], .base [m] (x, y) of the i-th of
                `fingers` (PlanarFinger); radii[i] [m] = r of the tip on finger i (GraspController).
    Observed:   M_hat [kg], N_hat1, N_hat2 [N], damping_power [W] = sum_i c_i |q_i'|^2.
    The law is one CasADi Function law(y, p, c), used in the DAE and exported to the FMU.
    """

    type_name = "BlindGraspController"
    law_equations = ("(18)-(20)", "18", "19-20")     # the law, its torques, its estimators

    def __init__(self, name, fingers, f_d, c, gamma_M, gamma_N, M_hat0=0.0, g=9.81, radii=None,
                 finger1=None, finger2=None):
        super().__init__(name)
        self._check_fingers(fingers, kin.ChainGeometry)
        fd = self.parameter("f_d", f_d, "N", "desired internal force", positive)
        cs = self.parameter("c", c, "N.m.s/rad", "joint damping gains c_i", non_negative, 2)
        gM = self.parameter("gamma_M", gamma_M, "1", "mass-estimator gain gamma_M", positive)
        gN = self.parameter("gamma_N", gamma_N, "1", "N-estimator gains gamma_Ni", positive, 2)
        M0 = self.parameter("M_hat0", M_hat0, "kg", "initial mass estimate M^(0)", finite)
        g = self.parameter("g", g, "m/s2", "gravity acceleration", non_negative)
        r = self._radii(radii)
        sensors, torques, q0s = self._fingers(      # q0s: q_i(0) of eqs. 19-20
            fingers, (finger1, finger2),
            lambda s, f: kin.ChainGeometry(s["lengths"], s["com"], s["base"], f.geometry.handedness))
        u, est = self._law(sensors, q0s, fd, cs, gM, gN, M0, g, r)
        self._install_law("blind_grasp_law", sensors, torques, q0s, u)
        self.observe("M_hat", est[0], "kg")
        self.observe("N_hat1", est[1], "N")
        self.observe("N_hat2", est[2], "N")
        qd = [s.qd for s in sensors]
        self.observe("damping_power", sum(cs[i] * ca.dot(qd[i], qd[i]) for i in range(2)), "W")

    def _law(self, sensors, q0s, fd, cs, gM, gN, M0, g, r):
        q = [s.q for s in sensors]
        qd = [s.qd for s in sensors]
        x0 = [kin.tip_position(self.geometries[i], q[i]) for i in range(2)]
        x0_init = [kin.tip_position(self.geometries[i], q0s[i]) for i in range(2)]
        M_hat = M0 + g / (2 * gM) * (x0[0][1] + x0[1][1] - x0_init[0][1] - x0_init[1][1])     # (19)
        N_hat = [r[i] / gN[i] * ca.sum1(q[i] - q0s[i]) for i in range(2)]                      # (20)
        kf = fd / (r[0] + r[1])
        u = []
        for i in range(2):
            sign = -1 if i == 0 else 1                                                         # (-1)^i
            J = ca.jacobian(x0[i], q[i])
            grav = ca.gradient(kin.gravity_potential(self.geometries[i], self.link_masses[i], g, q[i]), q[i])
            e = ca.DM.ones(q[i].shape[0])
            u.append(grav - cs[i] * qd[i] + sign * kf * J.T @ (x0[0] - x0[1])
                     - M_hat * g / 2 * J[1, :].T - r[i] * N_hat[i] * e)                          # (18)
        return ca.vertcat(*u), ca.vertcat(M_hat, *N_hat)
