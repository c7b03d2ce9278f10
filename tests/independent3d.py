"""An independent model of the 3-D blind grasp (Sec. VI, issue 8), to check blindgrasp's from outside.

Written from the paper and the physics; it imports nothing from blindgrasp and reads its parameters
and initial state from the scenario file itself (tests/independent3d_scenario.py). It shares only
the conventions (x right, y down, z = x cross y; a joint angle 0 hangs the link down; finger 2
mirrors the planar joints, handedness -1; link frames R_j = rot_y(q_0) rot_z(-phi_j)) and the
modelling choices of scenarios/paper_3d.yaml.
Where blindgrasp's model could be wrong in a way a rewrite would notice, this one goes another way:

  blindgrasp (components/)                      here
  Lagrange from K(q, q') and P(q) (AD)          Newton-Euler per link projected on the joints (Kane):
                                                geometric Jacobians (axis x lever), recursive bias
                                                accelerations (J' q'), link inertias R I R^T
  one DAE of ports, flows and alias equations   one hand-assembled saddle-point system per RHS
  (IDAS, index 1)                               [H -G^T; G 0] [nu'; lambda] = [Q; -G' nu - alpha G nu]
                                                (ODE form, CasADi's CVODES, BDF; G' nu is the rate
                                                of this model's own G nu along the motion, by AD)
  contact forces through Frame3D flows          tangential forces as G^T lambda (the rolling rows' own
                                                transpose, virtual work), normal force and spin moment
                                                as generalised forces of the contact point
  plate orientation: unit quaternion            the rotation matrix itself, R' = skew(w) R (9 states;
                                                its drift from SO(3) is measured, not corrected)
  estimators (53), (54), (56) in closed form    integrated as the paper writes (53): M^' = g/(2 gamma_M)
  of q (q_i(0) captured at t = 0)               sum y_0i', N^_i' = r_i/gamma_Ni e_i^T q_i',
                                                N^_0' = r_2/gamma_N0 q_20'   (4 more states)
  gravity compensation g_i = dP_i/dq_i (AD)     g_i = -sum_j m_j g (dy_cj/dq_i)^T from the Jacobians
  tangential multipliers along surface frames   along the plate's axes t_Y, t_Z for both faces
  (face 1's Y is -t_Y)                          (lambdaYi = F_i . t_Y, lambdaZi = F_i . t_Z on finger i)
  analysis columns (solver/diagnostics3d.py)    from this model's terms (Grasp3D._analysis), as
                                                docs/derivation-3d.md sec. 1 and 5 define them

State (32): q_1 (2), q_2 = (q_20, q_21, q_22), q_1', q_2', plate x (3), R (9, column-stacked,
body -> base), v (3), w (3, base frame), (M^, N^_1, N^_2, N^_0).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

E_Y = ca.DM([0.0, 1.0, 0.0])
N_STATE = 32


def _rot_y(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def _rot_z(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def _skew(a):
    return ca.vertcat(ca.horzcat(0, -a[2], a[1]), ca.horzcat(a[2], 0, -a[0]), ca.horzcat(-a[1], a[0], 0))


def quat_to_matrix(quat):
    """Rotation matrix (body -> base) of the unit quaternion (w, x, y, z), numpy."""
    w, x, y, z = np.asarray(quat, float) / np.linalg.norm(quat)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@dataclass
class Finger:
    """A chain: optional base joint about the vertical y through `base`, then planar links."""
    lengths: list
    masses: list
    inertias: list          # per link (I_X across in-plane, I_Y along the link, I_Z normal to the plane)
    com: list
    base: list
    handedness: int
    base_joint: bool
    base_inertia: float = 0.0

    @property
    def n(self):
        return len(self.lengths) + int(self.base_joint)


@dataclass
class Params:
    """Every number the closed loop needs, SI."""
    fingers: tuple
    r: tuple                # tip radii
    k: tuple
    c: tuple                # c_Delta
    alpha: tuple
    c_spin: tuple
    M: float
    inertia: tuple          # plate (I_X face normal, I_Y height, I_Z depth)
    l: tuple                # mass centre to face 1, face 2
    g: float
    f_d: float
    c_joint: tuple          # c_1, c_2 (planar joints)
    c_q20: float
    gamma_M: float
    gamma_N: tuple
    gamma_N0: float
    M_hat0: float
    N_hat0: tuple           # N^_1(0), N^_2(0), N^_0(0)
    gravity_compensation: bool

    @classmethod
    def from_values(cls, v: dict, gravity_compensation: bool):
        """From resolved scenario values by name ('finger1.lengths[1]', 'tip2.k', 'controller.f_d', ...)
        for the paper_3d topology (finger1 planar 2 links, finger2 base joint + 2 links); a tip without
        c_spin has free spin (m_n = 0). What blindgrasp resolved, to compare with the model's own reading
        of the file (independent3d_scenario.params_from_document)."""
        def vec(name, n):
            return [float(v[f"{name}[{k}]"]) for k in range(1, n + 1)]
        fingers = []
        for i, (h, base) in enumerate(((1, False), (-1, True)), start=1):
            f = f"finger{i}"
            I = vec(f"{f}.inertias", 6)
            fingers.append(Finger(vec(f"{f}.lengths", 2), vec(f"{f}.masses", 2), [I[0:3], I[3:6]],
                                  vec(f"{f}.com", 2), vec(f"{f}.base", 3), h, base,
                                  float(v.get(f"{f}.base_inertia", 0.0))))
        tip = lambda key: tuple(float(v[f"tip{i}.{key}"]) for i in (1, 2))      # noqa: E731
        c_spin = tuple(float(v.get(f"tip{i}.c_spin", 0.0)) for i in (1, 2))      # absent: spin free
        return cls(tuple(fingers), tip("r"), tip("k"), tip("c"), tip("alpha"), c_spin,
                   float(v["object.M"]), tuple(vec("object.inertia", 3)),
                   (float(v["object.l1"]), float(v["object.l2"])), float(v["object.g"]),
                   float(v["controller.f_d"]), tuple(vec("controller.c", 2)), float(v["controller.c_q20"]),
                   float(v["controller.gamma_M"]), tuple(vec("controller.gamma_N", 2)),
                   float(v["controller.gamma_N0"]), float(v["controller.M_hat0"]),
                   tuple(vec("controller.N_hat0", 3)), gravity_compensation)


def chain(fg: Finger, q, qd, g):
    """Kinematics and dynamics terms of one finger, geometrically.

    Returns a dict: the tip centre x0, the last link's rotation R and angular velocity w, its
    Jacobians J_v (of x0) and J_w (3 x n, geometric: axis x lever, axis), the mass matrix H and the
    bias force b (the joint equations read H q'' + b = u + Q; b holds the links' J' q' terms, the
    gyroscopic w x I w and gravity), and the gravity torque grav = dP/dq."""
    n = fg.n
    q0, qd0 = (q[0], qd[0]) if fg.base_joint else (0, 0)
    off = int(fg.base_joint)
    Rb = _rot_y(q0)
    axis_planar = -fg.handedness * (Rb @ ca.DM([0, 0, 1]))     # phi = h q turns about -z of the plane
    w_carrier = qd0 * E_Y                                      # angular velocity of the base-joint body
    axis_rate = ca.cross(w_carrier, axis_planar)              # d/dt of the planar axis
    joints = []                                                # (axis, a point on it, index in q)
    if fg.base_joint:
        joints.append((E_Y, ca.DM(fg.base), 0))
    p = ca.DM(fg.base)
    phi = 0
    w = w_carrier
    wdot_bias = ca.DM.zeros(3)
    a_p = ca.DM.zeros(3)                                       # bias acceleration of the joint point
    H = ca.SX.zeros(n, n)
    b = ca.SX.zeros(n, 1)
    grav = ca.SX.zeros(n, 1)
    for j in range(len(fg.lengths)):
        phi = phi + fg.handedness * q[off + j]
        joints.append((axis_planar, p, off + j))
        R = Rb @ _rot_z(-phi)
        d = R[:, 1]
        c = p + fg.com[j] * fg.lengths[j] * d
        end = p + fg.lengths[j] * d
        w = w + axis_planar * qd[off + j]
        wdot_bias = wdot_bias + axis_rate * qd[off + j]
        Jv = ca.SX.zeros(3, n)
        Jw = ca.SX.zeros(3, n)
        Jv_end = ca.SX.zeros(3, n)
        for axis, point, k in joints:
            Jw[:, k] = axis
            Jv[:, k] = ca.cross(axis, c - point)
            Jv_end[:, k] = ca.cross(axis, end - point)
        # bias accelerations (q'' = 0): rigid-body transport from the link's joint point
        a_c = a_p + ca.cross(wdot_bias, c - p) + ca.cross(w, ca.cross(w, c - p))
        a_end = a_p + ca.cross(wdot_bias, end - p) + ca.cross(w, ca.cross(w, end - p))
        Iw = R @ ca.diag(ca.DM(fg.inertias[j])) @ R.T
        m = fg.masses[j]
        # Kane: sum_j Jv^T m (a_c - g e_y) + Jw^T (Iw w' + w x Iw w) = Q
        H = H + m * Jv.T @ Jv + Jw.T @ Iw @ Jw
        b = b + m * Jv.T @ (a_c - g * E_Y) + Jw.T @ (Iw @ wdot_bias + ca.cross(w, Iw @ w))
        grav = grav - m * g * Jv[1, :].T
        p, a_p = end, a_end
        Jv_last, Jw_last, R_last = Jv_end, Jw, R
    if fg.base_joint:
        H[0, 0] = H[0, 0] + fg.base_inertia                    # the base body turns about its axis
    return dict(x0=p, R=R_last, w=w, Jv=Jv_last, Jw=Jw_last, H=H, b=b, grav=grav, nu=Rb @ ca.DM([0, 0, 1]))


class Grasp3D:
    """The closed loop as an ODE x' = F(x); `accelerations` gives (nu', lambda) at a state."""

    def __init__(self, par: Params):
        self.par = par
        X = ca.SX.sym("X", N_STATE)
        self.X = X
        q = [X[0:2], X[2:5]]
        qd = [X[5:7], X[7:10]]
        x, R9, v, w = X[10:13], X[13:22], X[22:25], X[25:28]
        M_hat, N_hat, N_hat0 = X[28], X[29:31], X[31]
        R = ca.reshape(R9, 3, 3)                                # column-stacked
        P = par
        fing = [chain(P.fingers[i], q[i], qd[i], P.g) for i in range(2)]
        cols = [slice(0, 2), slice(2, 5)]
        # --- the law, eqs. (52)-(56), with g_i(q_i) of eq. (18) when compensated
        kf = P.f_d / (P.r[0] + P.r[1])
        diff = fing[0]["x0"] - fing[1]["x0"]
        e = [ca.DM([1, 1]), ca.DM([0, 1, 1])]
        e0 = [ca.DM([0, 0]), ca.DM([1, 0, 0])]
        u = []
        for i in range(2):
            J = fing[i]["Jv"]
            C = P.c_joint[i] * e[i] + P.c_q20 * e0[i]
            ui = (-C * qd[i] + (-1) ** (i + 1) * kf * J.T @ diff - M_hat * P.g / 2 * J[1, :].T
                  - P.r[i] * N_hat[i] * e[i] - P.r[1] * N_hat0 * e0[i])
            if P.gravity_compensation:
                ui = ui + fing[i]["grav"]
            u.append(ui)
        est_rate = ca.vertcat(P.g / (2 * P.gamma_M) * sum(fing[i]["Jv"][1, :] @ qd[i] for i in range(2)),
                              P.r[0] / P.gamma_N[0] * ca.dot(e[0], qd[0]),
                              P.r[1] / P.gamma_N[1] * ca.dot(e[1], qd[1]),
                              P.r[1] / P.gamma_N0 * qd[1][0])
        # --- contacts
        X_ax, tY, tZ = R[:, 0], R[:, 1], R[:, 2]
        T = ca.horzcat(tY, tZ)
        nu = ca.vertcat(qd[0], qd[1], v, w)
        nq = 5
        G = ca.SX.zeros(4, nq + 6)
        Q = ca.SX.zeros(nq + 6, 1)
        Iw = R @ ca.diag(ca.DM(P.inertia)) @ R.T
        Q[nq:nq + 3] = P.M * P.g * E_Y
        Q[nq + 3:] = -ca.cross(w, Iw @ w)
        out, conds, contact = {}, {}, []
        for i in range(2):
            fg = fing[i]
            n = -X_ax if i == 0 else X_ax                       # outward normal of face i
            rel = fg["x0"] - x
            rho = ca.dot(rel, n) - P.l[i]
            dx = P.r[i] - rho
            rho_rate = ca.dot(fg["Jv"] @ qd[i] - v, n) + ca.dot(rel, ca.cross(w, n))      # n' = w x n
            dxd = -rho_rate
            on = dx > 0
            dxp = ca.fmax(dx, 0)
            f = ca.if_else(on, ca.fmax(P.k[i] * dxp ** 2 + P.c[i] * dxp * dxd, 0), 0)        # (9)-(10)
            omega_n = ca.dot(fg["w"] - w, n)
            m_n = -ca.if_else(on, P.c_spin[i] * P.r[i] * dxp ** 2, 0) * omega_n             # on the finger
            cpt = fg["x0"] - rho * n                            # contact centre (eq. 2)
            J_pt = fg["Jv"] - _skew(cpt - fg["x0"]) @ fg["Jw"]   # tip material point at c
            r_obj = cpt - x
            rows = ca.SX.zeros(2, nq + 6)
            rows[:, cols[i]] = T.T @ J_pt
            rows[:, nq:nq + 3] = -T.T
            rows[:, nq + 3:] = T.T @ _skew(r_obj)
            G[2 * i:2 * i + 2, :] = rows
            # normal force f n at c and the spin couple m_n n: on the finger, and minus on the plate
            Q[cols[i]] += J_pt.T @ (f * n) + fg["Jw"].T @ (m_n * n)
            Q[nq:nq + 3] += -f * n
            Q[nq + 3:] += -ca.cross(r_obj, f * n) - m_n * n
            out.update({f"dx{i + 1}": dx, f"f{i + 1}": f, f"spin{i + 1}": omega_n})
            conds.update({f"tip{i + 1}.dx": dx, f"tip{i + 1}.dxd": dxd, f"tip{i + 1}.slip_Y": rows[0, :] @ nu,
                          f"tip{i + 1}.slip_Z": rows[1, :] @ nu})
            contact.append((n, rho, cpt))
        # --- the saddle-point system
        H = ca.SX.zeros(nq + 6, nq + 6)
        bias = ca.SX.zeros(nq + 6, 1)
        for i in range(2):
            H[cols[i], cols[i]] = fing[i]["H"]
            bias[cols[i]] = fing[i]["b"]
        H[nq:nq + 3, nq:nq + 3] = P.M * ca.DM.eye(3)
        H[nq + 3:, nq + 3:] = Iw
        rhs_dyn = ca.vertcat(*u, ca.DM.zeros(6)) + Q - bias
        pos = ca.vertcat(q[0], q[1], x, R9)
        pos_rate = ca.vertcat(qd[0], qd[1], v, ca.reshape(_skew(w) @ R, 9, 1))
        nu_c = ca.SX.sym("nu_c", nq + 6)                         # G' nu: G's rate along the motion
        Gdot_nu = ca.substitute(ca.jtimes(G @ nu_c, pos, pos_rate), nu_c, nu)
        s = G @ nu
        alpha = ca.vertcat(P.alpha[0], P.alpha[0], P.alpha[1], P.alpha[1])
        A = ca.blockcat([[H, -G.T], [G, ca.SX.zeros(4, 4)]])
        rhs = ca.vertcat(rhs_dyn, -Gdot_nu - alpha * s)
        # SX up to the saddle-point matrix, its solve in MX (a linear-solver node: CVODES's Jacobian
        # then costs one factorisation instead of differentiating a symbolic elimination)
        system = ca.Function("saddle", [X], [A, rhs])
        Xm = ca.MX.sym("X", N_STATE)
        Am, bm = system(Xm)
        sol = ca.solve(Am, bm, "qr")
        nu_dot, lam = sol[:nq + 6], sol[nq + 6:]
        kin_rate = ca.Function("kin_rate", [X],
                               [ca.vertcat(qd[0], qd[1]), v, ca.reshape(_skew(w) @ R, 9, 1), est_rate])
        qdot, xdot, Rdot, estdot = kin_rate(Xm)
        Xdot = ca.vertcat(qdot, nu_dot[0:5], xdot, Rdot, nu_dot[5:8], nu_dot[8:11], estdot)
        out.update(slip=s, R_drift=ca.norm_fro(R.T @ R - ca.DM.eye(3)))
        lam_s = ca.SX.sym("lam", 4)                              # (lambdaY1, lambdaZ1, lambdaY2, lambdaZ2)
        out.update(self._analysis(fing, contact, diff, kf, x, R, M_hat, N_hat, N_hat0, out, lam_s))
        # the closed-loop energy of eq. (30), W: kinetic + tips + law's potential (+ plate height term)
        K = 0.5 * ca.dot(nu, H @ nu)
        Wtip = sum(P.k[i] * ca.fmax(out[f"dx{i + 1}"], 0) ** 3 / 3 for i in range(2))
        V = (kf / 2 * ca.dot(diff, diff) + P.gamma_M / 2 * (M_hat - P.M) ** 2
             + P.gamma_N[0] / 2 * N_hat[0] ** 2 + P.gamma_N[1] / 2 * N_hat[1] ** 2 + P.gamma_N0 / 2 * N_hat0 ** 2
             + P.M * P.g / 2 * (fing[0]["x0"][1] + fing[1]["x0"][1] - 2 * x[1]))
        out["W"] = K + Wtip + V
        self.Xm, self.ode = Xm, Xdot
        self.constraint_matrix = ca.Function("G", [X], [G])    # slip = G nu, nu = (q_1', q_2', v, w)
        self.condition_names = sorted(conds)                    # what initial: conditions may name
        c_expr = ca.vertcat(*[conds[k] for k in self.condition_names])
        self.conditions = ca.Function("conditions", [X], [c_expr, ca.jacobian(c_expr, X)])
        self.rhs = ca.Function("rhs", [Xm], [Xdot])
        self.accelerations = ca.Function("accelerations", [Xm], [nu_dot, lam])
        names = sorted(out)
        sx_out = ca.Function("sx_outputs", [X, lam_s], [ca.vertcat(*[ca.vec(out[k]) for k in names])])
        self.output_names = names
        self.outputs = ca.Function("outputs", [Xm], [sx_out(Xm, lam)])
        self._sizes = [out[k].numel() for k in names]

    def _analysis(self, fing, contact, diff, kf, x, R, M_hat, N_hat, N_hat0, out, lam):
        """The analysis quantities of docs/derivation-3d.md sec. 5 (and sec. 1's angles), from this
        model's own terms: B_i = (-1)^i k_f d - (M g/2) e_y is the force the law balances at tip i;
        the Deltas are the contact forces' (and estimators') deviations from balancing it."""
        P = self.par
        tY, tZ = R[:, 1], R[:, 2]
        S = ca.SX.zeros(3)
        res = {}
        for i, (n, rho, cpt) in enumerate(contact):
            k = i + 1
            B = (-1) ** k * kf * diff - P.M * P.g / 2 * E_Y
            lamY, lamZ = lam[2 * i], lam[2 * i + 1]                # F_i . t_Y, F_i . t_Z
            f = out[f"f{k}"]
            nxB = ca.cross(n, B)
            res.update({f"lambdaY{k}": lamY, f"lambdaZ{k}": lamZ, f"delta_f{k}": f + ca.dot(B, n),
                        f"delta_lambdaY{k}": lamY + ca.dot(B, tY), f"delta_lambdaZ{k}": lamZ + ca.dot(B, tZ),
                        f"delta_N{k}": N_hat[i] + P.fingers[i].handedness * rho / P.r[i] * ca.dot(fing[i]["nu"], nxB),
                        f"friction_ratio{k}": ca.if_else(f > 0, ca.sqrt(lamY ** 2 + lamZ ** 2) / f, np.nan)})
            if P.fingers[i].base_joint:
                res["delta_N0"] = N_hat0 - rho / P.r[i] * ca.dot(E_Y, nxB)
            S = S + ca.cross(cpt - x, B)
        S = R.T @ S                                                # in the plate's axes
        res.update(delta_M=M_hat - P.M, S_X=S[0], S_Y=S[1], S_Z=S[2],
                   # R = rot_y(psi) rot_z(-theta) rot_x(phi): X = R e_x = (c_psi c_th, -s_th, -s_psi c_th),
                   # and row 2 of R is (-s_th, c_th c_phi, -c_th s_phi)
                   theta=ca.asin(-R[1, 0]), psi=ca.atan2(-R[2, 0], R[0, 0]), phi=ca.atan2(-R[1, 2], R[1, 1]))
        return res

    def evaluate(self, X) -> dict:
        """The named outputs (f1, dx1, lambdaY1, ..., delta_f1, ..., S_Y, theta, ..., W, R_drift) at one state."""
        vals = np.array(self.outputs(X)).ravel()
        res, k = {}, 0
        for name, size in zip(self.output_names, self._sizes):
            res[name] = vals[k] if size == 1 else vals[k:k + size]
            k += size
        return res

    def simulate(self, X0, grid, reltol=1e-12, abstol=1e-14):
        """States at the times `grid` (grid[0] = the start), CVODES (BDF, Newton)."""
        F = ca.integrator("indep3d", "cvodes", {"x": self.Xm, "ode": self.ode}, float(grid[0]),
                          [float(t) for t in grid[1:]],
                          {"reltol": reltol, "abstol": abstol, "max_num_steps": 10 ** 7})
        xs = np.array(F(x0=X0)["xf"])
        return np.column_stack([np.asarray(X0, float), xs]).T


def matrix_to_quat(R):
    """The unit quaternion (w, x, y, z), w >= 0, of the rotation matrix R (Shepperd's branch choice)."""
    R = np.asarray(R, float)
    tr = np.trace(R)
    cand = [1 + tr, 1 + 2 * R[0, 0] - tr, 1 + 2 * R[1, 1] - tr, 1 + 2 * R[2, 2] - tr]
    k = int(np.argmax(cand))
    s = 2 * np.sqrt(cand[k])
    if k == 0:
        q = [s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif k == 1:
        q = [(R[2, 1] - R[1, 2]) / s, s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif k == 2:
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s]
    else:
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4]
    q = np.array(q)
    return q if q[0] >= 0 else -q
