"""blindgrasp's 3-D grasp (scenarios/paper_3d.yaml, paper_3d_card.yaml) against an independent model
(tests/independent3d.py).

The independent model shares only conventions and the scenario's choices (gravity compensation,
viscous spin c_spin = c, Baumgarte alpha); it is Newton-Euler/Kane instead of Lagrange, an ODE from
one saddle-point system instead of the flattened DAE, a rotation matrix instead of the quaternion,
estimators integrated (eq. 53) instead of closed form, CVODES instead of IDAS (docstring there).

* trajectories: from blindgrasp's consistent initial state (tips just touching, the plate yawed
  10 deg, so it moves out of the plane: q_20, z, lambda_Z != 0), over 1 s, joint angles, plate
  position and rotation, normal forces and the four rolling multipliers agree to the bounds below;
* right-hand side: at random states off the trajectory (perturbed poses, tips pressed in,
  velocities that slip and spin, so the Baumgarte and spin terms act) the accelerations and
  multipliers agree to round-off;
* both keep the rolling constraints; the independent model is itself physical: its W (eq. 30)
  never increases, its R stays a rotation.

Bounds. Both integrators run at reltol 1e-12 (IDAS) / 1e-13 (CVODES) here, tighter than the
scenario's 1e-10: the comparison is of the models, so the integration error must sit below it.
The difference shrinks with the tolerances (measured: forces 2.3e-9 N at IDAS 1e-12 / CVODES 1e-12,
6.2e-10 N at 1e-12 / 1e-13, 8.6e-9 N at 1e-11 / 1e-13): it is integration error, not the models.
Angles and positions agree to ~1e-13 (bound 1e-11 rad, 1e-12 m). The forces are stiff functions of
the positions: f = k dx^2 with k = 3e9 N/m^2 and dx ~ 6 um gives df/d(dx) = 2 k dx = 3.6e4 N/m, so
a 1e-13 m difference in dx is 3.6e-9 N; bound 5e-9 N (5e-8 of f_d = 0.1 N), measured 6e-10 N.
The softened card (k = 1e5) is far less stiff: there everything agrees to ~1e-12 or better.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver.initialize import algebraic_state, consistent_state

from independent3d import Grasp3D, Params, matrix_to_quat, quat_to_matrix

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "paper_3d.yaml"
HORIZON = 1.0
JOINTS = ["finger1.q[1]", "finger1.q[2]", "finger2.q[1]", "finger2.q[2]", "finger2.q[3]"]
RATES = [n.replace(".q[", ".qd[") for n in JOINTS]
EST = ["controller.M_hat0", "controller.N_hat0[1]", "controller.N_hat0[2]", "controller.N_hat0[3]"]


def _vec(d, name, n):
    return [d[f"{name}[{k}]"] for k in range(1, n + 1)]


def to_mine(xs: dict, est0) -> np.ndarray:
    """blindgrasp's state (by name) -> the independent model's (R from the quaternion, estimators)."""
    R = quat_to_matrix(_vec(xs, "object.quat", 4))
    return np.r_[[xs[n] for n in JOINTS], [xs[n] for n in RATES], _vec(xs, "object.x", 3), R.T.ravel(),
                 _vec(xs, "object.v", 3), _vec(xs, "object.w", 3), est0]


def to_ours(X: np.ndarray, names) -> np.ndarray:
    """The independent model's state -> blindgrasp's state vector (quaternion from R; in contact)."""
    vals = dict(zip(JOINTS + RATES, X[:10]))
    quat = matrix_to_quat(X[13:22].reshape(3, 3).T)
    for k in range(3):
        for name, start in (("x", 10), ("v", 22), ("w", 25)):
            vals[f"object.{name}[{k + 1}]"] = X[start + k]
    for k in range(4):
        vals[f"object.quat[{k + 1}]"] = quat[k]
    vals["tip1.separated"] = vals["tip2.separated"] = 0.0
    return np.array([vals[n] for n in names])


@pytest.fixture(scope="module")
def setup():
    return build()


@pytest.fixture(scope="module")
def base_runs(setup):
    return simulate_both(setup)


@pytest.fixture(scope="module", params=["paper_3d", "paper_3d_card"])
def runs(request, base_runs):
    """paper_3d (Tables III-IV: k = 3e9, the 5 mm plate), and the card with Tables V-VI (k = 1e5,
    1 mm, f_d = 0.01 N: other geometry, contacts and gains); the f_d of each with its columns."""
    if request.param == "paper_3d":
        return base_runs
    return simulate_both(build(SCENARIO.with_name(f"{request.param}.yaml")))


def build(path=SCENARIO, overrides=()):
    """(prepared paper_3d over HORIZON, the independent model, blindgrasp's x0 by name, its p, the
    initial estimates)."""
    scenario = Scenario.load(path, overrides=[f"simulation.stop_time={HORIZON}", "simulation.output_interval=0.02",
                                              "solver.reltol=1e-12", "solver.abstol=1e-14", "solver.jit=false",
                                              *overrides])
    prepared = prepare(scenario)
    flat = prepared.flat
    x0, _, p = consistent_state(flat, flat.p_vector(None), prepared.problem.initial)
    values = dict(zip(flat.p_names, p))
    model = Grasp3D(Params.from_values(values, prepared.system.components["controller"].gravity_compensation))
    return prepared, model, dict(zip(flat.x_names, x0)), p, [values[n] for n in EST]


def simulate_both(setup):
    """(blindgrasp's result columns, the independent model's states and named outputs on that grid)."""
    prepared, model, xs0, _, est0 = setup
    ours = prepared.simulate()
    assert ours.ok, ours.message
    X = model.simulate(to_mine(xs0, est0), ours.time, reltol=1e-13, abstol=1e-15)
    mine = [model.evaluate(x) for x in X]
    return ours.columns, X, {"f_d": model.par.f_d, **{k: np.array([m[k] for m in mine]) for k in mine[0]}}


def _diff(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


def test_scenario_is_the_model_s_scenario(setup):
    """The independent model reads the choices it hard-codes from the scenario: gravity compensated,
    viscous spin with c_spin = c, finger 2 the one with the base joint (else the comparison is moot)."""
    prepared = setup[0]
    comps = prepared.system.components
    assert comps["controller"].gravity_compensation is True
    assert comps["tip1"].spin == comps["tip2"].spin == "viscous"
    assert comps["finger2"].geometry.base_joint and not comps["finger1"].geometry.base_joint
    assert (comps["finger1"].geometry.handedness, comps["finger2"].geometry.handedness) == (1, -1)


def test_the_start_moves_out_of_the_plane(runs):
    """What is compared is 3-D: the base joint turns, the plate leaves z = 0, lambda_Z carries force,
    and both tips stay pressed (f > 0 after t = 0) in both models."""
    c, X, m = runs
    f_d = m["f_d"]
    assert np.max(np.abs(c["finger2.q[1]"])) > 1e-3                   # q_20 [rad]
    assert np.max(np.abs(c["object.x[3]"])) > 1e-5                    # z of the mass centre [m]
    assert np.max(np.abs(c["tip1.lambda[2]"])) > 0.5 * f_d            # lambda_Z1 [N]
    for i in (1, 2):
        for f in (c[f"tip{i}.f"], m[f"f{i}"]):
            assert np.min(f[1:]) > 0 and np.max(f) > 0.3 * f_d


def test_poses_agree(runs):
    """Joint angles to 1e-11 rad, plate position to 1e-12 m, its rotation matrix to 1e-11."""
    c, X, _ = runs
    for k, name in enumerate(JOINTS):
        assert _diff(X[:, k], c[name]) < 1e-11, name
    for k in range(3):
        assert _diff(X[:, 10 + k], c[f"object.x[{k + 1}]"]) < 1e-12, f"object.x[{k + 1}]"
    for k in range(9):        # column-stacked in both
        assert _diff(X[:, 13 + k], c[f"object.R[{k + 1}]"]) < 1e-11, f"object.R[{k + 1}]"


def test_velocities_and_estimators_agree(runs):
    """Joint rates, plate velocities to 1e-8 (they carry the 370 Hz contact oscillation, so they
    are 1/omega less smooth than the poses); the integrated estimators (eq. 53, 54, 56) equal
    blindgrasp's closed forms to 1e-10."""
    c, X, _ = runs
    for k, name in enumerate(RATES):
        assert _diff(X[:, 5 + k], c[name]) < 1e-8, name
    for k in range(3):
        assert _diff(X[:, 22 + k], c[f"object.v[{k + 1}]"]) < 1e-9, f"object.v[{k + 1}]"
        assert _diff(X[:, 25 + k], c[f"object.w[{k + 1}]"]) < 1e-8, f"object.w[{k + 1}]"
    for k, name in enumerate(("M_hat", "N_hat1", "N_hat2", "N_hat0")):
        assert _diff(X[:, 28 + k], c[f"controller.{name}"]) < 1e-10, name


def test_forces_agree(runs):
    """Normal forces and the rolling multipliers to 5e-9 N. Face 1's surface frame has Y = -t_Y, so
    its lambda_Y is minus the force along the plate's t_Y (the independent model's mu_Y1)."""
    c, _, m = runs
    pairs = {"tip1.f": m["f1"], "tip2.f": m["f2"], "tip1.lambda[1]": -m["muY1"], "tip1.lambda[2]": m["muZ1"],
             "tip2.lambda[1]": m["muY2"], "tip2.lambda[2]": m["muZ2"]}
    for name, mine in pairs.items():
        assert _diff(mine[1:], c[name][1:]) < 5e-9, name
    assert _diff(m["dx1"], c["tip1.dx"]) < 1e-13 and _diff(m["dx2"], c["tip2.dx"]) < 1e-13


def test_both_keep_the_constraints_and_the_independent_model_is_passive(runs):
    """The rolling constraints hold in both models (slip velocities below 1e-12 m/s: measured 2e-14
    here, 6e-16 in the independent model); W of eq. (30) (kinetic + tips + the law's potential, the
    fingers' weight compensated) never increases over a sample, and falls; R stays orthonormal to
    1e-12 without correction."""
    c, _, m = runs
    for name in ("tip1.slip[1]", "tip1.slip[2]", "tip2.slip[1]", "tip2.slip[2]"):
        assert np.max(np.abs(c[name])) < 1e-12, name
    assert np.max(np.abs(m["slip"])) < 1e-12
    W = m["W"]
    assert np.all(np.diff(W) <= 1e-12 * W[0]) and W[-1] < W[0] - 1e-6
    assert np.max(m["R_drift"]) < 1e-12


@pytest.mark.parametrize("variant", [(), ("components.tip1.spin=free", "components.tip2.spin=free"),
                                     ("components.controller.gravity_compensation=false",)],
                         ids=["as_scenario", "spin_free", "uncompensated"])
def test_right_hand_sides_agree_at_random_states(base_runs, variant):
    """At states off the trajectory (poses turned by up to ~0.05 rad, both tips pressed in by 2-10 um,
    random velocities that slip and spin, and once velocities that roll) blindgrasp's slip velocities
    equal the independent model's G nu, and its accelerations and multipliers (its algebraic
    variables, solved from its DAE) equal the independent model's to 1e-9 of their size: a
    discrepancy in any term (Coriolis, gyroscopic, Baumgarte, spin, law) would show here (measured
    3e-11 and 1e-12; with the spin moment dropped from one model 2.4e-7, without Baumgarte 0.35, the
    base body's inertia doubled 1.3e-2). Also with spin free and with eq. (52) uncompensated."""
    prepared, model, _, p, est0 = build(overrides=variant)
    assert model.par.gravity_compensation == prepared.system.components["controller"].gravity_compensation
    _, X, _ = base_runs
    flat = prepared.flat
    rng = np.random.default_rng(8)
    slip = flat.function("slip", [flat.expr(f"tip{i}.slip[{j}]") for i in (1, 2) for j in (1, 2)])
    for k in (10, 25, 40):
        Xr = X[k].copy()
        Xr[0:5] += rng.normal(0, 0.05, 5)                                   # joints
        ax = rng.normal(0, 0.05, 3)                                         # plate turned by ax
        Xr[13:22] = (_rotation(ax) @ Xr[13:22].reshape(3, 3).T).T.ravel()
        Xr[5:10] = rng.normal(0, 0.5, 5)
        Xr[22:25] = rng.normal(0, 0.02, 3)
        Xr[25:28] = rng.normal(0, 0.5, 3)
        Xr[28:32] = rng.normal(0, 0.01, 4) + np.asarray(est0)
        Xr = _press(model, Xr, rng.uniform(2e-6, 1e-5, 2))
        G = np.array(model.constraint_matrix(Xr))
        nu = np.r_[Xr[5:10], Xr[22:28]]
        if k == 25:          # one state rolls without slip: nu projected on G's null space
            nu -= G.T @ np.linalg.solve(G @ G.T, G @ nu)
            Xr[5:10], Xr[22:28] = nu[:5], nu[5:]
        xo = to_ours(Xr, flat.x_names)
        # the rolling rows agree: blindgrasp's slip velocities (face 1's Y is -t_Y) are G nu
        s_ours = np.array(slip(xo, 0, p)).ravel() * [-1, 1, 1, 1]
        assert np.max(np.abs(s_ours - G @ nu)) < 1e-14 + 1e-12 * np.max(np.abs(G @ nu)), (k, s_ours, G @ nu)
        # the estimators are closed forms of q in blindgrasp: choose its q_i(0) to give the same values
        po = _captured_for(flat, p, Xr)
        z = algebraic_state(flat, xo, po)
        zs = dict(zip(flat.z_names, z))
        nud, lam = (np.array(v).ravel() for v in model.accelerations(Xr))
        theirs = np.r_[[zs[n.replace(".q[", ".qdd[")] for n in JOINTS], _vec(zs, "object.a", 3),
                       _vec(zs, "object.dw", 3)]
        assert np.max(np.abs(nud - theirs)) < 1e-9 * np.max(np.abs(theirs)), (k, nud, theirs)
        lam_ours = np.r_[-zs["tip1.lambda[1]"], zs["tip1.lambda[2]"], zs["tip2.lambda[1]"], zs["tip2.lambda[2]"]]
        assert np.max(np.abs(lam - lam_ours)) < 1e-9 * np.max(np.abs(lam_ours)), (k, lam, lam_ours)


def _rotation(a):
    """exp(skew(a)) (Rodrigues)."""
    th = np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]) / th
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def _press(model, X, dx_target):
    """Shift the plate along x and bend q_22 until dx_1, dx_2 equal dx_target (Newton, the
    independent model's own contact geometry)."""
    X = X.copy()
    idx = [10, 4]
    for _ in range(30):
        r = np.array([model.evaluate(X)[f"dx{i}"] for i in (1, 2)]) - dx_target
        if np.max(np.abs(r)) < 1e-16:
            break
        J = np.empty((2, 2))
        for j, k in enumerate(idx):
            Xp = X.copy()
            Xp[k] += 1e-7
            J[:, j] = (np.array([model.evaluate(Xp)[f"dx{i}"] for i in (1, 2)]) - dx_target - r) / 1e-7
        X[idx] -= np.linalg.solve(J, r)
    assert np.max(np.abs(r)) < 1e-15
    return X


def _captured_for(flat, p, X):
    """blindgrasp's parameter vector with q_i(0) and the initial estimates set so that its closed-form
    estimators (eqs. 53, 54, 56) give the independent model's integrated ones at state X: q_i(0) = q_i
    and N^(0), M^(0) = the estimator states."""
    p = np.array(p, float)
    names = flat.p_names
    q0 = dict(zip(["controller.finger1.q0[1]", "controller.finger1.q0[2]", "controller.finger2.q0[1]",
                   "controller.finger2.q0[2]", "controller.finger2.q0[3]"], X[0:5]))
    for name, v in q0.items():
        p[names.index(name)] = v
    for name, v in zip(EST, X[28:32]):
        p[names.index(name)] = v
    return p
