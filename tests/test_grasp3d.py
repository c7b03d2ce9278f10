"""The assembled 3-D grasp of Sec. VI (docs/derivation-3d.md): planar reduction to the 2-D model,
eq. (51) at rest, eq. (30), and the decisions the scenarios make (gravity compensation, spin)."""
import copy
from dataclasses import replace

import numpy as np
import pytest
import yaml

from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver import cache
from blindgrasp.solver.outcome import PAPER_QUANTITIES_3D, judge

from conftest import SCENARIOS


def _run(name, *overrides):
    prepared = prepare(Scenario.load(SCENARIOS / f"{name}.yaml", overrides=list(overrides)))
    return prepared.simulate()


def _run_compiled(name, *overrides):
    """A long run: compile the DAE first (a few s) rather than integrate it on the VM (~5x slower)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(cache, "BACKGROUND", False)
        return _run(name, *overrides)


def tail(r, fraction=0.1):
    return r.time >= r.time[-1] * (1 - fraction)


# -- planar reduction: the 3-D model confined to z = 0 is the 2-D model ---------------------------

def planar_3d_of(doc):
    """paper_2d_parallel's fingers, tips, object and law as 3-D components: finger 2 gets a base
    joint at q_20 = 0, the plate's Z inertia is the 2-D I (its X, Y inertias and the links' I_X, I_Y
    never act in planar motion), the 3-D law compensates gravity as eq. (18) does."""
    doc = copy.deepcopy(doc)
    c, ini = doc["components"], doc["initial"]
    for name, base, joint in (("finger1", [0.0, 0.0, 0.0], False), ("finger2", [0.063, 0.0, 0.0], True)):
        f = c[name]
        f.update(type="SpatialFinger", base=base, base_joint=joint,
                 inertias=[[I + 1.5e-7, 3e-7, I] for I in f["inertias"]])     # a rigid body's moments
        if joint:
            f["base_inertia"] = 2e-7
    for tip in ("tip1", "tip2"):
        c[tip]["type"] = "SoftTip3D"
    o = c["object"]
    c["object"] = {"type": "RigidObject3D", "M": o["M"], "inertia": [2.1e-5, 9e-6, o["I"]],
                   "l1": o["l1"], "l2": o["l2"], "h": o["h"], "depth": 0.02}
    c["controller"].update(type="BlindGraspController3D", c_q20=0.006, gamma_N0=0.001,
                           gravity_compensation=True)
    v = ini["values"]
    v["finger2.q[2]"] = v.pop("finger2.q[1]")
    v["finger2.q[1]"] = 0.0                                # q_20
    del v["object.theta"]
    v["object.x[3]"] = 0.0
    v["object.quat"] = [1.0, 0.0, 0.0, 0.0]
    ini["free"]["finger2.q[3]"] = ini["free"].pop("finger2.q[2]")
    doc["name"] = "paper_2d_parallel_in_3d"
    doc["simulation"]["stop_time"] = 1.0
    return doc


# 2-D column -> 3-D column; the 3-D model's finger 2 has q_20 first
SAME = {**{f"finger1.q[{k}]": f"finger1.q[{k}]" for k in (1, 2, 3)},
        "finger2.q[1]": "finger2.q[2]", "finger2.q[2]": "finger2.q[3]",
        "object.x[1]": "object.x[1]", "object.x[2]": "object.x[2]", "object.theta": "theta",
        "f1": "f1", "f2": "f2", "lambda1": "lambdaY1", "lambda2": "lambdaY2",
        "delta_f1": "delta_f1", "delta_f2": "delta_f2",
        "delta_lambda1": "delta_lambdaY1", "delta_lambda2": "delta_lambdaY2",
        "delta_N1": "delta_N1", "delta_N2": "delta_N2", "delta_M": "delta_M", "S": "S_Z", "dY": "dY",
        "W": "W", "tip1.lambda": "tip1.lambda_Y", "tip2.lambda": "tip2.lambda_Y"}
OUT_OF_PLANE = ["finger2.q[1]", "object.x[3]", "psi", "phi", "lambdaZ1", "lambdaZ2", "delta_lambdaZ1",
                "delta_lambdaZ2", "delta_N0", "S_X", "S_Y", "dZ"]


@pytest.fixture(scope="module")
def planar_pair():
    text = (SCENARIOS / "paper_2d_parallel.yaml").read_text()
    two = Scenario.load(SCENARIOS / "paper_2d_parallel.yaml", overrides=["simulation.stop_time=1.0"])
    three = Scenario.from_dict(planar_3d_of(yaml.safe_load(text)), source="<paper_2d_parallel in 3-D>")
    return prepare(two).simulate(), prepare(three).simulate()


def test_planar_motion_reproduces_the_2d_model(planar_pair):
    """Joint angles, plate pose, contact forces and every Delta of the 3-D model with all motion in
    the vertical plane equal the 2-D model's (solver/diagnostics.py) over 1 s, to 1e-8. In the plane
    the links' I_X, I_Y, the plate's I_X, I_Y, the spin law and the base inertia never act, so this
    cannot see them; tests/test_independent3d.py checks the out-of-plane coupling (a swap of those
    axes, spin freed or the base inertia x5000 fail it by orders of magnitude, docs/derivation-3d.md
    sec. 9)."""
    r2, r3 = planar_pair
    assert r2.status == r3.status == "ok"
    assert np.array_equal(r2.time, r3.time)
    for a, b in SAME.items():
        err = np.max(np.abs(r2.columns[a] - r3.columns[b]))
        assert err < 1e-8, (a, b, err)
    for name in OUT_OF_PLANE:                           # round-off only (forces ~1 N, angles ~0.1 rad)
        assert np.max(np.abs(r3.columns[name])) < 1e-10, (name, np.max(np.abs(r3.columns[name])))


def test_planar_motion_moves_the_diagnostics(planar_pair):
    """The comparison above is not trivially passed: the compared quantities move by O(1) of their
    scale over the run (Delta f'_i from about -2 N towards 0, theta by ~0.05 rad)."""
    _, r3 = planar_pair
    assert np.ptp(r3.columns["delta_f1"]) > 1.0 and np.ptp(r3.columns["theta"]) > 1e-2


# -- the paper's 3-D cases: contact kept, settled to constants paired as eq. (51), W non-increasing ---

@pytest.fixture(scope="module")
def paper_3d():
    return _run_compiled("paper_3d")            # 400 s of the 5 mm plate (~40 s wall, compiled)


# The claims on paper_3d's rest need its whole 400 s (the roll phi settles last, from 284 s on): a
# slow run, started first and kept on one pytest-xdist worker (the one fixture for all its tests)
SLOW = [pytest.mark.slow, pytest.mark.xdist_group("paper_3d")]


@pytest.fixture(scope="module")
def paper_3d_card():
    return _run("paper_3d_card")                # 60 s of the softened card (~1 s wall)


CASES = [pytest.param("paper_3d", marks=SLOW),        # (the card's: on the worker of the module's others)
         pytest.param("paper_3d_card", marks=pytest.mark.xdist_group("test_grasp3d"))]
DELTAS = ["delta_f1", "delta_f2", "delta_lambdaY1", "delta_lambdaY2", "delta_lambdaZ1", "delta_lambdaZ2",
          "delta_N1", "delta_N2", "delta_N0"]
# Bounds on the principal variables at the end of the horizon: the largest change over the last 10 %
# (band) and the mean rate over the last 10 % of the horizon (rate), per unit; the card's forces are
# ten times smaller (f_d = 0.01 N).
BANDS = {"paper_3d": {"N": 1e-4, "kg": 1e-5, "N.m": 1e-6, "rad": 1e-4, "m": 1e-5},
         "paper_3d_card": {"N": 1e-6, "kg": 1e-7, "N.m": 1e-8, "rad": 1e-6, "m": 1e-7}}
PRINCIPAL = {**{d: "N" for d in DELTAS}, "delta_M": "kg", "S_Y": "N.m", "S_Z": "N.m",
             **{a: "rad" for a in ("theta", "psi", "phi")}, **{x: "m" for x in ("x_obj", "y_obj", "z_obj")}}


@pytest.fixture(params=CASES)
def case(request):
    return request.param, request.getfixturevalue(request.param)


def test_contact_kept_throughout(case):
    """f_i > 0 for every t > 0 and no tip separates (the runs start with the tips just touching)."""
    name, r = case
    assert r.status == "ok" and r.time[-1] == pytest.approx(r.info["stop_time"])
    later = r.time > 0
    assert r.columns["f1"][later].min() > 0 and r.columns["f2"][later].min() > 0, name
    assert not [e for e in r.events if e.get("after") == "separated"]


def test_principal_variables_settle_to_constants(case):
    """Every Delta of eq. (51), S_Y, S_Z and the plate's pose change by less than the band over the
    last 10 % of the horizon, and their rate over the last second is below band / (0.1 T) (paper_3d:
    2.5e-6 N/s, 2.5e-6 rad/s; the card: 1.7e-7 N/s, 1.7e-7 rad/s)."""
    name, r = case
    k = tail(r)
    window = r.time[-1] - r.time[k][0]
    last = r.time >= r.time[-1] - 1.0
    for q, unit in PRINCIPAL.items():
        band = BANDS[name][unit]
        y = r.columns[q]
        assert np.ptp(y[k]) < band, (name, q, np.ptp(y[k]))
        assert abs(y[-1] - y[last][0]) < band / window, (name, q, abs(y[-1] - y[last][0]))


def test_rest_is_paired_as_eq_51(case):
    """At rest the plate's force balance pairs the Deltas: Delta f_1 = Delta f_2, Delta lambda_Y1 =
    -Delta lambda_Y2, Delta lambda_Z1 = -Delta lambda_Z2, to 1e-6 of f_d; they are constants, not
    zero (the 3-D grasp has 5 joints for 10 Deltas), and the motion was genuinely 3-D."""
    name, r = case
    c = r.columns
    fd = 0.1 if name == "paper_3d" else 0.01
    for pair in ("pair_f", "pair_lambdaY", "pair_lambdaZ"):
        assert abs(c[pair][-1]) < 1e-6 * fd, (name, pair, c[pair][-1])
    assert abs(c["delta_lambdaZ1"][-1]) > 0.1 * fd and abs(c["delta_N0"][-1]) > 0.1 * fd
    assert abs(c["psi"][-1]) > 1e-3 and abs(c["phi"][-1]) > 1e-3
    assert c["psi"][0] == pytest.approx(np.radians(10), abs=1e-9) and abs(c["phi"][0]) < 1e-12


def test_judged_converged(case):
    """The judged outcome of the rolling model (friction not judged): converged."""
    name, r = case
    s = judge(r, replace(r.info["judgement"], friction_limit=None))
    assert s["outcome"] == "converged", s["reason"]
    assert s["contact_kept"] and set(s["settled"]) == set(PAPER_QUANTITIES_3D)


@pytest.mark.slow
@pytest.mark.xdist_group("paper_3d")
def test_card_at_rest_needs_more_friction_than_a_pad_has(paper_3d, paper_3d_card):
    """A finding, not a target: from the 10 deg yaw the card's rest state needs |lambda|/f = 3.0
    (the 5 mm plate's 0.58), so judged with mu = 1 the card reads friction_exceeded."""
    ratio = lambda r, i: np.hypot(r[f"lambdaY{i}"][-1], r[f"lambdaZ{i}"][-1]) / r[f"f{i}"][-1]
    assert max(ratio(paper_3d, i) for i in (1, 2)) < 1.0
    assert min(ratio(paper_3d_card, i) for i in (1, 2)) > 1.5
    assert judge(paper_3d)["outcome"] == "converged"
    assert judge(paper_3d_card)["outcome"] == "friction_exceeded"


def test_energy_W_never_increases(case):
    """W of eq. (30) in 3-D: non-increasing at every output step, and W(t) - W(0) equals minus the
    damping and tip dissipation integrated by IDAS."""
    name, r = case
    W = r.columns["W"]
    assert np.diff(W).max() <= 1e-12 * abs(W[0]), name
    lost = r.columns["damping_work"] + r.columns["dissipated"]
    assert np.max(np.abs(W - W[0] + lost)) < 1e-8 * (W[0] - W[-1]), name
    assert W[0] - W[-1] > 0.01 * abs(W[0])            # it did dissipate


# -- the Delta's are what the closed loop is made of (docs/derivation-3d.md, sec. 5) -----------------

def _at(r, name, k, n=None):
    return np.array([r.columns[f"{name}[{j + 1}]"][k] for j in range(n)]) if n else r.columns[name][k]


EPS_NEWTON = 0.33          # IDAS's nonlinear convergence coefficient (its default, as the solver runs)


def newton_bound(scale, name, coefficient=1.0):
    """What IDAS leaves of an algebraic equation in the run `name`: it ends a step's Newton iteration
    when the estimated distance to the solution is EPS_NEWTON in the WRMS norm with weights
    1/(reltol |y_j| + abstol) over the N unknowns (x and z), so one unknown may be off by up to
    EPS_NEWTON sqrt(N) (reltol |y_j| + abstol). The plate's Newton-Euler equations are algebraic
    (a, dw) and linear in the unknowns they hold (accelerations, multipliers lambda): their residual
    at a sample is below EPS_NEWTON sqrt(N) (reltol scale + abstol coefficient) for terms whose sizes
    add up to `scale`, the largest coefficient of an unknown being `coefficient`. The residual is the
    Newton test's, not round-off's: with the coefficient tightened tenfold (nonlin_conv_coeff 0.033)
    it drops 8.5x (measured, 10 s of the card), and a looser reltol leaves less (1e-8: 3e-13 N
    against 2.6e-12 N at 1e-10), so no bound of 1e-12 N fits every machine's iterations."""
    sc = Scenario.load(SCENARIOS / f"{name}.yaml")
    flat = sc.problem().build().flatten()
    o = sc.solver_options()
    return EPS_NEWTON * np.sqrt(flat.x.numel() + flat.z.numel()) * (o.reltol * scale + o.abstol * coefficient)


def test_plate_closed_loop_reads_in_the_deltas(paper_3d_card):
    """At every sample of a 3-D run: M x'' = -sum dF_i and I w' + w x I w = -sum (c_i - x) x dF_i + S
    - sum m_ni n_i, with dF_i = df_i n_i + dlambda_Yi t_Y + dlambda_Zi t_Z and S = R (S_X, S_Y, S_Z),
    to what IDAS's Newton iteration leaves of the plate's equations (newton_bound) at the size of
    their terms (the multipliers enter the force balance with coefficient 1, the moment balance
    with the lever arms |c_i - x|)."""
    r = paper_3d_card
    M, I = 1.333e-3, np.diag([3.2214e-7, 4.4544e-8, 2.7782e-7])
    worst_f = worst_m = scale_f = scale_m = arm = 0.0
    for k in range(0, len(r.time), 50):
        R = _at(r, "object.R", k, 9).reshape(3, 3, order="F")
        x, a = _at(r, "object.x", k, 3), _at(r, "object.a", k, 3)
        w, dw = _at(r, "object.w", k, 3), _at(r, "object.dw", k, 3)
        n = [-R[:, 0], R[:, 0]]
        S = R @ np.array([_at(r, f"S_{c}", k) for c in "XYZ"])
        force, moment = M * a, R @ I @ R.T @ dw + np.cross(w, R @ I @ R.T @ w)
        forces, moments = [force], [moment, S]
        moment = moment - S
        for i in (1, 2):
            dF = (_at(r, f"delta_f{i}", k) * n[i - 1] + _at(r, f"delta_lambdaY{i}", k) * R[:, 1]
                  + _at(r, f"delta_lambdaZ{i}", k) * R[:, 2])
            arm = max(arm, np.linalg.norm(_at(r, f"tip{i}.contact", k, 3) - x))
            lever = np.cross(_at(r, f"tip{i}.contact", k, 3) - x, dF)
            spin = _at(r, f"tip{i}.spin_moment", k) * n[i - 1]
            force += dF
            moment += lever + spin
            forces.append(dF)
            moments += [lever, spin]
        worst_f, worst_m = max(worst_f, np.abs(force).max()), max(worst_m, np.abs(moment).max())
        scale_f = max(scale_f, sum(np.abs(t).max() for t in forces))
        scale_m = max(scale_m, sum(np.abs(t).max() for t in moments))
    assert scale_f > 1e-3 and scale_m > 1e-6                          # forces ~1e-2 N, moments ~1e-5 N m
    bound_f, bound_m = newton_bound(scale_f, "paper_3d_card"), newton_bound(scale_m, "paper_3d_card", arm)
    assert worst_f < bound_f and worst_m < bound_m, (worst_f, bound_f, worst_m, bound_m)


@pytest.mark.slow
@pytest.mark.xdist_group("paper_3d")
def test_finger_closed_loop_at_rest_balances_in_the_deltas(paper_3d):
    """Near rest (end of paper_3d; the fingers still tremble at q'' ~ 1e-4 rad/s^2, so H q'' and
    C q' are kept, the velocity-squared terms are below 1e-15) each finger's closed loop reads
        H q'' + C q' = J_0^T dF - (dM g/2) J_0^T e_y - rho J_w^T (n x dLambda) - r dN e - r_2 dN_0 e_0,
    which checks delta_N1, delta_N2 and delta_N0 (the base joint's) in 3-D, off the plane."""
    from blindgrasp.components import kinematics3d as kin3
    from blindgrasp.components.frames3d import angular_velocity
    import casadi as ca
    r, k = paper_3d, -1
    system = Scenario.load(SCENARIOS / "paper_3d.yaml").problem().build()
    R = _at(r, "object.R", k, 9).reshape(3, 3, order="F")
    n, tY, tZ = [-R[:, 0], R[:, 0]], R[:, 1], R[:, 2]
    dM, g, rad = _at(r, "delta_M", k), 9.81, 0.010
    assert abs(_at(r, "finger2.q[1]", k)) > 1e-3                      # the base joint has turned
    for i in (1, 2):
        f = system.components[f"finger{i}"]
        q, qd = ca.SX.sym("q", f.n), ca.SX.sym("qd", f.n)
        J = ca.jacobian(kin3.tip_position(f.geometry, q), q)
        Jw = ca.jacobian(angular_velocity(kin3.tip_rotation(f.geometry, q), q, qd), qd)
        K = kin3.kinetic_energy(f.geometry, f.masses, f.inertias, q, qd)
        K += 0.5 * f.value("base_inertia") * qd[0] ** 2 if f.geometry.base_joint else 0
        H = ca.hessian(K, qd)[0]
        J, Jw, H = (np.array(m) for m in ca.Function("J", [q], [f.numeric(J), f.numeric(Jw), f.numeric(H)])(
            _at(r, f"finger{i}.q", k, f.n)))
        dL = _at(r, f"delta_lambdaY{i}", k) * tY + _at(r, f"delta_lambdaZ{i}", k) * tZ
        dF = _at(r, f"delta_f{i}", k) * n[i - 1] + dL
        rho = rad - _at(r, f"tip{i}.dx", k)
        e0 = np.array([1.0] + [0.0] * (f.n - 1)) if f.geometry.base_joint else np.zeros(f.n)
        e = 1 - e0
        terms = [J.T @ dF, -dM * g / 2 * J.T[:, 1], -rho * Jw.T @ np.cross(n[i - 1], dL),
                 -rad * _at(r, f"delta_N{i}", k) * e, -rad * _at(r, "delta_N0", k) * e0,
                 -0.006 * _at(r, f"finger{i}.qd", k, f.n),           # c_i = c_q20 = 0.006 (Table IV)
                 -H @ _at(r, f"finger{i}.qdd", k, f.n)]
        scale = sum(np.abs(t).max() for t in terms)
        # the unknowns (q'', the multipliers in dF) enter with the coefficients of H and J
        bound = newton_bound(scale, "paper_3d", max(np.abs(J).max(), np.abs(H).max(), rad))
        assert scale > 1e-4 and np.abs(sum(terms)).max() < bound, (i, sum(terms), scale, bound)


# -- the decisions the scenarios make ------------------------------------------------------------

UPRIGHT = ["initial.values.finger1.q=[10 deg, 10.6 deg]", "initial.values.finger2.q[2]=10 deg",
           "initial.values.object.x[2]=0.081834", "initial.free.finger2.q[3]=10 deg",
           "simulation.stop_time=0.3"]


def test_eq_52_without_gravity_compensation_drops_the_card():
    """Eq. (52) as printed has no g_i(q_i): from fingers standing nearly upright (joints at 10 deg,
    where their weight pulls them apart) tip 2 separates at t = 0; compensated as eq. (18), the same
    start holds the card (docs/derivation-3d.md, sec. 7)."""
    bare = _run("paper_3d_card", *UPRIGHT, "components.controller.gravity_compensation=false")
    assert bare.status == "contact_lost" and bare.time[-1] < 1e-3
    held = _run("paper_3d_card", *UPRIGHT)
    assert held.status == "ok" and held.columns["f1"][1:].min() > 0 and held.columns["f2"][1:].min() > 0


@pytest.mark.xdist_group("paper_3d")            # after paper_3d's compile of the same structure: loaded
def test_stiff_card_keeps_swinging_where_the_softened_one_settles(paper_3d_card):
    """The finding of docs/derivation-3d.md sec. 8: with Table III's k = 3e9 and f_d = 0.1 N the card
    keeps a roll swing about the line through the contacts (e-folding ~550 s) that the softened card
    (Tables V-VI) damps within seconds; contact is kept in both. 10 s of the stiff card show it (its
    swing over the last 10 % of the horizon: 0.137 rad at 10 s, 0.127 rad at 60 s)."""
    stiff = _run_compiled("paper_3d_card_stiff", "simulation.stop_time=10")
    assert stiff.status == "ok" and stiff.columns["f1"][1:].min() > 0.05
    swing = lambda r: np.ptp(r.columns["phi"][tail(r)])
    soft = paper_3d_card.columns["phi"][paper_3d_card.time <= 60]
    assert swing(stiff) > 0.05 and np.ptp(soft[-int(0.1 * len(soft)):]) < 1e-6
    s = judge(stiff)
    assert s["outcome"] == "not_settled" and not s["settled"]["phi"] and s["contact_kept"]


def test_W_without_gravity_compensation_keeps_the_fingers_weight():
    """Uncompensated (eq. 52 as printed) W keeps the fingers' gravity potential and is still the
    Lyapunov function of eq. (30): non-increasing, balancing the losses (the card from its scenario
    pose, where it holds: Delta M takes up the fingers' weight). Uncompensated, the fingers sag at
    t = 0 (dx'' = -0.75 .. -1.0 m/s^2 in every combination of modes): both tips leave the card at once,
    and the controller's push brings them back about 1 ms later; from then on the grasp holds."""
    r = _run("paper_3d_card", "components.controller.gravity_compensation=false", "simulation.stop_time=5",
             "simulation.on_contact_loss=continue")
    assert r.status == "ok" and r.columns["delta_M"][-1] > 0.02          # 15 times the card's mass
    switches = [(e["component"], e["after"]) for e in r.events]
    # both leave at t = 0 (which the search takes first is the round-off of equal sags), then re-touch
    assert sorted(switches[:2]) == [("tip1", "separated"), ("tip2", "separated")]
    assert switches[2:] == [("tip1", "rolling"), ("tip2", "rolling")]
    assert r.events[0]["time"] == r.events[1]["time"] == 0 and 5e-4 < r.events[-1]["time"] < 2e-3
    W = r.columns["W"]
    assert np.diff(W).max() <= 1e-12 * abs(W[0])
    assert np.max(np.abs(W - W[0] + r.columns["damping_work"] + r.columns["dissipated"])) < 1e-8 * (W[0] - W[-1])
