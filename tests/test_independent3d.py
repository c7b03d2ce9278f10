"""blindgrasp's 3-D grasp (scenarios/paper_3d.yaml, paper_3d_card.yaml) against an independent model
(tests/independent3d.py) that reads the scenario files itself (tests/independent3d_scenario.py).

The independent model shares only conventions and the scenario format; it is Newton-Euler/Kane
instead of Lagrange, an ODE from one saddle-point system instead of the flattened DAE, a rotation
matrix instead of the quaternion, estimators integrated (eq. 53) instead of closed form, CVODES
instead of IDAS (docstring there). Its parameters come from PyYAML and its own defaults, its initial
state from its own root finding, its analysis columns (the Deltas of eq. 51, S, the angles, |lambda|/f)
from its own terms: nothing of blindgrasp's pipeline is shared. Compared:

* the reading: parameters equal blindgrasp's (exactly: the same decimals), initial states to the
  initialisers' tolerance;
* trajectories over a short horizon of three starts, each out of the vertical plane: paper_3d and the
  card yawed 10 deg (their scenarios), and the card from a base-joint start (finger 2's plane turned
  10 deg, the plate not yawed: it turns out of the plane by ~0.4 rad in psi and phi within 0.5 s,
  spins at ~2 rad/s about the normals and the base joint moves): poses, velocities, estimators,
  forces, every analysis column, the judgement's minimum normal force and friction ratio;
* right-hand sides at random states off the trajectories (slip, spin, pressed tips), as run and with
  spin free and with eq. (52) uncompensated.

Bounds: from the integration tolerances, not from measured round-off. Both integrators run at
RELTOL (IDAS) and RELTOL/10 (CVODES), abstol 100 times below, tighter than the scenarios' 1e-10 so
that what is compared is the models. A BDF code at relative tolerance eps keeps its global error
near eps times each quantity's scale times an error growth over the horizon, so every bound is
GROWTH * RELTOL * scale: scales 1 rad for angles and R, 0.1 m for positions and gaps, 1 kg or 1 N
for the estimators; rates carry the contact oscillation omega = sqrt(2 k dx / M) (2.3e3 rad/s for
paper_3d), so their scale is omega times the poses'; forces are stiff functions of the gaps,
df = 2 k dx d(dx) with 2 k dx = 2 sqrt(k f) (3.5e4 N/m for paper_3d's tips at f = 0.1 N), so their
bound is the gap bound times that slope, and S's the force bound times a lever of 0.1 m.
Measured (tolerance, not round-off): from reltol 1e-11 to 1e-12 the differences fall by 2-10x, and
at 1e-12 they are at most 6 eps * scale (the base-joint start's angles; forces at most 0.2 eps *
slope * 0.1 m). GROWTH = 1000 leaves a factor >= 150 above the worst, where a tolerance-proportional
error does not go on another machine's round-off; each of the four mutations of issue 13 (link or
plate inertia axes swapped, spin freed, base inertia x5000) exceeds the bounds by orders of magnitude.
"""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver.initialize import algebraic_state

from independent3d import Params, matrix_to_quat, quat_to_matrix
from independent3d_scenario import ScenarioReadError, read

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
RELTOL = 1e-12                      # IDAS; CVODES at RELTOL / 10, abstol 100 times below each
GROWTH = 1000.0                     # error growth over the horizon (module docstring)
TIGHT = {"solver": {"reltol": RELTOL, "abstol": RELTOL / 100, "jit": True}}
# name -> (scenario, horizon [s], output interval [s], changes to the scenario)
CASES = {
    "paper_3d": ("paper_3d.yaml", 0.5, 0.01, {}),
    "paper_3d_card": ("paper_3d_card.yaml", 1.0, 0.01, {}),
    "base_joint_start": ("paper_3d_card.yaml", 0.5, 0.005,
                         {"initial": {"values": {"finger2.q[1]": "10 deg", "object.quat": [1.0, 0.0, 0.0, 0.0]}}}),
}
JOINTS = ["finger1.q[1]", "finger1.q[2]", "finger2.q[1]", "finger2.q[2]", "finger2.q[3]"]
RATES = [n.replace(".q[", ".qd[") for n in JOINTS]
EST = ["controller.M_hat", "controller.N_hat1", "controller.N_hat2", "controller.N_hat0"]
EST0 = ["controller.M_hat0", "controller.N_hat0[1]", "controller.N_hat0[2]", "controller.N_hat0[3]"]
DELTAS = ["delta_f1", "delta_f2", "delta_lambdaY1", "delta_lambdaY2", "delta_lambdaZ1", "delta_lambdaZ2",
          "delta_N1", "delta_N2", "delta_N0", "delta_M"]
FORCES = ["lambdaY1", "lambdaZ1", "lambdaY2", "lambdaZ2"] + DELTAS[:-1]
MOMENTS = ["S_X", "S_Y", "S_Z"]
ANGLES = ["theta", "psi", "phi"]


def variant(tmp, base, changes, name):
    """A scenario file that extends `base` (its own reading follows the `extends:` too)."""
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"extends": str(SCENARIOS / base), **changes}))
    return path


def _deep(a, b):
    out = copy.deepcopy(a)
    for k, v in b.items():
        out[k] = _deep(out.get(k, {}), v) if isinstance(v, dict) else v
    return out


def _vec(d, name, n):
    return [d[f"{name}[{k}]"] for k in range(1, n + 1)]


def to_mine(xs: dict) -> np.ndarray:
    """blindgrasp's state and estimators (by name) -> the independent model's (R from the quaternion)."""
    R = quat_to_matrix(_vec(xs, "object.quat", 4))
    return np.r_[[xs[n] for n in JOINTS], [xs[n] for n in RATES], _vec(xs, "object.x", 3), R.T.ravel(),
                 _vec(xs, "object.v", 3), _vec(xs, "object.w", 3), [xs[n] for n in EST]]


def to_ours(X: np.ndarray, names) -> np.ndarray:
    """The independent model's state -> blindgrasp's state vector (quaternion from R; in contact)."""
    vals = dict(zip(JOINTS + RATES, X[:10]))
    quat = matrix_to_quat(X[13:22].reshape(3, 3).T)
    for k in range(3):
        for name, start in (("x", 10), ("v", 22), ("w", 25)):
            vals[f"object.{name}[{k + 1}]"] = X[start + k]
    for k in range(4):
        vals[f"object.quat[{k + 1}]"] = quat[k]
    for tip in ("tip1", "tip2"):          # in contact, on the face
        vals.update({f"{tip}.separated": 0.0, f"{tip}.off_face": 0.0, f"{tip}.edge_energy": 0.0})
    return np.array([vals[n] for n in names])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("independent3d")
    return {name: variant(tmp, base, _deep({**TIGHT, "simulation": {"stop_time": T, "output_interval": dt}},
                                           changes), name)
            for name, (base, T, dt, changes) in CASES.items()}


@pytest.fixture(scope="module", params=list(CASES))
def runs(request, files):
    """blindgrasp's run and the independent model's, each from its own reading of the same file."""
    path = files[request.param]
    prepared = prepare(Scenario.load(path))
    ours = prepared.simulate()
    doc, model, X0, grid = read(path)
    X = model.simulate(X0, grid, reltol=RELTOL / 10, abstol=RELTOL / 1000)[:len(ours.time)]   # (if it stopped)
    mine = [model.evaluate(x) for x in X]
    m = {k: np.array([e[k] for e in mine]) for k in mine[0]}
    return dict(name=request.param, prepared=prepared, ours=ours, c=ours.columns, time=ours.time, grid=grid, X=X,
                m=m, model=model, X0=X0)


def _diff(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


def _agree(mine, theirs, bound, name):
    err = _diff(mine, theirs)
    assert err < bound, f"{name}: the models differ by {err:.3g} (bound {bound:.3g}, {err / bound:.3g} times it)"


def _bound(scale):
    return GROWTH * RELTOL * scale


def _f_slope(par):
    """df/d(dx) = 2 k dx at the larger of f_d and the weight, per tip: a gap error's force error."""
    f = max(par.f_d, par.M * par.g)
    return max(2 * np.sqrt(k * f) for k in par.k)


def test_the_reading_gives_blindgrasp_s_parameters(runs):
    """Every number of the independent model, read from the file, equals blindgrasp's resolved value
    of the same name, and the structural choices match (the same decimals parse to the same floats)."""
    prepared = runs["prepared"]
    flat = prepared.flat
    values = dict(zip(flat.p_names, flat.p_vector(None)))
    comps = prepared.system.components
    theirs = Params.from_values(values, comps["controller"].gravity_compensation)
    assert runs["model"].par == theirs
    assert [comps[f"tip{i}"].spin for i in (1, 2)] == ["viscous", "viscous"] and theirs.c_spin == theirs.c


@pytest.mark.parametrize("changes, message", [
    ({"components": {"tip2": {"spin": "locked"}}}, r"components.tip2.spin: .*viscous or free, got 'locked'"),
    ({"components": {"tip1": {"law": "hertz"}}}, r"components.tip1.law: .*law paper only"),
    ({"components": {"controller": {"radii": [0.01, 0.01]}}}, r"components.controller.radii: .*bound knowledge"),
    ({"initial": {"values": {"finger3.q[1]": 0.0}}}, r"'finger3.q\[1\]' is not a state the independent model knows"),
    ({"initial": {"conditions": ["tip1.dx", "tip2.f"]}}, r"initial.conditions: \['tip2.f'\] not among"),
])
def test_the_reader_refuses_what_the_model_does_not_have(files, changes, message):
    """A scenario the independent model cannot represent is refused by name, never read approximately."""
    path = variant(files["paper_3d"].parent, "paper_3d.yaml", changes, "refused")
    with pytest.raises(ScenarioReadError, match=message):
        read(path)


def test_initial_states_agree(runs):
    """The independent root finding (scipy, its own contact geometry) and blindgrasp's initialiser
    give the same consistent start: the tips just touching (dx = 0 in both), the free states equal to
    what blindgrasp's Newton tolerance allows (its residual 1e-12 m through the conditions'
    Jacobian), every given state exactly."""
    c, model, X0 = runs["c"], runs["model"], runs["X0"]
    Xb = to_mine({k: v[0] for k, v in c.items()})
    assert abs(c["tip1.dx"][0]) < 1e-12 and abs(c["tip2.dx"][0]) < 1e-12
    res = np.array(model.conditions(X0)[0]).ravel()
    assert np.max(np.abs(res)) < 1e-15
    free = [10, 4]                                               # object.x[1], finger2.q[3]
    J = np.array(model.conditions(X0)[1])[[model.condition_names.index(f"tip{i}.dx") for i in (1, 2)]][:, free]
    allowed = 1e-12 * np.abs(np.linalg.inv(J)).sum(axis=1)
    assert np.all(np.abs(X0[free] - Xb[free]) <= allowed), (X0[free] - Xb[free], allowed)
    rest = np.setdiff1d(np.arange(len(X0)), free + list(range(13, 22)))
    assert np.array_equal(X0[rest], Xb[rest])
    assert _diff(X0[13:22], Xb[13:22]) < 1e-15                # R of the same normalised quaternion


def test_the_start_moves_out_of_the_plane(runs):
    """What is compared is 3-D: the base joint turns, the plate leaves z = 0 and turns out of the
    plane, lambda_Z carries force, the tips spin about the normals, and both tips stay pressed
    (f > 0 after t = 0) in both models over the whole horizon; the base-joint start most of all."""
    c, m, name = runs["c"], runs["m"], runs["name"]
    assert runs["ours"].ok, runs["ours"].message
    assert np.allclose(runs["time"], runs["grid"], rtol=0, atol=1e-12)      # the same output instants
    f_d = runs["model"].par.f_d
    assert np.ptp(c["finger2.q[1]"]) > 1e-3                    # q_20 [rad]
    assert np.ptp(c["object.x[3]"]) > 1e-5                     # z of the mass centre [m]
    assert np.max(np.abs(c["lambdaZ1"])) > 0.5 * f_d
    assert np.max(np.abs(c["tip1.spin"])) > 0.05               # [rad/s]
    if name == "base_joint_start":
        assert min(np.ptp(c["psi"]), np.ptp(c["phi"])) > 0.3 and np.ptp(c["object.x[3]"]) > 1e-3
        assert np.max(np.abs(c["tip1.spin"])) > 1.0
    for i in (1, 2):
        for f in (c[f"tip{i}.f"], m[f"f{i}"]):
            assert np.min(f[1:]) > 0


def test_poses_agree(runs):
    """Joint angles and the plate's rotation matrix (scale 1 rad), its position (scale 0.1 m)."""
    c, X = runs["c"], runs["X"]
    for k, name in enumerate(JOINTS):
        _agree(X[:, k], c[name], _bound(1.0), name)
    for k in range(3):
        _agree(X[:, 10 + k], c[f"object.x[{k + 1}]"], _bound(0.1), f"object.x[{k + 1}]")
    for k in range(9):        # column-stacked in both
        _agree(X[:, 13 + k], c[f"object.R[{k + 1}]"], _bound(1.0), f"object.R[{k + 1}]")


def _omega(par):
    """The fastest contact oscillation [rad/s]: the plate on the tips' stiffness 2 k dx."""
    return np.sqrt(_f_slope(par) / par.M)


def test_velocities_and_estimators_agree(runs):
    """Joint rates, plate velocities (scale: omega times the poses', the contact oscillation); the
    integrated estimators (eq. 53, 54, 56) equal blindgrasp's closed forms (scale 1 N, 1 kg)."""
    c, X, par = runs["c"], runs["X"], runs["model"].par
    w = _omega(par)
    for k, name in enumerate(RATES):
        _agree(X[:, 5 + k], c[name], _bound(w), name)
    for k in range(3):
        _agree(X[:, 22 + k], c[f"object.v[{k + 1}]"], _bound(0.1 * w), f"object.v[{k + 1}]")
        _agree(X[:, 25 + k], c[f"object.w[{k + 1}]"], _bound(w), f"object.w[{k + 1}]")
    for k, name in enumerate(EST):
        _agree(X[:, 28 + k], c[name], _bound(1.0), name)


def _force_bound(par):
    """A gap error of the position bound (0.1 m scale) through df/d(dx)."""
    return _bound(0.1) * _f_slope(par)


def test_forces_agree(runs):
    """Normal forces, the rolling multipliers (lambda_Yi = F_i . t_Y, lambda_Zi = F_i . t_Z on both
    faces) and the gaps."""
    c, m, par = runs["c"], runs["m"], runs["model"].par
    fb = _force_bound(par)
    for i in (1, 2):
        _agree(m[f"f{i}"][1:], c[f"f{i}"][1:], fb, f"f{i}")
        _agree(m[f"dx{i}"], c[f"tip{i}.dx"], _bound(0.1), f"dx{i}")
        for axis in "YZ":
            _agree(m[f"lambda{axis}{i}"][1:], c[f"lambda{axis}{i}"][1:], fb, f"lambda{axis}{i}")


def test_analysis_columns_agree(runs):
    """The Deltas of eq. (51), S in the plate's axes, the orientation angles, each from the
    independent model's own formulas (docs/derivation-3d.md sec. 1, 5), against blindgrasp's columns:
    forces to the force bound, Delta M to the estimators', S to the force bound times the lever
    (0.1 m), the angles to the poses'."""
    c, m, par = runs["c"], runs["m"], runs["model"].par
    fb = _force_bound(par)
    for name in FORCES:
        _agree(m[name][1:], c[name][1:], fb, name)
    _agree(m["delta_M"], c["delta_M"], _bound(1.0), "delta_M")
    for name in MOMENTS:
        _agree(m[name], c[name], 0.1 * fb, name)
    for name in ANGLES:
        _agree(m[name], c[name], _bound(1.0), name)
    pairs = {"pair_f": m["delta_f1"] - m["delta_f2"], "pair_lambdaY": m["delta_lambdaY1"] + m["delta_lambdaY2"],
             "pair_lambdaZ": m["delta_lambdaZ1"] + m["delta_lambdaZ2"]}
    for name, mine in pairs.items():
        _agree(mine[1:], c[name][1:], 2 * fb, name)


def test_the_angles_are_the_documented_ones(runs):
    """The independent angles rebuild R = rot_y(psi) rot_z(-theta) rot_x(phi) at every sample
    (docs/derivation-3d.md sec. 1), so comparing them compares the definition, not one formula."""
    X, m = runs["X"], runs["m"]
    for k in range(0, len(X), 10):
        th, ps, ph = (m[a][k] for a in ANGLES)
        ry = np.array([[np.cos(ps), 0, np.sin(ps)], [0, 1, 0], [-np.sin(ps), 0, np.cos(ps)]])
        rz = np.array([[np.cos(th), np.sin(th), 0], [-np.sin(th), np.cos(th), 0], [0, 0, 1]])
        rx = np.array([[1, 0, 0], [0, np.cos(ph), -np.sin(ph)], [0, np.sin(ph), np.cos(ph)]])
        assert _diff(ry @ rz @ rx, X[k, 13:22].reshape(3, 3).T) < 1e-12


def test_judgement_columns_agree(runs):
    """What the judgement reads: the minimum normal force over t > 0 (contact kept) and the friction
    ratio |lambda|/f (friction_exceeded), the latter where f > f_d/10, to its error through the force
    bound: d(|lambda|/f) <= fb (1 + |lambda|/f) / f."""
    c, m, par = runs["c"], runs["m"], runs["model"].par
    fb = _force_bound(par)
    for i in (1, 2):
        assert abs(np.min(m[f"f{i}"][1:]) - np.min(c[f"f{i}"][1:])) < fb
        f, ratio = m[f"f{i}"], m[f"friction_ratio{i}"]
        on = f > 0.1 * par.f_d
        assert on.sum() > len(f) / 2
        err = np.abs(ratio[on] - c[f"friction_ratio{i}"][on])
        assert np.all(err < fb * (1 + ratio[on]) / f[on]), f"friction_ratio{i}"


def test_both_keep_the_constraints_and_the_independent_model_is_passive(runs):
    """The rolling constraints hold in both models (slip velocities to the tolerance at a velocity
    scale of 0.01 m/s); W of eq. (30) (kinetic + tips + the law's potential, the fingers' weight
    compensated) never increases over a sample beyond the integration error, and falls; R stays
    orthonormal without correction (to the tolerance)."""
    c, m = runs["c"], runs["m"]
    for name in ("tip1.slip[1]", "tip1.slip[2]", "tip2.slip[1]", "tip2.slip[2]"):
        assert np.max(np.abs(c[name])) < _bound(0.01), name
    assert np.max(np.abs(m["slip"])) < _bound(0.01)
    W = m["W"]
    assert np.all(np.diff(W) <= _bound(W[0])) and W[-1] < W[0] - 1e-3 * abs(W[0])
    assert np.max(m["R_drift"]) < _bound(1.0)


RHS_VARIANTS = {"as_scenario": {},
                "spin_free": {"components": {"tip1": {"spin": "free"}, "tip2": {"spin": "free"}}},
                "uncompensated": {"components": {"controller": {"gravity_compensation": False}}}}


@pytest.mark.parametrize("variant_name", list(RHS_VARIANTS))
def test_right_hand_sides_agree_at_random_states(files, variant_name):
    """At states off the trajectory (poses turned by up to ~0.05 rad, both tips pressed in by 2-10 um,
    random velocities that slip and spin, and once velocities that roll) blindgrasp's slip velocities
    equal the independent model's G nu, and its accelerations and multipliers (its algebraic
    variables, solved from its DAE) equal the independent model's to 1e-9 of their size: a
    discrepancy in any term (Coriolis, gyroscopic, Baumgarte, spin, law) would show here (measured
    3e-11 and 1e-12; with the spin moment dropped from one model 2.4e-7, without Baumgarte 0.35, the
    base body's inertia doubled 1.3e-2). Also with spin free and with eq. (52) uncompensated; each
    model reads the variant's file itself."""
    path = variant(files["paper_3d"].parent, "paper_3d.yaml", _deep(TIGHT, RHS_VARIANTS[variant_name]),
                   f"rhs_{variant_name}")
    prepared = prepare(Scenario.load(path))
    _, model, X0, _ = read(path)
    flat = prepared.flat
    p = flat.p_vector(None)
    assert model.par == Params.from_values(dict(zip(flat.p_names, p)),
                                           prepared.system.components["controller"].gravity_compensation)
    rng = np.random.default_rng(8)
    slip = flat.function("slip", [flat.expr(f"tip{i}.slip[{j}]") for i in (1, 2) for j in (1, 2)])
    for k in range(3):                   # three states around paper_3d's start
        Xr = X0.copy()
        Xr[0:5] += rng.normal(0, 0.05, 5)                                   # joints
        ax = rng.normal(0, 0.05, 3)                                         # plate turned by ax
        Xr[13:22] = (_rotation(ax) @ Xr[13:22].reshape(3, 3).T).T.ravel()
        Xr[5:10] = rng.normal(0, 0.5, 5)
        Xr[22:25] = rng.normal(0, 0.02, 3)
        Xr[25:28] = rng.normal(0, 0.5, 3)
        Xr[28:32] += rng.normal(0, 0.01, 4)
        Xr = _press(model, Xr, rng.uniform(2e-6, 1e-5, 2))
        G = np.array(model.constraint_matrix(Xr))
        nu = np.r_[Xr[5:10], Xr[22:28]]
        if k == 1:           # one state rolls without slip: nu projected on G's null space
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
    rows = [model.condition_names.index(f"tip{i}.dx") for i in (1, 2)]
    for _ in range(30):
        res, jac = (np.array(v) for v in model.conditions(X))
        r = res.ravel()[rows] - dx_target
        if np.max(np.abs(r)) < 1e-16:
            break
        X[idx] -= np.linalg.solve(jac[rows][:, idx], r)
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
    for name, v in zip(EST0, X[28:32]):
        p[names.index(name)] = v
    return p
