"""BlindGraspController3D: the 3-D blind-grasp law, eqs. (52)-(56).

* planar reduction: with the base joint at rest (q_20 = q_20' = 0) and gravity compensated, the
  planar joints get exactly the 2-D law's torques (eq. 18) for the same planar fingers, and the base
  joint none (J_20 = e_y x (x_02 - O') has only a z part, x_01 - x_02 has none);
* the law is damping plus the negative gradient of one potential V(q) (what makes the closed-loop
  energy non-increasing, eq. 30 in 3-D): symmetric stiffness, and -dV/dq of the potential written out;
* the estimators start at their initial values and integrate joint motion (eqs. 53, 54, 56);
* in closed loop with two SpatialFingers (tips free), W = K + P + V falls exactly by the damping
  losses (eq. 30 without the object), with the base joint turning; started in the plane, the loop
  stays in it and its joint trajectories are the 2-D loop's;
* the exported FMU (FMI 2 and 3) equals the symbolic law to 1e-12 over 1000 random states, its
  directional derivatives du/dy too; `blindgrasp export-controller` exports a 3-D scenario's law;
* bad input is refused with a ModelError that says what was expected.
"""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml
from fmpy import extract
from fmpy.model_description import read_model_description
from fmpy.validation import validate_fmu
from scipy.integrate import cumulative_simpson

from blindgrasp.components import (BlindGraspController, BlindGraspController3D, FreeFrame, FreeFrame3D, ModelError,
                                   PlanarFinger, SoftTip3D, SpatialFinger, System)
from blindgrasp.components import kinematics as kin2
from blindgrasp.components import kinematics3d as kin3
from blindgrasp.fmu.controller import controller_of, controller_spec
from blindgrasp.errors import ScenarioError
from blindgrasp.fmu.export import export_function
from blindgrasp.scenario import Scenario
from blindgrasp.solver.initialize import algebraic_state
from blindgrasp.solver.simulate import SolverOptions, Simulator
from fmi_instance import FmiInstance
from test_controller_fmu import assert_matches_law
from cli_inprocess import blindgrasp

# Two fingers with unequal everything (an index mix-up shows): finger 1 planar (2 links), finger 2
# with the base joint q_20 and 2 planar links, mirrored (handedness -1), at O' = (L, 0, 0).
F1 = dict(lengths=[0.065, 0.039], masses=[0.045, 0.025], com=[0.5, 0.4], base=[0.0, 0.0, 0.0], handedness=1)
F2 = dict(lengths=[0.060, 0.050], masses=[0.045, 0.035], com=[0.45, 0.55], base=[0.063, 0.0, 0.0], handedness=-1)
GAINS = dict(f_d=0.7, c=[0.006, 0.004], gamma_M=0.01, gamma_N=[0.001, 0.002], M_hat0=0.012, g=9.81,
             radii=[0.010, 0.020])
GAINS3 = dict(GAINS, c_q20=0.005, gamma_N0=0.003)


# (I_X, I_Y, I_Z) of Table III: its I_xx, about the link axis, is our I_Y
I_XYZ = [[1.613e-5, 5.625e-7, 1.613e-5], [1.254e-5, 4.375e-7, 1.254e-5]]


def spatial_finger(name, f, base_joint=False):
    return SpatialFinger(name, f["lengths"], f["masses"], I_XYZ, base=f["base"], com=f["com"],
                         handedness=f["handedness"], base_joint=base_joint, base_inertia=2e-6 if base_joint else 0.0)


def spatial_fingers(base_joint2=True):
    return spatial_finger("finger1", F1), spatial_finger("finger2", F2, base_joint2)


def planar_fingers():
    strip = lambda f: dict(lengths=f["lengths"], masses=f["masses"], com=f["com"], base=f["base"][:2],
                           handedness=f["handedness"], inertias=[I[2] for I in I_XYZ])     # I = I_Z
    return PlanarFinger("finger1", **strip(F1)), PlanarFinger("finger2", **strip(F2))


def law3d(gravity_compensation=True, base_joint2=True, **gains):
    return BlindGraspController3D("ctrl", list(spatial_fingers(base_joint2)), **{**GAINS3, **gains},
                                  gravity_compensation=gravity_compensation)


def evaluate(ctrl, y, c, p=None):
    return np.array(ctrl.law(y, ctrl.parameter_vector() if p is None else p, c)).ravel()


# ---------------------------------------------------------------- planar reduction

@pytest.mark.parametrize("base_joint2", [True, False], ids=["base_joint", "no_base_joint"])
def test_planar_reduction_equals_the_2d_law(base_joint2):
    """q_20 = q_20' = 0 (q_20(0) = 0): planar torques = eq. (18), base torque = 0, at random states."""
    law2 = BlindGraspController("ctrl", list(planar_fingers()), **GAINS)
    law3 = law3d(gravity_compensation=True, base_joint2=base_joint2)
    rng = np.random.default_rng(52)
    b = int(base_joint2)
    for _ in range(200):
        q1, qd1, q2, qd2, q10, q20 = (rng.uniform(-np.pi, np.pi, 2) for _ in range(6))
        u2 = evaluate(law2, np.r_[q1, qd1, q2, qd2], np.r_[q10, q20])
        z = [0.0] * b
        u3 = evaluate(law3, np.r_[q1, qd1, z, q2, z, qd2], np.r_[q10, z, q20])
        planar = [0, 1, 2 + b, 3 + b]
        np.testing.assert_allclose(u3[planar], u2, rtol=1e-12, atol=1e-14 * np.abs(u2).max())
        if base_joint2:
            assert abs(u3[2]) <= 1e-15 * np.abs(u2).max()


def test_gravity_compensation_is_the_gradient_of_the_fingers_potential():
    """Without compensation (eq. 52 as printed) the planar torques lack exactly g_i(q_i) = dP_i/dq_i."""
    law2 = BlindGraspController("ctrl", list(planar_fingers()), **GAINS)
    on, off = law3d(gravity_compensation=True), law3d(gravity_compensation=False)
    rng = np.random.default_rng(18)
    q1, qd1, q2, qd2, q10, q20 = (rng.uniform(-np.pi, np.pi, 2) for _ in range(6))
    y, c = np.r_[q1, qd1, 0, q2, 0, qd2], np.r_[q10, 0, q20]
    diff = evaluate(on, y, c) - evaluate(off, y, c)
    grav = []
    for geom, m, q in ((law2.geometries[0], law2.link_masses[0], q1), (law2.geometries[1], law2.link_masses[1], q2)):
        qs = ca.SX.sym("q", 2)
        P = law2.numeric(kin2.gravity_potential(geom, m, GAINS["g"], qs))
        grav.append(np.array(ca.Function("g", [qs], [ca.gradient(P, qs)])(q)).ravel())
    np.testing.assert_allclose(diff, np.r_[grav[0], 0.0, grav[1]], rtol=1e-12, atol=1e-16)
    assert np.abs(grav[0]).max() > 1e-3          # the fingers' weight matters at this scale


# ---------------------------------------------------------------- potential and estimators

def _random_state(rng, n=(2, 3)):
    q = [rng.uniform(-1.5, 1.5, k) for k in n]
    qd = [rng.uniform(-3, 3, k) for k in n]
    q0 = [rng.uniform(-1.5, 1.5, k) for k in n]
    return q, qd, q0


def _y(q, qd):
    return np.r_[q[0], qd[0], q[1], qd[1]]


@pytest.mark.parametrize("gravity_compensation", [False, True])
def test_law_is_damping_plus_negative_gradient_of_a_potential(gravity_compensation):
    """u = -C q' - dV/dq: velocity enters through C only; the stiffness du/dq (finite differences)
    is symmetric; and u(q', = 0) = -dV/dq of V written out from eqs. (52)-(56)."""
    ctrl = law3d(gravity_compensation, N_hat0=[0.02, -0.03, 0.05], M_hat0=0.02)
    rng = np.random.default_rng(30)
    fd, r, gM, gN, gN0, g = 0.7, GAINS["radii"], 0.01, GAINS["gamma_N"], 0.003, 9.81
    geoms = [kin3.SpatialChainGeometry(ca.DM(f["lengths"]), ca.DM(f["com"]), ca.DM(f["base"]), f["handedness"], b)
             for f, b in ((F1, False), (F2, True))]
    masses = [ca.DM(F1["masses"]), ca.DM(F2["masses"])]
    qs = [ca.SX.sym("q1", 2), ca.SX.sym("q2", 3)]
    q0s = [ca.SX.sym("q10", 2), ca.SX.sym("q20", 3)]
    x = [kin3.tip_position(geoms[k], qs[k]) for k in range(2)]
    y0 = [kin3.tip_position(geoms[k], q0s[k])[1] for k in range(2)]
    M_hat = 0.02 + g / (2 * gM) * (x[0][1] + x[1][1] - y0[0] - y0[1])
    N1 = 0.02 + r[0] / gN[0] * ca.sum1(qs[0] - q0s[0])
    N2 = -0.03 + r[1] / gN[1] * ca.sum1(qs[1][1:] - q0s[1][1:])
    N0 = 0.05 + r[1] / gN0 * (qs[1][0] - q0s[1][0])
    V = (fd / (2 * (r[0] + r[1])) * ca.sumsqr(x[0] - x[1]) + gM / 2 * M_hat ** 2
         + gN[0] / 2 * N1 ** 2 + gN[1] / 2 * N2 ** 2 + gN0 / 2 * N0 ** 2)
    if gravity_compensation:
        V -= sum(kin3.gravity_potential(geoms[k], masses[k], g, qs[k]) for k in range(2))
    q_all, q0_all = ca.vertcat(*qs), ca.vertcat(*q0s)
    grad_V = ca.Function("dV", [q_all, q0_all], [ca.gradient(V, q_all)])
    C = np.r_[0.006, 0.006, 0.005, 0.004, 0.004]            # c_1, c_1, c_q20, c_2, c_2
    for _ in range(20):
        q, qd, q0 = _random_state(rng)
        c = np.r_[q0[0], q0[1]]
        u = evaluate(ctrl, _y(q, qd), c)
        static = evaluate(ctrl, _y(q, [np.zeros(2), np.zeros(3)]), c)
        np.testing.assert_allclose(u - static, -C * np.r_[qd[0], qd[1]], rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(static, -np.array(grad_V(np.r_[q[0], q[1]], c)).ravel(),
                                   rtol=1e-10, atol=1e-12 * np.abs(static).max())
        # stiffness K = -d(static)/dq by central differences: symmetric, as a Hessian must be
        h, qv = 1e-6, np.r_[q[0], q[1]]
        K = np.empty((5, 5))
        for j in range(5):
            dq = np.zeros(5)
            dq[j] = h
            plus = evaluate(ctrl, _y([qv[:2] + dq[:2], qv[2:] + dq[2:]], [np.zeros(2), np.zeros(3)]), c)
            minus = evaluate(ctrl, _y([qv[:2] - dq[:2], qv[2:] - dq[2:]], [np.zeros(2), np.zeros(3)]), c)
            K[:, j] = -(plus - minus) / (2 * h)
        assert np.abs(K - K.T).max() <= 1e-6 * np.abs(K).max(), np.abs(K - K.T).max()


def test_closed_joint_path_does_no_work_but_damping():
    """Over a closed joint path q(T) = q(0) the law's work is exactly minus the damping losses
    (eq. 30 in 3-D: the rest is a potential, which gives back what it stores); damping_power = q'^T C q'."""
    ctrl = law3d(False, N_hat0=[0.01, 0.02, -0.04])
    ports = [ctrl.ports[f"sensor{i}"] for i in (1, 2)]
    syms = ca.vertcat(*[ca.vertcat(s.q, s.qd) for s in ports])
    caps = ca.vertcat(*[c[1] for c in ctrl.captures])
    damping = ca.Function("d", [syms, caps], [ctrl.numeric(ctrl.observed["ctrl.damping_power"])])
    rng = np.random.default_rng(17)
    T, n = 2.0, 4000
    a, k, ph = rng.uniform(0.2, 0.8, 5), np.array([1, 2, 3, 1, 2]), rng.uniform(0, 2 * np.pi, 5)
    w = 2 * np.pi * k / T
    t = np.arange(n) * T / n                     # periodic: the rectangle rule is spectrally exact
    q, qd = a * np.sin(np.outer(t, w) + ph), a * w * np.cos(np.outer(t, w) + ph)
    c = q[0]
    Y = np.c_[q[:, :2], qd[:, :2], q[:, 2:], qd[:, 2:]]
    U = np.array(ctrl.law.map(n)(Y.T, ctrl.parameter_vector(), c)).T
    loss = np.array(damping.map(n)(Y.T, c)).ravel()
    np.testing.assert_allclose(loss, np.sum(np.r_[0.006, 0.006, 0.005, 0.004, 0.004] * qd ** 2, axis=1), rtol=1e-12)
    power = np.sum(qd * U, axis=1)
    work, lost = power.mean() * T, loss.mean() * T
    conservative = power + loss                  # q'^T (u + C q') = -dV/dt
    assert abs(work + lost) <= 1e-10 * np.abs(conservative).mean() * T, (work, lost)
    assert np.abs(conservative).mean() * T > 10 * lost      # the potential's power dominates the losses


def test_estimators_start_at_their_initial_values_and_follow_the_joints():
    """At q = q(0): M^ = M^(0), N^_i = N^_i(0), N^_0 = N^_0(0), whatever q_20(0) (eq. 56 integrated from
    t = 0). Turning only the base joint by dq moves N^_0 by r_2 dq / gamma_N0 and nothing else."""
    ctrl = law3d(False, N_hat0=[0.01, 0.02, -0.04], M_hat0=0.03)
    ports = [ctrl.ports[f"sensor{i}"] for i in (1, 2)]
    syms = ca.vertcat(*[ca.vertcat(s.q, s.qd) for s in ports])
    caps = ca.vertcat(*[c[1] for c in ctrl.captures])
    names = ["M_hat", "N_hat1", "N_hat2", "N_hat0"]
    est = ca.Function("est", [syms, caps], [ctrl.numeric(ca.vertcat(*[ctrl.observed[f"ctrl.{n}"] for n in names]))])
    q0 = [np.array([0.3, 0.5]), np.array([0.4, -0.2, 0.6])]       # q_20(0) = 0.4
    c = np.r_[q0[0], q0[1]]
    at_start = np.array(est(_y(q0, [np.zeros(2), np.zeros(3)]), c)).ravel()
    np.testing.assert_allclose(at_start, [0.03, 0.01, 0.02, -0.04], rtol=1e-12, atol=1e-15)
    turned = [q0[0], q0[1] + np.array([0.1, 0.0, 0.0])]
    after = np.array(est(_y(turned, [np.zeros(2), np.zeros(3)]), c)).ravel()
    np.testing.assert_allclose(after - at_start, [0.0, 0.0, 0.0, 0.020 * 0.1 / 0.003], rtol=1e-12, atol=1e-15)
    # a planar joint of finger 2 moves N^_2 by r_2 e_2^T dq / gamma_N2 (and M^ through y_02)
    bent = [q0[0], q0[1] + np.array([0.0, 0.1, 0.0])]
    after = np.array(est(_y(bent, [np.zeros(2), np.zeros(3)]), c)).ravel()
    np.testing.assert_allclose(after[1:] - at_start[1:], [0.0, 0.020 * 0.1 / 0.002, 0.0], rtol=1e-12, atol=1e-15)
    assert abs(after[0] - at_start[0]) > 1e-3


# ---------------------------------------------------------------- knowledge

def test_knowledge_is_bound_to_the_fingers_and_the_tips():
    s = System("s")
    f1, f2 = (s.add(f) for f in spatial_fingers())
    t1, t2 = s.add(SoftTip3D("tip1", 0.011, 3e5, 1000.0)), s.add(SoftTip3D("tip2", 0.019, 3e5, 1000.0))
    s.connect(f1["tip"], t1["frame_a"])
    s.connect(f2["tip"], t2["frame_a"])
    gains = {k: v for k, v in GAINS3.items() if k != "radii"}
    ctrl = s.add(BlindGraspController3D("ctrl", [f1, f2], **gains))
    assert [p.binding for p in ctrl.parameters["radii"]] == ["tip1.r", "tip2.r"]
    assert [p.value for p in ctrl.parameters["radii"]] == [0.011, 0.019]
    assert [p.binding for p in ctrl.parameters["finger2.base"]] == [f"finger2.base[{k}]" for k in (1, 2, 3)]
    assert ctrl.parameters["finger2.lengths"][1].value == 0.050
    assert s.mismatches() == []
    assert [p.type_name for p in ctrl.ports.values()] == ["JointSensor", "JointTorque"] * 2
    assert [ctrl.ports[f"sensor{i}"].size for i in (1, 2)] == [2, 3]
    assert ctrl.law.size1_in(1) == len(ctrl.parameter_list())


# ---------------------------------------------------------------- FMU

N1, N2 = 2, 3
NY, NU = 2 * (N1 + N2), N1 + N2
Y_VRS, U_VRS, C_VRS = list(range(1, 1 + NY)), list(range(1001, 1001 + NU)), list(range(3001, 3001 + NU))
Q_IDX, QD_IDX = [0, 1, 4, 5, 6], [2, 3, 7, 8, 9]


@pytest.fixture(scope="module")
def ctrl3():
    return law3d(gravity_compensation=True, N_hat0=[0.01, 0.02, -0.03])


@pytest.fixture(scope="module", params=[2, 3], ids=lambda v: f"fmi{v}")
def fmu3(request, tmp_path_factory, ctrl3):
    v = request.param
    tmp = tmp_path_factory.mktemp(f"controller3d_fmi{v}")
    path = export_function(ctrl3.law, controller_spec(ctrl3), tmp / "BlindGraspController3D.fmu", v)
    return v, path, Path(extract(str(path), str(tmp / "x")))


def test_fmu_equals_the_law_over_1000_random_states(fmu3, ctrl3):
    v, path, unzipdir = fmu3
    assert validate_fmu(str(path)) == []
    s = FmiInstance(v, path, unzipdir, "ctrl3")
    try:
        rng = np.random.default_rng(5600 + v)
        Y = np.empty((1001, NY))
        Y[:, Q_IDX] = rng.uniform(-np.pi, np.pi, (1001, len(Q_IDX)))
        Y[:, QD_IDX] = rng.uniform(-5, 5, (1001, len(QD_IDX)))
        c = Y[0, Q_IDX]
        s.init()
        s.set(Y_VRS, Y[0])
        s.exit_init()
        assert s.get(C_VRS) == list(c)
        got = np.empty((1000, NU))
        for k, y in enumerate(Y[1:]):
            s.set(Y_VRS, y)
            s.step(k * 1e-3, 1e-3)
            got[k] = s.get(U_VRS)
        want = np.array(ctrl3.law.map(1000)(Y[1:].T, ctrl3.parameter_vector(), c)).T
        assert_matches_law(got, want)
        assert s.get(C_VRS) == list(c)
    finally:
        s.close()


def test_fmu_variables_are_named_as_in_2d(fmu3, ctrl3):
    v, path, _ = fmu3
    md = read_model_description(str(path))
    assert md.coSimulation.modelIdentifier == "BlindGraspController3D"
    inputs = [mv.name for mv in md.modelVariables if mv.causality == "input"]
    assert inputs == (["finger1.q[1]", "finger1.q[2]", "finger1.qd[1]", "finger1.qd[2]"]
                      + [f"finger2.q[{k}]" for k in (1, 2, 3)] + [f"finger2.qd[{k}]" for k in (1, 2, 3)])
    described = {mv.name: mv.description for mv in md.modelVariables}
    assert "base joint" in described["finger2.q[1]"] and "base joint" in described["finger2.u[1]"]
    assert "base joint" not in described["finger1.q[1]"] + described["finger2.q[2]"]
    assert "eq. 52" in described["finger1.u[1]"] and "53-56" in described["finger1.q0[1]"]
    params = [mv.name for mv in md.modelVariables if mv.causality == "parameter"]
    assert params[:14] == ["f_d", "c[1]", "c[2]", "c_q20", "gamma_M", "gamma_N[1]", "gamma_N[2]", "gamma_N0",
                           "M_hat0", "N_hat0[1]", "N_hat0[2]", "N_hat0[3]", "g", "radii[1]"]
    assert "finger2.base[3]" in params and len(params) == len(ctrl3.parameter_list())


def test_fmu_directional_derivatives_match_the_law(fmu3, ctrl3):
    """du/dy through the FMU's directional derivatives (the Jacobian coupling of cosim uses them)."""
    v, path, unzipdir = fmu3
    s = FmiInstance(v, path, unzipdir, "ctrl3d")
    try:
        rng = np.random.default_rng(9)
        y = np.empty(NY)
        y[Q_IDX], y[QD_IDX] = rng.uniform(-1, 1, 5), rng.uniform(-2, 2, 5)
        s.init()
        s.set(Y_VRS, y)
        s.exit_init()
        seed = rng.normal(size=NY)
        if v == 2:
            got = s.fmu.getDirectionalDerivative(U_VRS, Y_VRS, list(seed))
        else:
            got = s.fmu.getDirectionalDerivative(U_VRS, Y_VRS, list(seed), NU)
        ys, = ca.SX.sym("y", NY),
        J = ca.Function("J", [ys], [ca.jacobian(ctrl3.law(ys, ctrl3.parameter_vector(), y[Q_IDX]), ys)])
        want = np.array(J(y)) @ seed
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-14 * np.abs(want).max())
    finally:
        s.close()


def test_controller_of_finds_either_controller():
    s = System("s")
    for f in spatial_fingers():
        s.add(f)
    ctrl = s.add(BlindGraspController3D("ctrl", [s.components["finger1"], s.components["finger2"]], **GAINS3))
    assert controller_of(s) is ctrl


# ---------------------------------------------------------------- bad input

def _refused(match, **kw):
    with pytest.raises(ModelError, match=match):
        BlindGraspController3D("ctrl", **kw)


def test_wrong_fingers_are_refused():
    f1, f2 = spatial_fingers()
    _refused(r"needs exactly 2 fingers, got 1", fingers=[f1], **GAINS3)
    _refused(r"needs exactly 2 fingers, got 3", fingers=[f1, f2, f1], **GAINS3)
    p1, p2 = planar_fingers()
    _refused(r"'fingers' must be two SpatialFinger components .*got 'finger1' \(PlanarFinger\)",
             fingers=[p1, f2], **GAINS3)
    with pytest.raises(ModelError, match=r"must be two PlanarFinger components .*'finger2' \(SpatialFinger\)"):
        BlindGraspController("ctrl", [p1, f2], **GAINS)
    both = spatial_finger("finger1b", F1, base_joint=True)
    _refused(r"fingers finger1b and finger2 both have a base joint.*at most one", fingers=[both, f2], **GAINS3)


@pytest.mark.parametrize("key, value, expected", [
    ("c_q20", -0.006, ">= 0"), ("gamma_N0", 0.0, "> 0"), ("gamma_N", [0.001, -1.0], "> 0"),
    ("f_d", -0.1, "> 0"), ("c", [0.006, -0.1], ">= 0"), ("N_hat0", [0.0, 0.0], "needs 3 values")])
def test_bad_gains_are_refused(key, value, expected):
    f1, f2 = spatial_fingers()
    with pytest.raises(ModelError, match=rf"component 'ctrl'.*parameter '{key}.*{expected}"):
        BlindGraspController3D("ctrl", [f1, f2], **{**GAINS3, key: value})


def test_gravity_compensation_must_be_a_switch():
    _refused(r"'gravity_compensation' must be true or false, got 'yes'", fingers=list(spatial_fingers()),
             **GAINS3, gravity_compensation="yes")


# ---------------------------------------------------------------- closed loop

def _free_fingers(gravity_compensation, q20=0.3, planar=False):
    """The law on two fingers whose tips touch nothing (no object): the closed loop is the fingers'
    Lagrangian dynamics with u of eq. (52), in 3-D (q_20(0) = q20), or with planar=True the 2-D
    fingers and law of eq. (18) (N^_i(0) = 0 there)."""
    def build():
        s = System("free")
        if planar:
            fingers = [s.add(f) for f in planar_fingers()]
            ends = [s.add(FreeFrame(f"end{k}")) for k in (1, 2)]
            s.add(BlindGraspController("controller", fingers, **{**GAINS, "f_d": 0.1}))
        else:
            fingers = [s.add(spatial_finger("finger1", F1)), s.add(spatial_finger("finger2", F2, True))]
            ends = [s.add(FreeFrame3D(f"end{k}")) for k in (1, 2)]
            s.add(BlindGraspController3D("controller", fingers, **{**GAINS3, "f_d": 0.1},
                                         N_hat0=[0.0, 0.0, 0.03] if q20 else 0.0,
                                         gravity_compensation=gravity_compensation))
        for k, end in zip((1, 2), ends):
            s.connect(f"finger{k}.tip", f"{end.name}.frame")
            s.connect(f"finger{k}.sensor", f"controller.sensor{k}")
            s.connect(f"controller.torque{k}", f"finger{k}.torque")
        return s
    q = {"finger1.q[1]": -0.3, "finger1.q[2]": 0.9}
    q.update({"finger2.q[1]": 0.4, "finger2.q[2]": 0.8} if planar else
             {"finger2.q[1]": q20, "finger2.q[2]": 0.4, "finger2.q[3]": 0.8})
    return _simulate(build(), q, [f"finger{i}.tip.r[{k}]" for i in (1, 2) for k in (1, 2, 3)[:2 + (not planar)]]
                     + [f"controller.{n}" for n in ("M_hat", "N_hat1", "N_hat2", "N_hat0", "damping_power",
                                                    "torque2.u[1]") if planar is False or n != "N_hat0"]
                     + ["finger1.P", "finger2.P"])


def _simulate(system, q0, names, t_end=1.0, n=2001):
    """IDAS from rest at the joint angles q0, q_i(0) captured there (no grasp: no diagnostics)."""
    flat = system.flatten()
    x0 = np.array([q0.get(name, 0.0) for name in flat.x_names])
    p = np.array(flat.p_values, float)
    for idx, expr in flat.captures:                  # the law's q_i(0)
        p[idx] = np.array(ca.Function("c", [flat.x, flat.p], [expr])(x0, p)).ravel()
    outputs = {**{name: flat.expr(name) for name in names}, "E": flat.energy}
    r = Simulator(flat, SolverOptions(), outputs).run(x0, algebraic_state(flat, x0, p), p, t_end, n)
    assert r.ok, r.message
    return r


def test_closed_loop_in_the_plane_is_the_2d_closed_loop():
    """q_20(0) = 0, gravity compensated: the 3-D loop never leaves the plane (u_20 = 0, q_20 stays 0)
    and its joint trajectories are the 2-D loop's (eq. 18 on PlanarFingers with I = I_Z)."""
    r3, r2 = _free_fingers(True, q20=0.0), _free_fingers(True, planar=True)
    assert np.abs(r3["finger2.q[1]"]).max() < 1e-15 and np.abs(r3["controller.torque2.u[1]"]).max() < 1e-15
    assert np.abs(r3["finger1.tip.r[3]"]).max() < 1e-15 and np.abs(r3["finger2.tip.r[3]"]).max() < 1e-15
    for a, b in (("finger1.q[1]", "finger1.q[1]"), ("finger1.q[2]", "finger1.q[2]"),
                 ("finger2.q[2]", "finger2.q[1]"), ("finger2.q[3]", "finger2.q[2]")):
        assert np.ptp(r2[b]) > 0.05, b                                   # the fingers really moved
        np.testing.assert_allclose(r3[a], r2[b], rtol=0, atol=1e-9, err_msg=a)
    np.testing.assert_allclose(r3["controller.M_hat"], r2["controller.M_hat"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("gravity_compensation", [False, True])
def test_closed_loop_energy_is_non_increasing(gravity_compensation):
    """W = K + P + V (eq. 31 without the object; V the law's potential, P cancelled by the
    compensation when on) obeys dW/dt = -q'^T C q' (eq. 30): W(t) - W(0) = -integral of the
    controller's damping_power, to 1e-5 of what was dissipated (IDAS tolerances, quadrature of
    samples 0.5 ms apart), and W never rises."""
    r = _free_fingers(gravity_compensation)
    x = [np.c_[[r[f"finger{i}.tip.r[{k}]"] for k in (1, 2, 3)]].T for i in (1, 2)]
    fd, rr, gN, gN0 = 0.1, GAINS["radii"], GAINS["gamma_N"], GAINS3["gamma_N0"]
    V = (fd / (2 * (rr[0] + rr[1])) * np.sum((x[0] - x[1]) ** 2, axis=1)
         + GAINS["gamma_M"] / 2 * r["controller.M_hat"] ** 2 + gN[0] / 2 * r["controller.N_hat1"] ** 2
         + gN[1] / 2 * r["controller.N_hat2"] ** 2 + gN0 / 2 * r["controller.N_hat0"] ** 2)
    W = r["E"] + V - (r["finger1.P"] + r["finger2.P"] if gravity_compensation else 0.0)
    lost = cumulative_simpson(r["controller.damping_power"], x=r.time, initial=0.0)
    assert lost[-1] > 1e-4                                        # the loop really moved and damped
    assert np.abs(W - W[0] + lost).max() <= 1e-5 * lost[-1]
    assert np.diff(W).max() <= 1e-8 * lost[-1]
    assert np.ptp(r["finger2.q[1]"]) > 0.01                        # the base joint turned: 3-D motion


# ---------------------------------------------------------------- scenario files and the CLI

def _scenario(tmp_path, **controller):
    """A 3-D scenario file: the two fingers above, tips free, the law with Table IV-like gains."""
    def finger(f, base_joint):
        return {"type": "SpatialFinger", "lengths": f["lengths"], "masses": f["masses"], "inertias": I_XYZ,
                "com": f["com"], "base": f["base"], "handedness": f["handedness"], "base_joint": base_joint}
    doc = {"name": "law3d_free",
           "components": {"finger1": finger(F1, False), "finger2": finger(F2, True),
                          "end1": {"type": "FreeFrame3D"}, "end2": {"type": "FreeFrame3D"},
                          "controller": {"type": "BlindGraspController3D", "fingers": ["finger1", "finger2"],
                                         "f_d": 0.1, "c": [0.006, 0.006], "c_q20": 0.006, "gamma_M": 0.001,
                                         "gamma_N": [0.001, 0.001], "gamma_N0": 0.001, "radii": [0.01, 0.01],
                                         "gravity_compensation": True, **controller}},
           "connections": [["finger1.tip", "end1.frame"], ["finger2.tip", "end2.frame"],
                           ["finger1.sensor", "controller.sensor1"], ["finger2.sensor", "controller.sensor2"],
                           ["controller.torque1", "finger1.torque"], ["controller.torque2", "finger2.torque"]],
           "simulation": {"stop_time": 2.0, "output_interval": 0.01}}
    path = tmp_path / "law3d_free.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_export_controller_cli_on_a_3d_scenario(tmp_path):
    """`blindgrasp export-controller` on a 3-D scenario: a valid FMU of the scenario's law (its
    parameters start at the file's values), equal to the law at random states (FMI 3 here; both
    versions of the same export are checked in-process above)."""
    version = 3
    path = _scenario(tmp_path, M_hat0=0.004, N_hat0=[0.0, 0.001, 0.002])
    out = tmp_path / "controller3d.fmu"
    p = blindgrasp("export-controller", path, "-o", out, "--fmi", version)
    assert p.returncode == 0, p.stderr
    assert validate_fmu(str(out)) == []
    md = read_model_description(str(out))
    start = {mv.name: float(mv.start) for mv in md.modelVariables if mv.causality == "parameter"}
    assert (start["N_hat0[3]"], start["M_hat0"], start["c_q20"], start["finger2.base[1]"]) == (0.002, 0.004, 0.006, 0.063)
    assert float(md.defaultExperiment.stopTime) == 2.0
    ctrl = controller_of(Scenario.load(path).build())
    s = FmiInstance(version, out, Path(extract(str(out), str(tmp_path / "x"))), "cli")
    try:
        rng = np.random.default_rng(version)
        Y = np.zeros((21, NY))
        Y[:, Q_IDX], Y[:, QD_IDX] = rng.uniform(-2, 2, (21, 5)), rng.uniform(-3, 3, (21, 5))
        s.init()
        s.set(Y_VRS, Y[0])
        s.exit_init()
        got = []
        for k, y in enumerate(Y[1:]):
            s.set(Y_VRS, y)
            s.step(k * 0.01, 0.01)
            got.append(s.get(U_VRS))
        assert_matches_law(got, np.array(ctrl.law.map(20)(Y[1:].T, ctrl.parameter_vector(), Y[0, Q_IDX])).T)
    finally:
        s.close()


def test_scenario_errors_name_the_file_and_the_controller(tmp_path):
    with pytest.raises(ScenarioError, match=r"law3d_free.yaml:\d+: components.controller.*'gravity_compensation' "
                                            r"must be true or false, got 'yes'"):
        Scenario.load(_scenario(tmp_path, gravity_compensation="yes")).build()
    with pytest.raises(ScenarioError, match=r"law3d_free.yaml:\d+: components.controller.gamma_N0.*expected > 0"):
        Scenario.load(_scenario(tmp_path, gamma_N0=-0.001)).build()
