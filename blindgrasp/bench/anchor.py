"""Benchmark (not a test): paper_2d's integration against the hand-derived DAE of the same system.

    python -m blindgrasp.bench.anchor [--stop T] [--pairs N] [--rtol 1e-10 1e-6] [--no-driver]
                                      [--breakdown ROUNDS] [--expect THETA]

The anchor is the paper's 2-D closed loop (scenarios/paper_2d.yaml) written out by hand as one
CasADi SX DAE, without the component library: the joint-space Lagrange equations of the two
planar fingers (mass matrix, Coriolis and gravity in closed form for a serial chain), the
object's Newton-Euler equations, the soft tips' normal force f = k dx^2 + c dx dx' (eqs. 9-10)
and rolling constraints at acceleration level with Baumgarte's gain alpha (eqs. 5-7, CSM), and
the blind-grasp law (18) with the closed-form estimators (19)-(20). Derived from the Lagrangian,
not transcribed: the viscous force is the Rayleigh function's (eq. 13 as printed gives a static
one); lambda_i is the tangential force on finger i along the face's tangent t_i = r_Y(phi_si)
(for theta0 = 0 and finger 1 that is -r_Y(theta) of eq. 14), its moment about the tip centre
rho_i lambda_i. It is the minimal DAE:

    x (16)  q1 (3), qd1 (3), q2 (2), qd2 (2), object x (2), theta, v (2), w
    z (10)  qdd1 (3), qdd2 (2), lambda1, lambda2, object a (2), dw      (as the project's z)

no quadratures, no energy bookkeeping, no discrete states (the paper's rolling mode throughout:
the project's contact modes, its max(0, f) and dx > 0 guards do not act on this trajectory, which
has dx_i >= 0.86 mm and f_i >= 0.49 N at every sample after t = 0 and starts at dx_i ~ -1e-15 m,
where k dx^2 ~ 1e-24 N; the theta check below would tell). Parameters are symbols (as in the
project's DAE), their values and the initial state taken by name from blindgrasp's consistent
initial state (the first row of `prepare(Scenario.load(...)).simulate()`), so it starts where
`blindgrasp run` starts.

Before anything is timed, the anchor's theta(t) must equal `blindgrasp run`'s at every output
sample to the run's tolerance (bench_check.tolerance: steps x (reltol |theta| + abstol), ~2e-8 rad
at rtol 1e-10) over the whole horizon, or the benchmark refuses (exit 3): it would not be the
same system. Then, in interleaved pairs at each rtol (abstol = rtol x the scenario's
abstol/reltol, 1e-2):

  (a) the project: Prepared.simulate as `blindgrasp run` does it (C IDA driver with the contact
      indicators on every step, engine auto), its integration part (Result.stats wall_time);
  (b) the anchor on CasADi's IDAS, compiled through the project's compile cache (same reltol,
      abstol, suppress_algebraic, max_num_steps);
  (c) the anchor on the project's own C IDA driver (solver/ida.py IdaDriver; no quadratures, no
      indicators): the same integrator as (a).

Every timed run's theta(T) is checked against blindgrasp run's before a figure is printed.
--breakdown ROUNDS adds where (a) spends its time beyond (c): the project's DAE on its driver
without its indicators, without indicators and quadratures, and the anchor with the project's
quadratures and indicators, each in interleaved pairs with (c).
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import casadi as ca
import numpy as np

from blindgrasp.bench.check import Refused, check_simulated, pairs, ratio, refusing, tolerance, warm

DEFAULT = Path(__file__).resolve().parents[2] / "scenarios" / "paper_2d.yaml"
RTOLS = (1e-10, 1e-6)
FINGERS = (("finger1", 3, 1), ("finger2", 2, -1))     # name, links, handedness (finger 2 mirrored)
TIPS = ("tip1", "tip2")
X_NAMES = [f"{f}.{v}[{j + 1}]" for f, n, _ in FINGERS for v in ("q", "qd") for j in range(n)] + \
          ["object.x[1]", "object.x[2]", "object.theta", "object.v[1]", "object.v[2]", "object.w"]
Z_NAMES = [f"{f}.qdd[{j + 1}]" for f, n, _ in FINGERS for j in range(n)] + \
          ["tip1.lambda", "tip2.lambda", "object.a[1]", "object.a[2]", "object.dw"]


class Params:
    """The anchor's parameters: one SX symbol per name (the project's flattened names, so their
    values can be taken from it by name)."""

    def __init__(self):
        self.names, self.syms = [], []

    def __call__(self, name: str, n: int | None = None):
        if n is not None:
            return [self(f"{name}[{j + 1}]") for j in range(n)]
        self.names.append(name)
        self.syms.append(ca.SX.sym(name))
        return self.syms[-1]


def rX(phi):
    return ca.vertcat(ca.cos(phi), -ca.sin(phi))


def rY(phi):
    return ca.vertcat(ca.sin(phi), ca.cos(phi))


def cumsum(v):
    return [sum(v[: j + 1]) for j in range(len(v))]


def tail_sums(v):
    """(T^T v)_a = sum_{b >= a} v_b: joint-space components of absolute-angle forces."""
    return [sum(v[a:]) for a in range(len(v))]


class Chain:
    """A planar serial chain in closed form. Link j points along r_Y(phi_j), phi_j = h (q_1 + ... + q_j)
    (y down, q = 0 hangs straight down), its mass centre at com_j l_j along it. In the absolute
    angles phi (rates w = h T q'), K = 1/2 w' D(phi) w with D_ab = mu_ab cos(phi_a - phi_b),
      mu_aa = m_a s_a^2 + I_a + l_a^2 sum_{j>a} m_j,  mu_ab = l_a (m_b s_b + l_b sum_{j>b} m_j) (a < b),
    s_a = com_a l_a; P = -g sum m_j y_cj, dP/dphi_a = g beta_a sin phi_a, beta_a = m_a s_a + l_a sum_{j>a} m_j.
    Lagrange in phi: D w' + c + G = Q_phi with c_a = sum_b mu_ab sin(phi_a - phi_b) w_b^2; in q
    (d phi/dq = h T): T'D T q'' + h T'(c + G - Q_phi) = u."""

    def __init__(self, q, qd, qdd, lengths, masses, inertias, com, base, h, g):
        n = len(q)
        self.q, self.qd, self.l, self.h, self.n, self.base = q, qd, lengths, h, n, base
        self.phi = [h * s for s in cumsum(q)]
        self.w = [h * s for s in cumsum(qd)]
        self.dw = [h * s for s in cumsum(qdd)]
        s = [com[j] * lengths[j] for j in range(n)]
        below = [sum(masses[a + 1:]) for a in range(n)]                 # mass outboard of link a
        mu = [[None] * n for _ in range(n)]
        for a in range(n):
            mu[a][a] = masses[a] * s[a] ** 2 + inertias[a] + lengths[a] ** 2 * below[a]
            for b in range(a + 1, n):
                mu[a][b] = mu[b][a] = lengths[a] * (masses[b] * s[b] + lengths[b] * below[b])
        self.mu = mu
        self.beta = [masses[a] * s[a] + lengths[a] * below[a] for a in range(n)]
        self.g = g
        self.tip = base + sum(lengths[k] * rY(self.phi[k]) for k in range(n))
        self.tip_v = sum(lengths[k] * self.w[k] * rX(self.phi[k]) for k in range(n))
        self.tip_a = sum(lengths[k] * (self.dw[k] * rX(self.phi[k]) - self.w[k] ** 2 * rY(self.phi[k]))
                         for k in range(n))
        self.tip_w, self.tip_dw = self.w[-1], self.dw[-1]

    def gravity_phi(self, g=None):
        g = self.g if g is None else g
        return [g * self.beta[a] * ca.sin(self.phi[a]) for a in range(self.n)]

    def lhs_phi(self):
        """D w' + c + G (absolute angles)."""
        n, mu, phi, w = self.n, self.mu, self.phi, self.w
        G = self.gravity_phi()
        return [sum(mu[a][b] * ca.cos(phi[a] - phi[b]) * self.dw[b] for b in range(n))
                + sum(mu[a][b] * ca.sin(phi[a] - phi[b]) * w[b] ** 2 for b in range(n) if b != a) + G[a]
                for a in range(n)]

    def force_phi(self, F, tau):
        """Generalised forces in phi of a force F at the tip centre and a moment tau about it."""
        Q = [self.l[k] * ca.dot(rX(self.phi[k]), F) for k in range(self.n)]
        Q[-1] += tau
        return Q

    def to_joints(self, v_phi):
        """h T' v: absolute-angle generalised forces in joint space."""
        return [self.h * t for t in tail_sums(v_phi)]


def anchor_dae():
    """The hand-derived DAE -> (dae dict {x, z, p, ode, alg}, parameter names)."""
    P = Params()
    x = {n: ca.SX.sym(n) for n in X_NAMES}
    z = {n: ca.SX.sym(n) for n in Z_NAMES}
    chains, q0s = [], []
    for f, n, h in FINGERS:
        q = [x[f"{f}.q[{j + 1}]"] for j in range(n)]
        qd = [x[f"{f}.qd[{j + 1}]"] for j in range(n)]
        qdd = [z[f"{f}.qdd[{j + 1}]"] for j in range(n)]
        lengths, masses, inertias = P(f"{f}.lengths", n), P(f"{f}.masses", n), P(f"{f}.inertias", n)
        com, base = P(f"{f}.com", n), ca.vertcat(*P(f"{f}.base", 2))
        chains.append(Chain(q, qd, qdd, lengths, masses, inertias, com, base, h, P(f"{f}.g")))
    r, k, c, alpha = ([P(f"{t}.{v}") for t in TIPS] for v in ("r", "k", "c", "alpha"))
    M, I, l1, l2, theta0, g_obj = (P(f"object.{v}") for v in ("M", "I", "l1", "l2", "theta0", "g"))
    f_d, c_ctrl, gamma_M, gamma_N = P("controller.f_d"), P("controller.c", 2), P("controller.gamma_M"), \
        P("controller.gamma_N", 2)
    M_hat0, g_ctrl = P("controller.M_hat0"), P("controller.g")
    for f, n, _ in FINGERS:
        q0s.append(P(f"controller.{f}.q0", n))          # q_i(0), captured at t = 0 (eqs. 19-20)

    # object: mass centre X, angle theta; surface i's outward normal n_i = r_X(phi_i), tangent r_Y(phi_i),
    # phi_1 = theta + pi - theta0, phi_2 = theta + theta0 (eqs. 40-41), at distance l_i from X
    X = ca.vertcat(x["object.x[1]"], x["object.x[2]"])
    V = ca.vertcat(x["object.v[1]"], x["object.v[2]"])
    th, w = x["object.theta"], x["object.w"]
    A, dw = ca.vertcat(z["object.a[1]"], z["object.a[2]"]), z["object.dw"]
    surfaces = ((th + ca.pi - theta0, l1), (th + theta0, l2))

    # tips: deformation, normal force, rolling constraint; forces F_i = f_i n_i + lambda_i t_i on finger i
    forces, constraints, torque_obj = [], [], 0
    for i, (ch, (phi_s, l)) in enumerate(zip(chains, surfaces)):
        nrm, tan = rX(phi_s), rY(phi_s)
        lam = z[f"{TIPS[i]}.lambda"]
        d = ch.tip - X
        dv = ch.tip_v - V
        rho = ca.dot(d, nrm) - l                          # centre's distance from the plane
        rho_d = ca.dot(dv, nrm) - w * ca.dot(d, tan)      # d/dt, with n' = -w t
        dx, dxd = r[i] - rho, -rho_d
        f = k[i] * dx ** 2 + c[i] * dx * dxd              # eqs. 9-10, xi = c dx
        # slip of the tip's material point at the contact point against the object's:
        # s = (v_0 - v).t + rho w_tip + l w; rolling: s' + alpha s = 0 (t' = w n)
        slip = ca.dot(dv, tan) + rho * ch.tip_w + l * w
        slip_d = ca.dot(ch.tip_a - A, tan) + w * ca.dot(dv, nrm) + rho_d * ch.tip_w + rho * ch.tip_dw + l * dw
        constraints.append(slip_d + alpha[i] * slip)
        F = f * nrm + lam * tan
        forces.append((F, rho * lam))                     # moment about the tip centre: (c - x_0) x F = rho lambda
        torque_obj += l * lam - ca.dot(d, tan) * f        # -(c - X) x F, c - X = l n + (d.t) t

    # controller (eqs. 18-20): its knowledge of the fingers is the plant's (bound), its g its own
    kf = f_d / (r[0] + r[1])
    y0_init = []
    for (f, n, h), ch, q0 in zip(FINGERS, chains, q0s):
        phi0 = [h * s for s in cumsum(q0)]
        y0_init.append((ch.base + sum(ch.l[j] * rY(phi0[j]) for j in range(n)))[1])
    M_hat = M_hat0 + g_ctrl / (2 * gamma_M) * (chains[0].tip[1] + chains[1].tip[1] - y0_init[0] - y0_init[1])
    between = chains[0].tip - chains[1].tip
    alg = []
    for i, ((f, n, h), ch, q0) in enumerate(zip(FINGERS, chains, q0s)):
        N_hat = r[i] / gamma_N[i] * sum(ch.q[j] - q0[j] for j in range(n))
        sign = -1 if i == 0 else 1                        # (-1)^i
        grav = ch.to_joints(ch.gravity_phi(g_ctrl))
        JT_between = ch.to_joints([ch.l[j] * ca.dot(rX(ch.phi[j]), between) for j in range(n)])
        dy_dq = ch.to_joints([-ch.l[j] * ca.sin(ch.phi[j]) for j in range(n)])
        u = [grav[j] - c_ctrl[i] * ch.qd[j] + sign * kf * JT_between[j] - M_hat * g_ctrl / 2 * dy_dq[j]
             - r[i] * N_hat for j in range(n)]
        F, tau = forces[i]
        lhs = ch.to_joints([a - b for a, b in zip(ch.lhs_phi(), ch.force_phi(F, tau))])
        alg += [lhs[j] - u[j] for j in range(n)]          # H q'' + (1/2 H' + S) q' + g = u + J'F + e tau
    alg += constraints
    newton = M * A - M * g_obj * ca.vertcat(0, 1) + forces[0][0] + forces[1][0]
    alg += [newton[0], newton[1], I * dw - torque_obj]

    ode = []
    for (f, n, _), ch in zip(FINGERS, chains):
        ode += [x[f"{f}.qd[{j + 1}]"] for j in range(n)] + [z[f"{f}.qdd[{j + 1}]"] for j in range(n)]
    ode += [V[0], V[1], w, A[0], A[1], dw]
    dae = {"x": ca.vertcat(*[x[n] for n in X_NAMES]), "z": ca.vertcat(*[z[n] for n in Z_NAMES]),
           "p": ca.vertcat(*P.syms), "ode": ca.vertcat(*ode), "alg": ca.vertcat(*alg)}
    return dae, P.names


class Anchor:
    """The anchor's DAE with the run's parameter values and initial state (from blindgrasp's
    consistent initial state, mapped by name)."""

    def __init__(self, prepared, result):
        self.dae, self.p_names = anchor_dae()
        flat = prepared.flat
        self.p = np.array([result.p[flat.p_index(n)] for n in self.p_names])
        c = result.columns
        self.x0 = np.array([c[n][0] for n in X_NAMES])
        self.z0 = np.array([c[n][0] for n in Z_NAMES])
        self.theta = X_NAMES.index("object.theta")
        ode = ca.Function("ode", [self.dae["x"], self.dae["z"], self.dae["p"]], [self.dae["ode"]])
        self.xdot0 = np.array(ode(self.x0, self.z0, self.p)).ravel()
        pr = prepared.problem
        self.T, self.n_out = pr.stop_time, pr.n_samples
        self.grid = np.linspace(0.0, self.T, self.n_out)

    def idas(self, options, jit=True):
        """CasADi's IDAS over the output grid, compiled through the project's compile cache."""
        from blindgrasp.solver import cache
        opts = {"reltol": options.reltol, "abstol": options.abstol, "max_num_steps": options.max_num_steps,
                "suppress_algebraic": options.suppress_algebraic,
                "calc_ic": False, "init_xdot": list(self.xdot0)}      # z0 is consistent: x' = ode there
        F = cache.build_integrator("anchor", self.dae, 0.0, list(self.grid[1:]), opts, jit, wait=True)
        if jit and not cache.is_compiled(F):
            raise Refused("the anchor did not compile: its IDAS would run on the VM")

        def run():
            t = time.perf_counter()
            sol = F(x0=self.x0, z0=self.z0, p=self.p)
            seconds = time.perf_counter() - t
            theta = np.concatenate([[self.x0[self.theta]], np.array(sol["xf"])[self.theta]])
            return seconds, theta, int(F.stats()["nsteps"])
        return run

    def driver(self, options, quad=None, g=None):
        """The project's C IDA driver (solver/ida.py) on the anchor: no quadratures, no indicators
        (unless given: expressions of the anchor's x, z, p)."""
        d = self.dae
        return on_driver(d["x"], d["z"], d["p"], d["ode"], d["alg"], quad, g, self.p, self.x0, self.z0,
                         options, self.T, self.n_out, self.theta)


def on_driver(x, z, p, ode, alg, quad, g, p_value, x0, z0, options, T, n_out, theta):
    """run() -> (seconds, theta at the samples, steps) of the DAE on the project's C IDA driver over
    the output grid, called as SegmentRun calls it (one call for the horizon)."""
    from blindgrasp.solver.ida import DONE, IdaDriver
    from blindgrasp.solver.segments import Z_ABSTOL
    none = ca.SX(0, 1)
    drv = IdaDriver(x, z, p, ode, alg, none if quad is None else quad, none if g is None else g)
    M = n_out - 1
    X, Z, Q = np.zeros((n_out, drv.nx)), np.zeros((n_out, drv.nz)), np.zeros((n_out, drv.nq))
    y0 = np.concatenate([x0, z0, np.zeros(drv.nq)])
    o = options

    def run():
        drv.set_options(atol_z=max(o.abstol, Z_ABSTOL) if o.suppress_algebraic else o.abstol)   # as SegmentRun
        X[0] = x0
        t = time.perf_counter()
        rc, k, message = drv.run(p_value, True, 0.0, y0, T / M, 1, M, M, T, X, Z, Q, o.reltol, o.abstol,
                                 o.suppress_algebraic, o.max_num_steps, None)
        seconds = time.perf_counter() - t
        if rc != DONE or k != M + 1:
            raise Refused(f"the IDA driver ended with code {rc} at sample {k}: {message}")
        return seconds, X[:, theta].copy(), drv.read_counters()["steps"]
    return run


class Timed:
    """One thing timed: seconds, theta(t) and steps per call."""

    def __init__(self, label, run):
        self.label, self.run, self.times, self.thetas, self.steps = label, run, [], [], []

    def __call__(self) -> float:
        seconds, theta, steps = self.run()
        self.times.append(seconds)
        self.thetas.append(theta)
        self.steps.append(steps)
        return seconds

    def line(self, T):
        best, med = min(self.times), statistics.median(self.times)
        return (f"  {self.label:34} {self.steps[-1]:6d} steps  {best * 1e3:8.2f} ms (median {med * 1e3:8.2f})  "
                f"{T / best:7.0f}x real time (median {T / med:5.0f}x)")


def check_trajectory(label, theta, reference, tol):
    """Refused unless theta(t) equals the reference at every output sample to tol."""
    err = np.max(np.abs(np.asarray(theta) - reference))
    if not err <= tol:
        k = int(np.argmax(np.abs(np.asarray(theta) - reference)))
        raise Refused(f"{label}: theta(t) differs from blindgrasp run's by {err:.2e} rad (> {tol:.1e}) at sample "
                      f"{k}: it is not the same system or not the same trajectory; no figure is printed")
    return err


def project_run(prepared, ref):
    """(a): Prepared.simulate as blindgrasp run does it; its integration part (Result.stats wall_time)."""
    def run():
        r = prepared.simulate()
        check_simulated(ref, "Prepared.simulate", r, compiled=True)
        return r.stats["wall_time"], r.columns["object.theta"], r.stats["solver"]["steps"]
    return run


def level(path, rtol, ratio_atol, stop, n_pairs, expect, want_driver, rounds=0):
    """Everything at one rtol: reference, anchor check, the interleaved pairs; -> lines to print."""
    overrides = [f"solver.reltol={rtol}", f"solver.abstol={rtol * ratio_atol}"]
    if stop:
        overrides.append(f"simulation.stop_time={stop}")
    prepared, result, ref, _ = warm(path, overrides, label=f"rtol {rtol:g}")
    o = prepared.problem.solver
    if expect is not None and rtol == RTOLS[0]:
        ref.check("--expect", expect)
    anchor = Anchor(prepared, result)
    reference = result.columns["object.theta"]
    tol = tolerance(result, o.reltol, o.abstol)
    runs = [Timed("(a) project (blindgrasp run)", project_run(prepared, ref)),
            Timed("(b) anchor, CasADi IDAS compiled", anchor.idas(o))]
    if want_driver:
        runs.append(Timed("(c) anchor, project's C IDA driver", anchor.driver(o)))
    for timed in runs[1:]:                                 # the anchor is the same system: first call, checked
        timed()
        err = check_trajectory(timed.label, timed.thetas[-1], reference, tol)
        timed.times.clear(), timed.thetas.clear(), timed.steps.clear()
        print(f"rtol {rtol:g}: {timed.label.split(' ', 1)[1]}: max |theta - blindgrasp run's| over the "
              f"{len(reference)} samples = {err:.2e} rad (bound {tol:.1e})", flush=True)
    ratios = []
    for other in runs[1:]:
        ta, tb = pairs(runs[0], other, n_pairs)
        ratios.append((other.label[:3], ta, tb))
    for timed in runs:
        for theta in timed.thetas:
            ref.check(timed.label, float(theta[-1]))
            if timed is not runs[0]:
                check_trajectory(timed.label, theta, reference, tol)
    T = prepared.problem.stop_time
    lines = [f"rtol {o.reltol:g}, abstol {o.abstol:g} (suppress_algebraic {o.suppress_algebraic}), "
             f"horizon {T:g} s, {prepared.problem.n_samples} samples; theta(T) = {ref.theta:.12g} rad"]
    lines += [t.line(T) for t in runs]
    for label, ta, tb in ratios:
        lines.append(f"  ratio project / anchor {label}: {ratio(ta, tb)}")
    if rounds:
        lines += breakdown(prepared, result, anchor, ref, tol, rounds)
    return lines


def breakdown(prepared, result, anchor, ref, tol, rounds):
    """Where the project's integration goes (--breakdown): its DAE on its own C IDA driver with its
    parts removed, and the anchor with the project's parts added, each in interleaved pairs with the
    anchor -> lines."""
    flat, sim, o = prepared.flat, prepared.simulator, prepared.problem.solver
    quad = ca.substitute(sim.dae["quad"], sim.dae["u"], ca.SX(1))        # the run's quadratures, u = 1
    g = ca.vertcat(*[e for _, e, _ in flat.zero_crossings])
    c = result.columns
    x0, z0 = (np.array([c[n][0] for n in names]) for names in (flat.x_names, flat.z_names))
    th = flat.x_names.index("object.theta")
    args = (anchor.T, anchor.n_out)

    def project(q, gg):
        return on_driver(flat.x, flat.z, flat.p, flat.ode, flat.alg, q, gg, result.p, x0, z0, o, *args, th)

    d = anchor.dae                   # the project's quadratures and indicators in the anchor's variables
    mine = ca.vertcat(*[flat.x[flat.x_names.index(n)] for n in X_NAMES],
                      *[flat.z[flat.z_names.index(n)] for n in Z_NAMES],
                      *[flat.p[flat.p_index(n)] for n in anchor.p_names])
    others = [flat.x[k] for k, n in enumerate(flat.x_names) if n not in X_NAMES]     # the modes' discrete states: 0

    def on_anchor(e):
        e = ca.substitute(e, ca.vertcat(*others), ca.DM.zeros(len(others)))
        e = ca.substitute(e, mine, ca.vertcat(d["x"], d["z"], d["p"]))
        return ca.substitute(e, flat.p, ca.DM(result.p))    # the rest (the faces' extents): numbers

    n_q, n_g, n_x = quad.numel(), g.numel(), flat.x.numel()
    variants = [Timed(f"project's DAE ({n_x} x, {n_q} quadratures, {n_g} indicators)", project(quad, g)),
                Timed("  without its indicators", project(quad, None)),
                Timed("  without indicators and quadratures", project(None, None)),
                Timed("anchor (16 x)", anchor.driver(o)),
                Timed("anchor + the project's quadratures, indicators",
                      anchor.driver(o, on_anchor(quad), on_anchor(g)))]
    base = variants[3]
    paired = {id(t): pairs(t, base, rounds) for t in variants if t is not base}
    lines = [f"  breakdown on the project's C IDA driver (rtol {o.reltol:g}; ratios to the anchor from {rounds} "
             "interleaved pairs each):"]
    for timed in variants:
        for theta in timed.thetas:
            ref.check(timed.label.strip(), float(theta[-1]), tol)
        best = min(timed.times)
        vs = f"/ anchor: {ratio(*paired[id(timed)]).split(' (')[0]}" if timed is not base else ""
        lines.append(f"    {timed.label:52} {timed.steps[-1]:6d} steps {best * 1e3:7.2f} ms (median "
                     f"{statistics.median(timed.times) * 1e3:7.2f})  {best / timed.steps[-1] * 1e6:5.2f} us/step  {vs}")
    return lines


@refusing
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=str(DEFAULT))
    ap.add_argument("--stop", type=float, help="horizon [s] (default: the scenario's)")
    ap.add_argument("--pairs", type=int, default=7, help="interleaved pairs per comparison (default 7)")
    ap.add_argument("--rtol", type=float, nargs="+", default=list(RTOLS),
                    help="relative tolerances (default 1e-10 1e-6)")
    ap.add_argument("--no-driver", action="store_true", help="skip (c), the anchor on the project's IDA driver")
    ap.add_argument("--breakdown", type=int, default=0, metavar="ROUNDS",
                    help="also time the project's DAE on its driver without its indicators / quadratures, and the "
                         "anchor with them (ROUNDS rounds; 0: not)")
    ap.add_argument("--expect", type=float, help="theta(T) [rad] at the first rtol to check besides blindgrasp run's")
    args = ap.parse_args(argv)
    import os
    t0 = time.perf_counter()
    from blindgrasp.scenario import Scenario
    sc = Scenario.load(args.scenario).problem().solver
    ratio_atol = sc.abstol / sc.reltol
    out = []
    for rtol in args.rtol:
        out += level(args.scenario, rtol, ratio_atol, args.stop, args.pairs, args.expect, not args.no_driver,
                     args.breakdown)
    print("checked: theta(t) of every anchor run = blindgrasp run's at every sample, theta(T) of every run timed "
          "(to the run's steps x (reltol |theta| + abstol))")
    print("\n".join(out))
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())} (2 cores); "
          f"benchmark took {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
