"""SoftTip3D: planar reduction to SoftTip, the energy identity, rolling kinematics and Baumgarte decay,
the spin options (free / viscous / locked), separation and re-contact events, bad input."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from blindgrasp.components import COMPONENT_TYPES, ModelError, RigidObject3D, SoftTip, SoftTip3D, System
from blindgrasp.components.component import Component
from blindgrasp.components.frames3d import E_Y, flat, planar, skew, unflat
from blindgrasp.components.parameters import finite, positive
from blindgrasp.components.ports import Frame3D
from blindgrasp.solver import Simulator, SolverOptions, algebraic_state

R_TIP, K, C, ALPHA, G = 0.01, 3e5, 1000.0, 50.0, 9.81
RNG = np.random.default_rng(20261216)


# -- helpers: expressions of a tip alone -----------------------------------------------------------
def defined(comp: Component, var):
    """The expression comp defines for the port variable `var`."""
    for v, e in comp.definitions:
        if v is var:
            return e
    raise KeyError(var)


def residuals(comp: Component):
    return [e for e, _ in comp.equations]


def rot(axis_angle) -> np.ndarray:
    """exp(skew(axis_angle)) (Rodrigues)."""
    th = np.linalg.norm(axis_angle)
    if th == 0:
        return np.eye(3)
    k = np.asarray(axis_angle) / th
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * Kx + (1 - math.cos(th)) * Kx @ Kx


def face_states(tip):
    """The symbols of the tip's off_face and edge_energy states."""
    return [v.symbol for v, _ in tip.states if v.name in (f"{tip.name}.off_face", f"{tip.name}.edge_energy")]


def tip3d_function(tip: SoftTip3D, outputs):
    """(frame_a values, frame_b values, lambda, lambda_spin, separated) -> the tip's expressions,
    on its face (off_face = 0)."""
    a, b = tip.ports["frame_a"], tip.ports["frame_b"]
    args = [getattr(p, v) for p in (a, b) for v in ("r", "R", "v", "w", "a", "dw")]
    args += [tip.algebraics[0].symbol, tip.algebraics[1].symbol if tip.spin == "locked" else ca.SX.sym("unused")]
    args += [tip.states[0][0].symbol]
    on_face = [ca.substitute(tip.numeric(e), ca.vertcat(*face_states(tip)), ca.DM.zeros(2)) for e in outputs]
    return ca.Function("tip", args, on_face)


def random_frames(dx_range=(-2e-3, 3e-3)):
    """Random poses (the tip centre at distance r - dx off the surface), velocities, accelerations."""
    Rb = rot(RNG.normal(size=3) * 2)
    rb = RNG.normal(size=3) * 0.05
    dx = RNG.uniform(*dx_range)
    ra = rb + (R_TIP - dx) * Rb[:, 0] + RNG.normal(size=3) * 0.01 * np.array([0, 1, 1]) @ Rb.T
    a = dict(r=ra, R=rot(RNG.normal(size=3) * 2), v=RNG.normal(size=3) * 0.1, w=RNG.normal(size=3),
             a=RNG.normal(size=3), dw=RNG.normal(size=3) * 10)
    b = dict(r=rb, R=Rb, v=RNG.normal(size=3) * 0.1, w=RNG.normal(size=3), a=RNG.normal(size=3),
             dw=RNG.normal(size=3) * 10)
    return a, b


def frame_args(a, b):
    out = []
    for fr in (a, b):
        out += [fr["r"], np.asarray(fr["R"]).T.ravel(), fr["v"], fr["w"], fr["a"], fr["dw"]]   # R column by column
    return out


def moved(fr, h):
    """The frame after time h along its motion (r' = v, R' = skew(w) R, v' = a, w' = dw)."""
    return dict(r=fr["r"] + h * fr["v"] + 0.5 * h * h * fr["a"], R=rot(h * fr["w"] + 0.5 * h * h * fr["dw"]) @ fr["R"],
                v=fr["v"] + h * fr["a"], w=fr["w"] + h * fr["dw"], a=fr["a"], dw=fr["dw"])


# -- planar reduction ----------------------------------------------------------------------------
@pytest.mark.parametrize("law, k", [("paper", 3e5), ("hertz", 1.3e4), ("linear", 550.0)])
@pytest.mark.parametrize("spin", ["viscous", "free", "locked"])
def test_planar_motion_gives_the_2d_tip(law, k, spin):
    """Frames moving in z = 0 (R = planar(phi), w = (0, 0, -phi')): dx, dx', f, lambda_Y = lambda,
    the rolling residual, the forces and moments embedded ((0, 0, -m)), energy and dissipation equal
    SoftTip's at random states; lambda_Z's residual, slip_Z and the spin vanish."""
    t2 = SoftTip("t", r=R_TIP, k=k, c=C, alpha=ALPHA, law=law)
    t3 = SoftTip3D("t", r=R_TIP, k=k, c=C, alpha=ALPHA, law=law, spin=spin)
    a2, b2 = t2.ports["frame_a"], t2.ports["frame_b"]
    a3, b3 = t3.ports["frame_a"], t3.ports["frame_b"]
    lam2, sep2 = t2.algebraics[0].symbol, t2.states[0][0].symbol
    old, new = [], []
    for p3, p2 in ((a3, a2), (b3, b2)):
        old += [p3.r, p3.R, p3.v, p3.w, p3.a, p3.dw]
        new += [ca.vertcat(p2.r, 0), flat(planar(p2.phi)), ca.vertcat(p2.v, 0), ca.vertcat(0, 0, -p2.w),
                ca.vertcat(p2.a, 0), ca.vertcat(0, 0, -p2.dw)]
    old += [t3.algebraics[0].symbol, t3.states[0][0].symbol, *face_states(t3)]
    new += [ca.vertcat(lam2, 0), sep2, *face_states(t2)]
    if spin == "locked":                    # no spin in planar motion: its residual vanishes (below), so m_n = 0
        old.append(t3.algebraics[1].symbol)
        new.append(ca.SX(0))

    def embed(e):
        return ca.substitute([t3.numeric(e)], old, new)[0]

    def o2(key):
        return t2.numeric(t2.observed[f"t.{key}"])

    def o3(key):
        return embed(t3.observed[f"t.{key}"])

    res3 = [embed(e) for e in residuals(t3)]
    pairs = [(o3("dx"), o2("dx")), (o3("dxd"), o2("dxd")), (o3("f"), o2("f")), (o3("slip_Y"), o2("slip")),
             (o3("lambda_Y"), lam2), (o3("slip_Z"), 0), (o3("spin"), 0), (o3("spin_moment"), 0),
             (res3[0][0], t2.numeric(residuals(t2)[0])), (res3[0][1], 0),
             (embed(defined(t3, a3.f)), ca.vertcat(t2.numeric(defined(t2, a2.f)), 0)),
             (embed(defined(t3, b3.f)), ca.vertcat(t2.numeric(defined(t2, b2.f)), 0)),
             (embed(defined(t3, a3.t)), ca.vertcat(0, 0, -t2.numeric(defined(t2, a2.t)))),
             (embed(defined(t3, b3.t)), ca.vertcat(0, 0, -t2.numeric(defined(t2, b2.t)))),
             (embed(t3.energy), t2.numeric(t2.energy)), (embed(t3.dissipation), t2.numeric(t2.dissipation)),
             (o3("contact"), ca.vertcat(o2("contact"), 0)), (o3("Y"), o2("Y")), (o3("Z"), 0),
             (o3("elastic_energy"), o2("elastic_energy"))]
    if spin == "locked":
        pairs.append((res3[1], 0))
    args = [a2.r, a2.phi, a2.v, a2.w, a2.a, a2.dw, b2.r, b2.phi, b2.v, b2.w, b2.a, b2.dw, lam2, sep2,
            *face_states(t2)]
    F = ca.Function("diff", args, [ca.vertcat(*[ca.vertcat(x) - ca.vertcat(y) for x, y in pairs]),
                                   ca.vertcat(*[ca.vertcat(y) for _, y in pairs])])
    touching = 0
    for _ in range(40):
        phib, rb = RNG.uniform(-np.pi, np.pi), RNG.normal(size=2) * 0.05
        dx = RNG.uniform(-2e-3, 3e-3)
        n, t = np.array([np.cos(phib), -np.sin(phib)]), np.array([np.sin(phib), np.cos(phib)])
        ra = rb + (R_TIP - dx) * n + RNG.normal() * 0.01 * t
        vals = [ra, RNG.uniform(-3, 3), RNG.normal(size=2) * 0.1, RNG.normal(), RNG.normal(size=2), RNG.normal() * 10,
                rb, phib, RNG.normal(size=2) * 0.1, RNG.normal(), RNG.normal(size=2), RNG.normal() * 10,
                RNG.normal(), float(RNG.integers(0, 2)), float(RNG.random() < 0.2), RNG.uniform(0, 1e-3)]
        diff, ref = (np.array(v).ravel() for v in F(*vals))
        assert np.all(np.abs(diff) <= 1e-12 * (1 + np.abs(ref))), diff
        touching += dx > 0 and vals[-3] == 0 and vals[-2] == 0
    assert touching >= 5           # the contact branch was exercised, not only the separated one


# -- the energy identity -------------------------------------------------------------------------
@pytest.mark.parametrize("law, k", [("paper", 3e5), ("hertz", 1.3e4), ("linear", 550.0)])
@pytest.mark.parametrize("spin", ["viscous", "free", "locked"])
def test_power_through_the_frames_is_stored_plus_dissipated(law, k, spin):
    """For random frame motions in space: a.f.v_a + a.t.w_a + b.f.v_b + b.t.w_b = dE/dt (central
    difference of the stored energy along the motion) + dissipation; the dissipation without the
    constraint forces' power (-lambda.s, and -m_n omega_n when locked) is c dx dx'^2 (while f is not
    clipped) + c_spin r dx^2 omega_n^2 (viscous), never negative."""
    tip = SoftTip3D("t", r=R_TIP, k=k, c=C, alpha=ALPHA, law=law, spin=spin)
    a, b = tip.ports["frame_a"], tip.ports["frame_b"]
    o = tip.observed
    power = sum(ca.dot(defined(tip, p.f), p.v) + ca.dot(defined(tip, p.t), p.w) for p in (a, b))
    lam = tip.algebraics[0].symbol
    constraint_power = -ca.dot(lam, o["t.slip"]) - (o["t.spin_moment"] * o["t.spin"] if spin == "locked" else 0)
    F = tip3d_function(tip, [power, tip.energy, tip.dissipation, tip.dissipation - constraint_power,
                             o["t.dx"], o["t.dxd"], o["t.f"], o["t.spin"]])
    h, checked = 1e-6, 0
    for _ in range(60):
        fa, fb = random_frames()
        lam_v, lam_n = RNG.normal(size=2), RNG.normal() * 1e-3
        P, _, D, D_material, dx, dxd, f, spin_rate = (float(v) for v in F(*frame_args(fa, fb), lam_v, lam_n, 0))
        E_plus = float(F(*frame_args(moved(fa, h), moved(fb, h)), lam_v, lam_n, 0)[1])
        E_minus = float(F(*frame_args(moved(fa, -h), moved(fb, -h)), lam_v, lam_n, 0)[1])
        dEdt = (E_plus - E_minus) / (2 * h)
        assert P == pytest.approx(dEdt + D, rel=1e-6, abs=1e-9 * (abs(P) + abs(D) + 1e-6))
        assert D_material >= 0
        expected = 0.0
        if dx > 0:
            if f > 0:
                expected += C * dx * dxd ** 2
            else:                                   # clipped: f = 0, the viscous term pulls k dx^n out
                expected += -k * dx ** {"paper": 2, "hertz": 1.5, "linear": 1}[law] * dxd
            if spin == "viscous":
                expected += C * R_TIP * dx ** 2 * spin_rate ** 2
            checked += 1
        assert D_material == pytest.approx(expected, rel=1e-9, abs=1e-15)
    assert checked >= 10


# -- rolling kinematics ----------------------------------------------------------------------------
@pytest.mark.parametrize("spin", ["viscous", "locked"])
def test_constraint_rates_match_finite_differences(spin):
    """dx' is d/dt dx, and the rolling residual s' + alpha s (the locked one omega_n' + alpha omega_n)
    holds d/dt of s (omega_n) along random motions: central differences to 1e-6."""
    tip = SoftTip3D("t", r=R_TIP, k=K, c=C, alpha=ALPHA, spin=spin)
    o = tip.observed
    res = residuals(tip)
    outs = [o["t.dx"], o["t.dxd"], o["t.slip"], res[0] - ALPHA * o["t.slip"]]
    if spin == "locked":
        outs += [o["t.spin"], res[1] - ALPHA * o["t.spin"]]
    F = tip3d_function(tip, outs)
    h = 1e-5
    for _ in range(30):
        fa, fb = random_frames()
        now = [np.array(v).ravel() for v in F(*frame_args(fa, fb), [0, 0], 0, 0)]
        plus = [np.array(v).ravel() for v in F(*frame_args(moved(fa, h), moved(fb, h)), [0, 0], 0, 0)]
        minus = [np.array(v).ravel() for v in F(*frame_args(moved(fa, -h), moved(fb, -h)), [0, 0], 0, 0)]

        def fd(k):
            return (plus[k] - minus[k]) / (2 * h)
        np.testing.assert_allclose(now[1], fd(0), rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(now[3], fd(2), rtol=1e-6, atol=1e-8)
        if spin == "locked":
            np.testing.assert_allclose(now[5], fd(4), rtol=1e-6, atol=1e-8)


def test_contact_centre_and_its_velocity():
    """The contact centre is the foot of the normal from the tip centre on the surface (eq. 2), on
    the surface plane, and s is the relative velocity there of the two bodies' material points."""
    tip = SoftTip3D("t", r=R_TIP, k=K, c=C)
    o = tip.observed
    F = tip3d_function(tip, [o["t.contact"], o["t.slip"], o["t.normal"], o["t.tangent_Y"], o["t.tangent_Z"]])
    for _ in range(10):
        fa, fb = random_frames()
        cp, s, n, tY, tZ = (np.array(v).ravel() for v in F(*frame_args(fa, fb), [0, 0], 0, 0))
        assert np.dot(cp - fb["r"], n) == pytest.approx(0, abs=1e-15)            # on the surface
        assert np.linalg.norm(np.cross(fa["r"] - cp, n)) < 1e-15                # on the normal through x_0
        va = fa["v"] + np.cross(fa["w"], cp - fa["r"])
        vb = fb["v"] + np.cross(fb["w"], cp - fb["r"])
        np.testing.assert_allclose(s, [np.dot(va - vb, tY), np.dot(va - vb, tZ)], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(np.column_stack([n, tY, tZ]), fb["R"], atol=1e-15)


# -- the moment about the normal ---------------------------------------------------------------------
@pytest.mark.parametrize("spin", ["viscous", "free", "locked"])
def test_moment_about_the_normal_at_the_contact_centre(spin):
    """The finger gets, about the contact centre, only the couple m_n n: 0 (free), -c_spin r dx^2
    omega_n (viscous), the multiplier (locked); the surface gets the opposite (action = reaction)."""
    tip = SoftTip3D("t", r=R_TIP, k=K, c=C, spin=spin, **({"c_spin": 700.0} if spin == "viscous" else {}))
    a, b = tip.ports["frame_a"], tip.ports["frame_b"]
    cp = tip.observed["t.contact"]
    # finger: -a.f at r_a and -a.t about r_a; object: -b.f at r_b and -b.t about r_b
    on_finger = -defined(tip, a.t) + ca.cross(a.r - cp, -defined(tip, a.f))
    on_object = -defined(tip, b.t) + ca.cross(b.r - cp, -defined(tip, b.f))
    o = tip.observed
    F = tip3d_function(tip, [on_finger, on_object, o["t.normal"], o["t.dx"], o["t.spin"],
                             -defined(tip, a.f) - defined(tip, b.f)])
    for _ in range(20):
        fa, fb = random_frames(dx_range=(1e-4, 3e-3))
        lam_n = RNG.normal() * 1e-2
        mf, mo, n, dx, w_n, total = (np.array(v).ravel() for v in F(*frame_args(fa, fb), RNG.normal(size=2), lam_n, 0))
        expected = {"free": 0.0, "viscous": -700.0 * R_TIP * dx[0] ** 2 * w_n[0], "locked": lam_n}[spin]
        np.testing.assert_allclose(mf, expected * n, atol=1e-14)
        np.testing.assert_allclose(mo, -mf, atol=1e-14)
        np.testing.assert_allclose(total, 0, atol=1e-14)
        assert abs(w_n[0]) > 1e-3          # the frames do spin relative to each other


# -- a ball on a floor: the tip in a running DAE ----------------------------------------------------
class Ball(Component):
    """A rigid ball (isotropic inertia I about its centre = frame) under gravity, with an applied
    moment `torque`. States x, R (9), v, w; algebraic acc, dw."""

    type_name = "Ball"

    def __init__(self, name, m, I, g=G, torque=(0.0, 0.0, 0.0)):
        super().__init__(name)
        m = self.parameter("m", m, "kg", "mass", positive)
        I = self.parameter("I", I, "kg.m2", "moment of inertia about the centre", positive)
        g = self.parameter("g", g, "m/s2", "gravity along +y", finite)
        tau = self.parameter("torque", list(torque), "N.m", "applied moment", finite, 3)
        fr = self.port(Frame3D, "frame")
        x, R = self.state("x", 3, "m", "centre"), self.state("R", 9, "1", "orientation")
        v, w = self.state("v", 3, "m/s", "velocity"), self.state("w", 3, "rad/s", "angular velocity")
        acc, dw = self.algebraic("acc", 3, "m/s2", "acceleration"), self.algebraic("dw", 3, "rad/s2", "")
        self.der(x, v)
        self.der(R, flat(skew(w) @ unflat(R)))
        self.der(v, acc)
        self.der(w, dw)
        for var, e in ((fr.r, x), (fr.R, R), (fr.v, v), (fr.w, w), (fr.a, acc), (fr.dw, dw)):
            self.define(var, e)
        self.equation(m * acc - m * g * E_Y - fr.f, "Newton")
        self.equation(I * dw - fr.t - tau, "Euler (isotropic inertia: no gyroscopic term)")
        self.energy = 0.5 * m * ca.dot(v, v) + 0.5 * I * ca.dot(w, w) - m * g * x[1]
        self.power_in = ca.dot(tau, w)


class FixedFrame(Component):
    """A fixed frame at r with axes R."""

    type_name = "FixedFrame"

    def __init__(self, name, r, R=np.eye(3)):
        super().__init__(name)
        fr = self.port(Frame3D, "frame")
        zero = ca.DM.zeros(3)
        for var, e in ((fr.r, ca.DM(r)), (fr.R, flat(ca.DM(R))), (fr.v, zero), (fr.w, zero), (fr.a, zero),
                       (fr.dw, zero)):
            self.define(var, e)


M_BALL = 0.1
I_BALL = 0.4 * M_BALL * R_TIP ** 2
DX0 = (M_BALL * G / K) ** 0.5                          # the ball's weight on the paper law
FLOOR = planar(np.pi / 2).full() @ rot([0.7, 0, 0])    # the floor's axes: normal up (-y), tangents turned about it


class BallOnFloor:
    """One flattened ball-tip-floor system per spin option; runs from chosen initial velocities."""

    def __init__(self, spin, c=C, **tip):
        s = System("ball")
        s.add(Ball("ball", M_BALL, I_BALL))
        s.add(SoftTip3D("tip", r=R_TIP, k=K, c=c, alpha=ALPHA, spin=spin, **tip))
        s.add(FixedFrame("floor", [0.0, 0.0, 0.0], FLOOR))
        s.connect("ball.frame", "tip.frame_a")
        s.connect("tip.frame_b", "floor.frame")
        self.flat = s.flatten()
        obs = {k: v for k, v in self.flat.observed.items()
               if k not in self.flat.x_names and k not in self.flat.z_names and k.startswith("tip.")}
        self.sim = Simulator(self.flat, SolverOptions(), {"E": self.flat.energy, **obs})

    def run(self, v0=(0, 0, 0), w0=(0, 0, 0), dx0=DX0, torque=(0, 0, 0), T=0.4, N=401, balance=1e-10, **kw):
        fl = self.flat
        x0 = np.zeros(len(fl.x_names))
        ix = {n: i for i, n in enumerate(fl.x_names)}
        centre = (R_TIP - dx0) * FLOOR[:, 0]
        for j in range(3):
            x0[ix[f"ball.x[{j + 1}]"]], x0[ix[f"ball.v[{j + 1}]"]], x0[ix[f"ball.w[{j + 1}]"]] = centre[j], v0[j], w0[j]
        x0[[ix[f"ball.R[{j + 1}]"] for j in range(9)]] = np.eye(3).ravel()
        p = np.array(fl.p_values, float)
        for j in range(3):
            p[fl.p_index(f"ball.torque[{j + 1}]")] = torque[j]
        res = self.sim.run(x0, algebraic_state(fl, x0, p), p, T, N, **kw)
        assert res.status == "ok", res.message
        W = res["E"] - res["E"][0] + res["dissipated"] - res["work_in"]
        assert np.max(np.abs(W)) < balance * M_BALL * G * R_TIP      # energy balance
        assert np.all(np.diff(res["dissipated"]) >= -1e-15)
        return res


@pytest.fixture(scope="module")
def viscous():
    return BallOnFloor("viscous")


def vec(res, name):
    return np.column_stack([res[f"{name}[{j}]"] for j in (1, 2, 3)])


def test_initial_slip_decays_at_alpha_and_the_ball_rolls_on(viscous):
    """A ball launched sliding (no spin) along both tangents: s(t) = s(0) e^(-alpha t) in both
    directions (Baumgarte, CSM), then it rolls at v0 rho^2/(rho^2 + I/m), rho = r - dx (angular
    momentum about the contact centre is kept: the contact force passes through it)."""
    tY, tZ = FLOOR[:, 1], FLOOR[:, 2]
    v0 = 0.03 * tY - 0.02 * tZ
    res = viscous.run(v0=v0, T=0.4, N=201)
    s0 = np.array([0.03, -0.02])
    decay = np.exp(-ALPHA * res.time)
    for k, key in enumerate(("tip.slip_Y", "tip.slip_Z")):
        np.testing.assert_allclose(res[key], s0[k] * decay, rtol=1e-6, atol=1e-8 * 0.03)
    rho2 = (R_TIP - DX0) ** 2
    v_end = vec(res, "ball.v")[-1]
    np.testing.assert_allclose(v_end, v0 * rho2 / (rho2 + I_BALL / M_BALL), rtol=1e-7, atol=1e-12)
    rolls = np.cross(vec(res, "ball.w")[-1], (R_TIP - DX0) * FLOOR[:, 0])        # w x (x_0 - c)
    np.testing.assert_allclose(v_end, rolls, rtol=1e-7, atol=1e-12)
    assert res["tip.friction_ratio"][0] > 0          # the constraint force did the work
    assert res["dissipated"][-1] > 0


def test_rolling_ball_keeps_rolling(viscous):
    """Started rolling (v = w x (x_0 - c)): no slip, no tangential force, constant velocity."""
    v0 = 0.05 * FLOOR[:, 2]
    w0 = np.cross((R_TIP - DX0) * FLOOR[:, 0], v0) / (R_TIP - DX0) ** 2     # v0 = w0 x (x_0 - c)
    res = viscous.run(v0=v0, w0=w0)
    assert np.max(np.abs(res["tip.slip_Y"])) < 1e-12 and np.max(np.abs(res["tip.slip_Z"])) < 1e-12
    assert np.max(np.abs(res["tip.lambda_Y"])) < 1e-9 and np.max(np.abs(res["tip.lambda_Z"])) < 1e-9
    np.testing.assert_allclose(vec(res, "ball.v"), np.tile(v0, (len(res.time), 1)), atol=1e-10)


def test_viscous_spin_decays_at_c_spin_r_dx2_over_I(viscous):
    """Spinning about the normal at rest: omega_n = omega_0 exp(-c_spin r dx^2 t / I) (c_spin = c),
    the kinetic energy going into the tip's dissipation (checked in run())."""
    res = viscous.run(w0=3.0 * FLOOR[:, 0])
    rate = C * R_TIP * DX0 ** 2 / I_BALL
    np.testing.assert_allclose(res["tip.spin"], 3.0 * np.exp(-rate * res.time), rtol=1e-6)
    np.testing.assert_allclose(res["tip.spin_moment"], -C * R_TIP * DX0 ** 2 * res["tip.spin"], rtol=1e-6)
    assert res["dissipated"][-1] == pytest.approx(0.5 * I_BALL * 9.0 * (1 - np.exp(-2 * rate * 0.4)), rel=1e-6)


def test_free_spin_keeps_spinning_and_a_torque_spins_it_up():
    """spin: free transmits no moment about n: a ball spins on forever, and an applied moment tau
    about n accelerates it at tau / I."""
    free = BallOnFloor("free")
    res = free.run(w0=3.0 * FLOOR[:, 0], T=0.2, N=21)
    np.testing.assert_allclose(res["tip.spin"], 3.0, rtol=1e-12)
    assert np.max(np.abs(res["dissipated"])) < 1e-14
    res = free.run(torque=1e-4 * FLOOR[:, 0], T=0.2, N=21)
    np.testing.assert_allclose(res["tip.spin"], 1e-4 / I_BALL * res.time, rtol=1e-9, atol=1e-12)


def test_locked_spin_holds_and_decays_at_alpha():
    """spin: locked holds omega_n = 0 against an applied moment about n (its multiplier takes it:
    m_n = -tau); an initial spin decays at the Baumgarte rate alpha."""
    locked = BallOnFloor("locked")
    tau = 1e-4
    res = locked.run(torque=tau * FLOOR[:, 0], T=0.2, N=21)
    assert np.max(np.abs(res["tip.spin"])) < 1e-12
    np.testing.assert_allclose(res["tip.spin_moment"], -tau, rtol=1e-9)
    res = locked.run(w0=3.0 * FLOOR[:, 0], T=0.1, N=101)
    np.testing.assert_allclose(res["tip.spin"], 3.0 * np.exp(-ALPHA * res.time), rtol=1e-6, atol=1e-11)


def test_drop_bounce_separation_and_recontact_events():
    """A ball dropped from a height d above touching (c = 0: no loss): it starts separated, touches
    at sqrt(2 d / g), leaves again with the speed it arrived with (dx = 0 both times: no force,
    no impulse), and touches again 2 sqrt(2 d / g) later; the events are located to 1e-8 s."""
    ball = BallOnFloor("viscous", c=0.0)
    d = 2e-3
    res = ball.run(dx0=-d, T=0.12, N=601, balance=1e-8, on_contact_loss="continue")   # across 3 events
    fall = math.sqrt(2 * d / G)
    ev = [(e["time"], e["before"], e["after"]) for e in res.events]
    assert [(b, a) for _, b, a in ev[:3]] == [("separated", "rolling"), ("rolling", "separated"),
                                               ("separated", "rolling")]
    assert ev[0][0] == pytest.approx(fall, abs=1e-8)
    assert ev[2][0] - ev[1][0] == pytest.approx(2 * fall, abs=1e-8)
    assert res.stats["contacts"]["tip"]["mode_at_start"] == "separated"
    apex = res["tip.dx"][(res.time > ev[1][0]) & (res.time < ev[2][0])].min()
    assert apex == pytest.approx(-d, rel=1e-3)               # the grid sample nearest the apex


# -- bad input ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("kw, words", [
    ({"contact": "coulomb"}, ["'tip7' (SoftTip3D)", "coulomb", "needs parameter 'mu_s'"]),
    ({"contact": "sticky"}, ["'tip7' (SoftTip3D)", "'contact'", "'sticky'", "rolling, coulomb"]),
    ({"spin": "twist"}, ["'tip7' (SoftTip3D)", "'spin'", "'twist'", "viscous, free, locked"]),
    ({"spin": "free", "c_spin": 10.0}, ["'tip7' (SoftTip3D)", "'c_spin'", "spin: viscous only"]),
    ({"c_spin": -1.0}, ["'tip7'", "'c_spin'", ">= 0"]),
    ({"law": "cubic"}, ["'tip7' (SoftTip3D)", "'law'", "paper, hertz, linear"]),
    ({"k": 0.0}, ["'tip7'", "'k'", "> 0"]),
])
def test_bad_input_names_the_tip_and_the_parameter(kw, words):
    args = {"r": R_TIP, "k": K, "c": C, **kw}
    with pytest.raises(ModelError) as err:
        SoftTip3D("tip7", **args)
    for w in words:
        assert w in str(err.value)


def test_registered_and_structural():
    """The scenario loader finds the type; law, contact and spin are structural words; a viscous tip's
    c_spin defaults to its c (the same material)."""
    assert COMPONENT_TYPES["SoftTip3D"] is SoftTip3D
    assert set(SoftTip3D.structural) == {"law", "contact", "spin"}
    tip = SoftTip3D("t", r=R_TIP, k=K, c=123.0)
    assert tip.spin == "viscous" and tip.value("c_spin") == 123.0
    assert "c_spin" not in SoftTip3D("t", r=R_TIP, k=K, c=123.0, spin="locked").parameters


# -- why the spin matters: a plate (RigidObject3D) pinched between two fixed tips --------------------
# a 5 x 40 x 40 mm plate of 10 g; contacts ABOVE its mass centre, each tip pressed by PRESS
M_PLATE, I_PLATE, L_PLATE, ABOVE, PRESS = 0.01, (2.667e-6, 1.354e-6, 1.354e-6), 0.0025, 0.005, 1e-3


def pinched_plate(spins, theta_rate0=2.0, T=1.0, N=201):
    """The plate between two fixed tip centres ABOVE the mass centre, pressed by PRESS each (tip i's
    spin option spins[i - 1]), started swinging about the line through the contacts at
    theta' = theta_rate0. -> (time, theta, result)."""
    s = System("pinch")
    s.add(RigidObject3D("plate", M_PLATE, list(I_PLATE), L_PLATE, L_PLATE, h=0.04, depth=0.04))
    for i, side in ((1, -1), (2, 1)):
        s.add(FixedFrame(f"centre{i}", [side * (L_PLATE + R_TIP - PRESS), -ABOVE, 0.0]))
        s.add(SoftTip3D(f"tip{i}", r=R_TIP, k=K, c=C, alpha=ALPHA, spin=spins[i - 1]))
        s.connect(f"centre{i}.frame", f"tip{i}.frame_a")
        s.connect(f"tip{i}.frame_b", f"plate.surface{i}")
    fl = s.flatten()
    ix = {n: k for k, n in enumerate(fl.x_names)}
    x0 = np.zeros(len(fl.x_names))
    x0[ix["plate.quat[1]"]] = 1.0
    x0[ix["plate.w[1]"]] = theta_rate0
    x0[ix["plate.v[3]"]] = ABOVE * theta_rate0        # w x (centre - contact line): rolls, no slip
    sim = Simulator(fl, SolverOptions(), {"E": fl.energy, **{f"R{j}": fl.expr(f"plate.R[{j}]") for j in (5, 6)}})
    res = sim.run(x0, algebraic_state(fl, x0, fl.p_values), fl.p_values, T, N)
    assert res.status == "ok", res.message
    theta = np.arctan2(res["R6"], res["R5"])                       # rotation about x: R[2,1], R[1,1]
    return res.time, theta, res


def pendulum(xi, theta_rate0, t):
    """The plate as a pendulum about the contact line: J theta'' = -m g e sin theta - 2 xi theta'."""
    from scipy.integrate import solve_ivp
    J = I_PLATE[0] + M_PLATE * ABOVE ** 2
    sol = solve_ivp(lambda _, y: [y[1], (-M_PLATE * G * ABOVE * math.sin(y[0]) - 2 * xi * y[1]) / J],
                    (0, t[-1]), [0.0, theta_rate0], t_eval=t, rtol=1e-12, atol=1e-14)
    return sol.y[0]


@pytest.mark.parametrize("spin", ["free", "viscous"])
def test_pinched_plate_swings_about_the_contact_line_as_a_pendulum(spin):
    """Rolling forbids no turn about the line through both contacts (its material points there do not
    move): with spin free the plate is an undamped pendulum about it (nothing dissipates), with spin
    viscous a damped one, damping 2 c r dx^2 (both tips). The 3-D model equals the pendulum ODE."""
    t, theta, res = pinched_plate((spin, spin))
    xi = C * R_TIP * PRESS ** 2 if spin == "viscous" else 0.0
    np.testing.assert_allclose(theta, pendulum(xi, 2.0, t), atol=2e-8)
    swing = 0.5 * (I_PLATE[0] + M_PLATE * ABOVE ** 2) * 2.0 ** 2          # its kinetic energy at t = 0
    if spin == "free":          # only the Baumgarte residue of the rolling constraints
        assert np.max(np.abs(res["dissipated"])) < 1e-7 * swing
        assert np.max(np.abs(theta[t > 0.8])) > 0.9 * np.max(np.abs(theta))
    else:
        assert np.max(np.abs(theta[t > 0.8])) < 0.15 * np.max(np.abs(theta))
        assert res["dissipated"][-1] > 0.9 * swing
    W = res["E"] - res["E"][0] + res["dissipated"]
    assert np.max(np.abs(W)) < 1e-6 * swing                            # IDAS tolerance


def test_pinched_plate_cannot_swing_with_locked_spin():
    """spin: locked at one tip (at both the two spin constraints would be one: only the sum of the
    two moments about the contact line is determined): the swing rate decays at alpha
    (theta' = theta'_0 e^(-alpha t)), the plate stops at theta'_0 / alpha."""
    t, theta, res = pinched_plate(("locked", "free"), T=0.2, N=101)
    np.testing.assert_allclose(theta, 2.0 / ALPHA * (1 - np.exp(-ALPHA * t)), atol=1e-8)


def test_locked_spin_at_both_tips_of_one_contact_line_is_redundant():
    """Two locked tips holding one plate between fixed centres state the same constraint twice
    (omega_x = 0): the multipliers are not determined, and the consistent initialisation says so."""
    from blindgrasp.components import InitializationError
    with pytest.raises(InitializationError, match="singular"):
        pinched_plate(("locked", "locked"), T=0.01, N=2)
