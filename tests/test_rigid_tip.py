"""RigidTip: the rigid hemispherical end (k -> infinity of SoftTip) as a holonomic, unilateral
contact. Physics asserted: the constraints hold to the solver's tolerance on the paper's grasp, the
energy W of eq. 30 never increases with no tip energy, SoftTip's trajectory approaches RigidTip's as
k grows at the rate dx ~ (f/k)^(1/2) predicts, and a rigid tip whose multiplier f reaches 0 separates
for good at the instant the analytic solution gives."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from blindgrasp.components import InitializationError, RigidTip, System
from blindgrasp.components.frames import r_X
from blindgrasp.errors import ScenarioError
from blindgrasp.fmu import FmuExportError
from blindgrasp.fmu.plant import plant_ode
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver import InitialSpec, Problem, SolverOptions
from blindgrasp.solver import prepare as prepare_problem
from cli_inprocess import blindgrasp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from contact_systems import G, FixedPlane, SlidingBlock  # noqa: E402

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
RIGID = SCENARIOS / "paper_2d_rigid.yaml"


@pytest.fixture(scope="module")
def rigid_2d():
    prepared = prepare(Scenario.load(RIGID))
    return prepared, prepared.simulate()


def test_extends_replaces_a_retyped_component_and_the_controller_binds_its_radii(rigid_2d):
    prepared, _ = rigid_2d
    spec = prepared.scenario.model.components["tip1"]
    assert spec == {"type": "RigidTip", "r": 0.010, "alpha": 50.0}          # no k, c left from paper_2d
    assert prepared.flat.bindings["controller.radii[1]"] == "tip1.r"
    assert prepared.flat.bindings["controller.radii[2]"] == "tip2.r"
    assert prepared.roles.tips == ("tip1", "tip2")


def test_paper_2d_rigid_keeps_both_constraints(rigid_2d):
    """dx = 0 and s = 0 to the solver's tolerance. Bound: IDA's local error per step on a position
    is below reltol |x| + abstol = 1e-10 x 0.1 m + 1e-12 m ~ 1e-11 m (a velocity: ~1e-10 m/s), and the
    critically damped Baumgarte terms pull any drift back within 1/alpha = 20 ms, so it cannot pile
    up: |dx| < 1e-11 m, |dx'|, |s| < 1e-9 m/s (measured: 2e-15 m, 2e-14 and 1e-13 m/s)."""
    _, r = rigid_2d
    assert r.ok and r.time[-1] == pytest.approx(6.0)
    for k in (1, 2):
        assert abs(r[f"tip{k}.dx"]).max() < 1e-11
        assert abs(r[f"tip{k}.dxd"]).max() < 1e-9
        assert abs(r[f"tip{k}.slip"]).max() < 1e-9
        assert np.all(r[f"tip{k}.f"] > 0.5)              # pressing from t = 0 on (the constraint's multiplier)
        assert np.all(r[f"tip{k}.mode"] == 0)            # rolling throughout
        assert np.all(r[f"tip{k}.elastic_energy"] == 0)


def test_paper_2d_rigid_energy_never_increases_and_it_converges(rigid_2d):
    """eq. 30 with rigid tips: dW/dt = -sum c_i |q_i'|^2 (no tip term); tolerance 1e-12 W(0) per step
    as for soft tips; W(t) - W(0) = -damping work - the constraints' power (0 to round-off)."""
    _, r = rigid_2d
    W = r["W"]
    assert np.diff(W).max() <= 1e-12 * abs(W[0])
    assert W[-1] < W[0] - 1e-3 * abs(W[0])
    assert abs(r["dissipated"]).max() < 1e-9 * (W[0] - W[-1])          # the tips dissipate nothing
    err = (W - W[0]) + r["damping_work"] + r["dissipated"]
    assert abs(err).max() < 1e-8 * (W[0] - W[-1])
    s = r.summary()
    assert s["outcome"] == "converged", s["reason"]
    for name in ("delta_f1", "delta_f2", "delta_lambda1", "delta_lambda2", "delta_N1", "delta_N2", "S"):
        assert abs(r[name][-1]) < 1e-3, name


def test_soft_tip_approaches_the_rigid_tip_as_k_grows():
    """k = 3e5 -> 3e7 -> 3e9 N/m^2, c scaled as k^(3/4) (linearised at dx0 = (f/k)^(1/2) the tip is a
    spring 2 k dx0 with a damper c dx0: damping ratio ~ c dx0 / (k dx0)^(1/2) ~ c k^(-3/4), so it
    stays as damped). The soft tip's geometry differs from the rigid one by dx ~ (f/k)^(1/2), so the
    gap in theta(t) and f_i(t) must shrink monotonically, by sqrt(100) = 10 per factor 100 in k
    (asserted 6 to 16), and stay proportional to the deformation dx."""
    horizon = ["simulation.stop_time=2.0"]
    rigid = prepare(Scenario.load(RIGID, horizon)).simulate()
    soft = prepare(Scenario.load(SCENARIOS / "paper_2d.yaml", horizon))
    at = [int(round(t / 0.005)) for t in (0.25, 0.5, 1.0, 2.0)]
    gaps, dxs = [], []
    for k in (3e5, 3e7, 3e9):
        s = (k / 3e5) ** 0.75
        r = soft.simulate({"tip1.k": k, "tip2.k": k, "tip1.c": 1000 * s, "tip2.c": 500 * s})
        assert r.ok, r.message
        gap_theta = max(abs(r["theta"][i] - rigid["theta"][i]) for i in at)
        gap_f = max(abs(r[f"f{j}"][i] - rigid[f"f{j}"][i]) for i in at for j in (1, 2))
        gaps.append((gap_theta, gap_f))
        dxs.append(max(r["tip1.dx"][at].max(), r["tip2.dx"][at].max()))
    gaps = np.array(gaps)
    for j in range(2):                                   # theta, then f
        ratios = gaps[:-1, j] / gaps[1:, j]
        assert np.all(ratios > 6) and np.all(ratios < 16), (j, gaps[:, j])
    per_dx = gaps[:, 0] / np.array(dxs)
    assert per_dx.max() < 2 * per_dx.min(), per_dx
    assert gaps[-1, 0] < 1e-3 and gaps[-1, 1] < 5e-3    # at k = 3e9: 0.3 mrad, 2 mN


# -- a rigid tip whose multiplier reaches 0: a block held on an incline by a rigid tip, with a mass m2
#    on a spring k2 inside it moving along the plane's normal n. The block cannot move (dx = 0, s = 0),
#    so the shaker is a harmonic oscillator and the tip's normal force is f = m g cos(a) - k2 y(t).

M, M2, K2, ALPHA, R = 0.1, 0.05, 100.0, 0.3, 0.01


def shaken(amplitude, on_contact_loss="continue", stop_time=0.4):
    phi = math.pi / 2 + ALPHA                            # r_X(phi): the outward normal, up off the plane
    n = np.array(r_X(phi)).ravel()
    y_eq = -M2 * G * math.cos(ALPHA) / K2                # the shaker at rest, the block held

    def build():
        s = System("shaken")
        s.add(SlidingBlock("blk", M, shaker=(M2, K2, n)))
        s.add(RigidTip("tip", r=R))
        s.add(FixedPlane("plane", phi))
        s.connect("blk.frame", "tip.frame_a")
        s.connect("tip.frame_b", "plane.frame")
        return s

    centre = R * n                                       # dx = 0: the centre at r from the plane
    values = {"blk.x[1]": centre[0], "blk.x[2]": centre[1], "blk.v[1]": 0.0, "blk.v[2]": 0.0,
              "blk.y": y_eq - amplitude, "blk.yd": 0.0}
    pr = Problem("shaken", build, InitialSpec(values), SolverOptions(), stop_time, 0.001, on_contact_loss)
    return prepare_problem(pr), y_eq


def test_rigid_tip_separates_for_good_when_f_reaches_zero():
    """f = m g cos(a) - k2 y, y = y_eq - A cos(w t), w = (k2/m2)^(1/2): f reaches 0 at
    cos(w t*) = -(m + m2) g cos(a) / (k2 A). The located separation is that instant (within 1e-6 s:
    the event search brackets to 1e-10 s, the trajectory's error at the default tolerances is ~1e-7 of
    f's swing); after it the tip stays free though the block falls back through the plane (no impact
    law: no re-contact)."""
    A = 0.03
    prepared, y_eq = shaken(A)
    r = prepared.simulate()
    assert r.ok, r.message
    w = math.sqrt(K2 / M2)
    t_star = math.acos(-(M + M2) * G * math.cos(ALPHA) / (K2 * A)) / w
    before = r.time < t_star - 1e-3
    f_exact = M * G * math.cos(ALPHA) - K2 * (y_eq - A * np.cos(w * r.time[before]))
    assert abs(r["tip.f"][before] - f_exact).max() < 1e-6 * K2 * A        # the multiplier is the normal force
    seps = [e for e in r.events if e["component"] == "tip"]
    assert len(seps) == 1 and seps[0]["after"] == "separated"
    assert seps[0]["time"] == pytest.approx(t_star, abs=1e-6)
    assert abs(seps[0]["f"]) < 1e-6
    after = r.time > seps[0]["time"]
    assert abs(r["tip.f"][after]).max() < 1e-15 and np.all(r["tip.mode"][after] == 3)   # f = 0 solved by IDA
    assert r["tip.dx"][after].max() > 1e-3               # back through the plane, still free
    s = r.summary()
    assert s["outcome"] == "contact_lost" and s["contact_lost_tip"] == "tip"
    assert s["reason"].startswith("tip lost contact") and "f reached 0" in s["reason"]


def test_rigid_tip_separation_stops_a_run_that_asks_so():
    prepared, _ = shaken(0.03, on_contact_loss="stop")
    r = prepared.simulate()
    assert r.status == "contact_lost" and "tip separated" in r.message
    assert r.time[-1] < 0.06


def test_a_rigid_tip_that_would_pull_at_the_start_starts_free():
    """A block hanging under a ceiling (the plane's normal pointing down) needs f < 0 to stay: it starts free."""
    phi = -math.pi / 2
    n = np.array(r_X(phi)).ravel()

    def build():
        s = System("ceiling")
        s.add(SlidingBlock("blk", M))
        s.add(RigidTip("tip", r=R))
        s.add(FixedPlane("plane", phi))
        s.connect("blk.frame", "tip.frame_a")
        s.connect("tip.frame_b", "plane.frame")
        return s

    values = {"blk.x[1]": R * n[0], "blk.x[2]": R * n[1], "blk.v[1]": 0.0, "blk.v[2]": 0.0}
    pr = prepare_problem(Problem("ceiling", build, InitialSpec(values), SolverOptions(), 0.05, 0.001, "continue"))
    r = pr.simulate()
    start = r.stats["contacts"]["tip"]
    assert start["mode_at_start"] == "separated" and "would pull" in start["why_at_start"]
    assert abs(r["tip.f"]).max() < 1e-15
    assert r["blk.x[2]"][-1] == pytest.approx(R * n[1] + 0.5 * G * 0.05 ** 2, rel=1e-6)   # free fall


def test_a_rigid_tip_off_its_surface_at_the_start_is_refused():
    """dx = 0 is both the initial condition and the constraint: a start 1 mm off the face names tip1.dx."""
    doc = Scenario.load(RIGID, ["initial.values.object.x[1]=0.031", "initial.free={\"finger2.q[2]\": 1.0}",
                                "initial.conditions=[\"tip2.dx\"]"])
    with pytest.raises(InitializationError, match=r"tip1\.dx = .*list it among the initial conditions"):
        prepare(doc).simulate()


def test_a_retyped_component_keeps_only_the_base_values_its_type_has(tmp_path):
    path = tmp_path / "retyped.yaml"
    path.write_text(f"extends: {SCENARIOS / 'paper_2d.yaml'}\ncomponents:\n  tip1: {{type: RigidTip}}\n")
    specs = Scenario.load(path).model.components
    assert specs["tip1"] == {"type": "RigidTip", "r": 0.010, "alpha": 50.0}     # k, c dropped; r, alpha kept
    assert specs["tip2"]["type"] == "SoftTip" and specs["tip2"]["k"] == 3.0e5


def test_a_rigid_tip_given_a_stiffness_says_which_parameters_it_has(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(f"extends: {RIGID}\ncomponents:\n  tip1: {{k: 3.0e5}}\n")
    with pytest.raises(ScenarioError, match=r"bad\.yaml:3.*component 'tip1' \(RigidTip\): unknown parameter 'k'.*"
                                            r"accepted: r, alpha"):
        Scenario.load(path)


def test_the_plant_fmu_refuses_rigid_tips_naming_them():
    with pytest.raises(FmuExportError, match=r"not the rigid tip1 \(RigidTip\), tip2 \(RigidTip\).*PlantSlave"):
        plant_ode(Scenario.load(RIGID).problem())


def test_cosimulation_with_the_idas_plant_slave_converges_at_first_order(tmp_path):
    """The plant slave integrates the DAE as it is (f a multiplier): the co-simulated run approaches
    the monolithic one as the zero-order hold's step halves, errors in theta, f1, f2 halving (>= 1.6)."""
    errors = {}
    for h in (5e-4, 2.5e-4):
        out = tmp_path / f"h{h:g}"
        p = blindgrasp("cosim", RIGID, "-o", out, "--step", h, "--compare", "-q", "--set", "simulation.stop_time=0.1")
        assert p.returncode in (0, 1), p.stderr              # 1: judged not settled within 0.1 s
        rows = (out / "compare.csv").read_text().splitlines()[1:]
        errors[h] = {r.split(",")[0]: float(r.split(",")[2]) for r in rows}
    for q in ("theta", "f1", "f2"):
        assert errors[2.5e-4][q] > 0 and errors[5e-4][q] / errors[2.5e-4][q] >= 1.6, (q, errors)
    assert errors[5e-4]["f1"] < 0.01


def test_a_rigid_tip_rolling_off_its_face_is_free_for_good():
    """paper_2d_rigid's tip 2 rolls from Y = -4.85 mm to -5.57 mm along its face: with the face 10.4 mm
    long (h2) it crosses the edge at Y = -5.2 mm (ContactModes' edge event) and is free from then on."""
    r = prepare(Scenario.load(RIGID, ["components.object.h2=0.0104", "simulation.stop_time=0.5",
                                      "simulation.on_contact_loss=continue"])).simulate()
    (edge,) = [e for e in r.events if e["component"] == "tip2"]
    assert edge["after"] == "separated" and "rolled off the face" in edge["why"]
    k = np.searchsorted(r.time, edge["time"])
    assert r["tip2.Y"][k - 1] > -5.2e-3 and abs(r["tip2.f"][k + 1:]).max() < 1e-15
    assert np.all(r["tip2.mode"][k + 1:] == 3)
    s = r.summary()
    assert s["outcome"] == "contact_lost" and s["reason"].startswith("tip2 rolled off the face")
