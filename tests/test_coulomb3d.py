"""SoftTip3D's isotropic Coulomb cone (issue 13, 3-D): the planar reduction to SoftTip's coulomb
(a stick -> slip -> stick -> slip -> stick sequence), a diagonal incline against the analytic slide,
the paper's plate and card with mu = 1, bad input, and what refuses it (co-simulation, plant FMU)."""
import math
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

from blindgrasp.components import ModelError, SoftTip3D
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario, ScenarioError
from blindgrasp.solver import SolverOptions

sys.path.insert(0, str(Path(__file__).resolve().parent))
from contact_systems import G, bisect, incline, incline3d  # noqa: E402
from conftest import SCENARIOS  # noqa: E402
from test_edges import check_edge_event, check_energy_identity, edge_events, load, parameter  # noqa: E402
from test_grasp3d import OUT_OF_PLANE, SAME, planar_3d_of  # noqa: E402

MU_S, MU_K = 0.5, 0.4
M, R_TIP = 0.1, 0.01
TIGHT = SolverOptions(reltol=1e-12, abstol=1e-14)


def check_energy(r, scale):
    """E + dissipated is constant. Bound: the integration's relative error (reltol 1e-10 by default,
    accumulated over ~1e3 steps, and the events' re-initialisations) on an energy of order `scale`."""
    total = r["E"] + r["dissipated"]
    assert np.abs(total - total[0]).max() < 1e-8 * scale


# ------------------------------------------------------------------ planar motion: SoftTip's coulomb

SHAKER = (0.05, 100.0, 0.008)       # m2 [kg], k2 [N/m], y0 [m]: pushes k2 y0 = 0.8 N along t at t = 0


@pytest.fixture(scope="module")
def shaken():
    """The block on a 11.3 deg incline (tan = 0.2 < mu_s) with a shaker along the slope: its push
    (0.8 N amplitude, 0.14 s period) adds to the weight's 0.29 N downhill and exceeds mu_s f = 0.72 N
    there, not uphill. The same system in 2-D (SoftTip) and in z = 0 in space (SoftTip3D)."""
    runs = {}
    for space in (False, True):
        prepared, n, t = incline(math.atan(0.2), contact="coulomb", mu_s=MU_S, mu_k=MU_K, shaker=SHAKER,
                                 stop_time=0.3, space=space, options=TIGHT)
        runs[space] = (prepared, prepared.simulate())
    return runs


def test_planar_3d_cone_is_the_2d_coulomb_run(shaken):
    """stick -> slip -> stick -> slip -> stick in both; the 3-D run's switch times, states, forces and
    slip distance equal the 2-D run's (1e-9 s, 1e-8; both run at reltol 1e-12, where they agree to
    ~1e-10: the two DAEs differ in their variables, so in IDA's steps); nothing leaves the plane."""
    (_, r2), (p3, r3) = shaken[False], shaken[True]
    assert r2.ok and r3.ok and np.array_equal(r2.time, r3.time)
    seq = [("stick", "slip"), ("slip", "stick")] * 2
    assert [(e["before"], e["after"]) for e in r2.events] == seq
    assert [(e["before"], e["after"]) for e in r3.events] == seq
    for e2, e3 in zip(r2.events, r3.events):
        assert abs(e2["time"] - e3["time"]) < 1e-9
        assert e3["slip_dir_after"] == pytest.approx([e2["slip_dir_after"], 0.0], abs=1e-12)
        assert e3["lambda_before"][0] == pytest.approx(e2["lambda_before"], abs=1e-8)
    assert r2.events[0]["slip_dir_after"] == -1.0         # downhill (-t), the way the push exceeded the cone
    for a, b in (("blk.x[1]", "blk.x[1]"), ("blk.x[2]", "blk.x[2]"), ("blk.v[1]", "blk.v[1]"),
                 ("blk.v[2]", "blk.v[2]"), ("blk.y", "blk.y"), ("tip.f", "tip.f"), ("tip.lambda", "tip.lambda_Y"),
                 ("tip.slip", "tip.slip_Y"), ("tip.slip_distance", "tip.slip_distance"),
                 ("tip.friction_work", "tip.friction_work"), ("tip.mode", "tip.mode"),
                 ("tip.slip_dir", "tip.slip_dir[1]")):
        assert np.abs(r2[a] - r3[b]).max() < 1e-8, (a, np.abs(r2[a] - r3[b]).max())
    for name in ("blk.x[3]", "blk.v[3]", "tip.lambda_Z", "tip.slip_Z", "tip.slip_dir[2]"):
        assert np.abs(r3[name]).max() < 1e-12, name
    # an independent location of the second onset: the 3-D run restarted in stick, bisected on the cone
    flat = p3.flat
    margin = MU_S * flat.expr("tip.f") - ca.norm_2(ca.vertcat(flat.expr("tip.lambda_Y"), flat.expr("tip.lambda_Z")))
    onset = r3.events[2]["time"]
    k = int(np.searchsorted(r3.time, onset)) - 1
    assert abs(onset - bisect(p3, r3, k, margin)) < 1e-9
    for r in (r2, r3):
        check_energy(r, (M + SHAKER[0]) * G * R_TIP)
        assert r.stats["contacts"]["tip"]["slip_distance"] > 5e-3       # it moved: the comparison sees the slip


def test_planar_paper_grasp_with_coulomb_tips_is_the_2d_run():
    """paper_2d_parallel with coulomb tips (mu = 1) over 1 s, and the same grasp built of 3-D
    components in z = 0 (tests/test_grasp3d.py's planar_3d_of): both tips start in slip and stick
    after 4.4 and 6.2 ms in both; switch times to 1e-9 s, joints, plate, forces, every Delta and
    the slip distances to 1e-8, nothing out of the plane (as the rolling comparison there)."""
    mu = [f"components.{t}.{k}={v}" for t in ("tip1", "tip2") for k, v in (("contact", "coulomb"), ("mu_s", 1.0),
                                                                            ("mu_k", 1.0))]
    two = Scenario.load(SCENARIOS / "paper_2d_parallel.yaml", overrides=["simulation.stop_time=1.0", *mu])
    doc = planar_3d_of(yaml.safe_load((SCENARIOS / "paper_2d_parallel.yaml").read_text()))
    for tip in ("tip1", "tip2"):
        doc["components"][tip].update(contact="coulomb", mu_s=1.0, mu_k=1.0)
    r2 = prepare(two).simulate()
    r3 = prepare(Scenario.from_dict(doc, source="<paper_2d_parallel coulomb in 3-D>")).simulate()
    assert r2.status == r3.status == "ok" and np.array_equal(r2.time, r3.time)
    seq = [(e["component"], e["before"], e["after"]) for e in r2.events]
    assert seq == [("tip1", "slip", "stick"), ("tip2", "slip", "stick")]
    assert [(e["component"], e["before"], e["after"]) for e in r3.events] == seq
    for e2, e3 in zip(r2.events, r3.events):
        assert abs(e2["time"] - e3["time"]) < 1e-9
    same = {**SAME, "tip1.slip_distance": "tip1.slip_distance", "tip2.slip_distance": "tip2.slip_distance",
            "tip1.mode": "tip1.mode", "tip2.mode": "tip2.mode"}
    for a, b in same.items():
        assert np.abs(r2.columns[a] - r3.columns[b]).max() < 1e-8, (a, np.abs(r2.columns[a] - r3.columns[b]).max())
    for name in OUT_OF_PLANE + ["tip1.slip_dir[2]", "tip2.slip_dir[2]"]:
        assert np.abs(r3.columns[name]).max() < 1e-10, name
    assert min(r2.stats["contacts"][t]["slip_distance"] for t in ("tip1", "tip2")) > 1e-4   # it slipped


def test_pull_off_and_push_back_in_the_plane():
    """Launched off a floor at 0.6 m/s, sliding at 0.2 m/s: separation at dx = 0, a ballistic
    flight (no force), re-contact sliding (slip along s/|s|), friction stops it (stick); the 3-D
    tip's switches are the 2-D tip's to 1e-9 s (tests/test_contact_modes.py checks the 2-D run)."""
    r2, r3 = (incline(0.0, v_normal=0.6, v_along=0.2, stop_time=0.3, space=space, contact="coulomb", mu_s=MU_S,
                      mu_k=MU_K)[0].simulate() for space in (False, True))
    assert [e["after"] for e in r3.events][:3] == ["separated", "slip", "stick"]
    assert [(e["before"], e["after"]) for e in r3.events] == [(e["before"], e["after"]) for e in r2.events]
    for e2, e3 in zip(r2.events, r3.events):
        assert abs(e2["time"] - e3["time"]) < 1e-9
    free = r3["tip.mode"] == 3
    assert free.sum() > 10 and np.all(r3["tip.f"][free] == 0)
    assert r3.stats["contacts"]["tip"]["slip_distance"] == pytest.approx(r2.stats["contacts"]["tip"]["slip_distance"],
                                                                         abs=1e-10)


# ------------------------------------------------------------------ a diagonal incline in space

@pytest.mark.parametrize("ratio", [0.99, 1.01])
def test_diagonal_incline_sticks_below_and_slips_downhill_above_mu_s(ratio):
    """Plane tilted about a horizontal axis 34 deg off x, its tangents turned 46 deg about the normal:
    downhill is (-0.199, -0.980) in (t_Y, t_Z). Below tan alpha = mu_s the tip sticks with lambda
    = m g sin alpha uphill; above it slips from t = 0 along downhill, a = g (sin - mu_k cos) there
    and none across, slip distance a T^2 / 2."""
    alpha = math.atan(ratio * MU_S)
    prepared, R, down = incline3d(alpha, contact="coulomb", mu_s=MU_S, mu_k=MU_K)
    r = prepared.simulate()
    assert r.ok and r.events == []
    plane_down = R[:, 1:].T @ down
    assert abs(plane_down[0]) > 0.15 and abs(plane_down[1]) > 0.15      # along neither tangent
    lam = np.column_stack([r["tip.lambda_Y"], r["tip.lambda_Z"]])
    acc = np.column_stack([r[f"blk.a[{j}]"] for j in (1, 2, 3)])
    along = acc @ down
    assert np.allclose(r["tip.f"], M * G * math.cos(alpha), rtol=1e-9)
    contacts = r.stats["contacts"]["tip"]
    if ratio < 1:
        assert contacts["mode_at_start"] == "stick" and np.all(r["tip.mode"] == 1)
        assert np.abs(lam - (-M * G * math.sin(alpha)) * plane_down).max() < 1e-9 * M * G
        assert np.abs(acc).max() < 1e-9 and abs(r["tip.slip_distance"][-1]) < 1e-15
    else:
        assert contacts["mode_at_start"] == "slip" and np.all(r["tip.mode"] == 2)
        assert r["tip.slip_dir[1]"][-1] == pytest.approx(plane_down[0], abs=1e-9)
        assert r["tip.slip_dir[2]"][-1] == pytest.approx(plane_down[1], abs=1e-9)
        expected = G * (math.sin(alpha) - MU_K * math.cos(alpha))
        assert np.abs(along - expected).max() < 1e-8
        assert np.abs(acc - np.outer(along, down)).max() < 1e-9                # nothing across downhill
        assert np.abs(lam + MU_K * M * G * math.cos(alpha) * plane_down).max() < 1e-9 * M * G
        assert contacts["slip_distance"] == pytest.approx(0.5 * expected * 0.2 ** 2, rel=1e-8)
        assert contacts["time_in_slip"] == pytest.approx(0.2)
    check_energy(r, M * G * R_TIP)


def test_diagonal_slide_sticks_again_at_the_analytic_time():
    """Sliding downhill at 0.3 m/s with tan alpha = 0.3 < mu_k: decelerates at g (mu_k cos - sin) and
    sticks when s . d reaches 0, at t = 0.3 / that, after 0.3 t / 2, to 1e-9 s (the event bracket is
    1e-10 s) and against an independent bisection (the slip's sign change within 1e-9 s after the
    event: continued far past its stop, to s . d = -eps, the 3-D slip's friction direction
    (s + eps d)/|s + eps d| is singular)."""
    alpha = math.atan(0.3)
    prepared, R, down = incline3d(alpha, contact="coulomb", mu_s=MU_S, mu_k=MU_K, v_down=0.3, stop_time=0.5)
    r = prepared.simulate()
    assert r.ok and [(e["before"], e["after"]) for e in r.events] == [("slip", "stick")]
    (e,) = r.events
    t_exact = 0.3 / (G * (MU_K * math.cos(alpha) - math.sin(alpha)))
    assert abs(e["time"] - t_exact) < 1e-9
    assert e["slip_dir_before"] == pytest.approx(list(R[:, 1:].T @ down), abs=1e-12)
    assert e["slip_dir_after"] == [0.0, 0.0] and e["why"] == "the slip velocity reached 0 with |lambda| <= mu_s f"
    flat = prepared.flat
    along = ca.dot(ca.vertcat(flat.expr("tip.slip_Y"), flat.expr("tip.slip_Z")), ca.DM(R[:, 1:].T @ down))
    k = int(np.searchsorted(r.time, e["time"])) - 1
    assert abs(e["time"] - bisect(prepared, r, k, along, past=e["time"] + 1e-9)) < 1e-9   # the sign changes within
    after = r.time > e["time"]
    speed = np.linalg.norm(np.column_stack([r[f"blk.v[{j}]"] for j in (1, 2, 3)]), axis=1)
    assert speed[after].max() < 1e-9 and np.all(r["tip.mode"][after] == 1)
    contacts = r.stats["contacts"]["tip"]
    assert contacts["time_in_slip"] == pytest.approx(e["time"], abs=1e-15)
    assert contacts["slip_distance"] == pytest.approx(0.3 * t_exact / 2, rel=1e-8)
    assert e["episode_slip_distance"] == pytest.approx(0.3 * t_exact / 2, rel=1e-8)
    work = r["tip.friction_work"]
    assert np.all(np.diff(work) >= -1e-12 * work[-1]) and work[-1] == pytest.approx(
        MU_K * M * G * math.cos(alpha) * 0.3 * t_exact / 2, rel=1e-8)
    check_energy(r, 0.5 * M * 0.3 ** 2)


def coulomb_point_mass(alpha, v_across, v_end=1e-6):
    """The independent model: a point mass on the incline with isotropic Coulomb friction in the
    plane's coordinates (downhill, across), v' = g sin alpha e_down - mu_k g cos alpha v/|v| (the
    normal force m g cos alpha: the block translates, its tip rests at the normal equilibrium),
    started at v = v_across e_across, integrated by scipy's Radau (rtol 1e-12) until |v| = v_end.
    Near rest v turns downhill (its angle from downhill ~ |v|^(tan / (mu_k - tan)), below 1e-12 at
    v_end) and decelerates at g (mu_k cos - sin): the stop follows v_end / that later, v_end^2 / (2 that)
    further downhill. -> (dense solution of (q_down, q_across, v_down, v_across, path length),
    stop time, rest position)."""
    from scipy.integrate import solve_ivp
    pull, grip = G * math.sin(alpha), MU_K * G * math.cos(alpha)

    def rhs(t, y):
        speed = math.hypot(y[2], y[3])
        return [y[2], y[3], pull - grip * y[2] / speed, -grip * y[3] / speed, speed]

    def slow(t, y):
        return math.hypot(y[2], y[3]) - v_end
    slow.terminal = True
    sol = solve_ivp(rhs, (0.0, 10.0), [0.0, 0.0, 0.0, v_across, 0.0], method="Radau", rtol=1e-12, atol=1e-15,
                    events=slow, dense_output=True)
    (t_end,), (y_end,) = sol.t_events[0], sol.y_events[0]
    dec = grip - pull
    return sol, t_end + v_end / dec, (y_end[0] + v_end ** 2 / (2 * dec), y_end[1], y_end[4] + v_end ** 2 / (2 * dec))


def test_a_slide_across_the_slope_is_the_isotropic_coulomb_point_mass():
    """Sliding horizontally at 0.3 m/s across a slope with tan alpha = 0.3 < mu_k: the friction turns
    with the slip velocity, against it (-mu_k f s/|s|), while the weight turns the slide downhill
    and friction stops it. Against scipy's point mass (coulomb_point_mass, rtol 1e-12): positions
    in the plane and the path slipped (slip_distance) to 1e-7 m, velocities to 1e-6 m/s, the stop
    (slip -> stick) to 1e-6 s. Bounds: the direction's guard (soft_tip3d._heading, eps = 1e-7 m/s)
    turns the friction from s/|s| by up to eps/|s| rad, which matters only in the final approach,
    |s| ~ dec (t_stop - t) with dec = g (mu_k cos - sin) ~ 1 m/s2: it moves the stop by ~eps/dec
    = 1e-7 s, the velocity by ~eps and the position by ~eps times the 0.1 s the slip takes (measured
    6e-8 s, 1e-7 m/s, 9e-9 m; IDA's own error at reltol 1e-10 is 1e-11 m, 2e-10 m/s); a factor 10
    of margin. The held rule (lambda = -mu_k f d) fails it: it stops at 0.32 s, scipy at 0.182 s.
    The velocity turns through 90 deg from the held slip_dir only as it comes to rest, so at
    most one re-anchoring (slip -> slip)."""
    alpha = math.atan(0.3)
    prepared, R, down = incline3d(alpha, contact="coulomb", mu_s=MU_S, mu_k=MU_K, v_across=0.3, stop_time=0.5)
    r = prepared.simulate()
    sol, t_stop, rest = coulomb_point_mass(alpha, 0.3)
    assert r.ok
    changes = [(e["before"], e["after"]) for e in r.events]
    assert changes in ([("slip", "stick")], [("slip", "slip"), ("slip", "stick")]), changes
    stop = r.events[-1]
    assert abs(stop["time"] - t_stop) < 1e-6
    assert stop["why"] == "the slip velocity reached 0 with |lambda| <= mu_s f"
    plane = np.column_stack([down, np.cross(R[:, 0], down)])          # (downhill, across) in space
    x = np.column_stack([r[f"blk.x[{j}]"] for j in (1, 2, 3)])
    v = np.column_stack([r[f"blk.v[{j}]"] for j in (1, 2, 3)])
    q, w = (x - x[0]) @ plane, v @ plane
    sliding = r.time < sol.t[-1]
    exact = sol.sol(r.time[sliding]).T
    assert sliding.sum() > 150 and np.abs(exact[:, 1]).max() > 0.01 and np.abs(exact[:, 0]).max() > 0.01
    assert np.abs(q[sliding] - exact[:, :2]).max() < 1e-7
    assert np.abs(w[sliding] - exact[:, 2:4]).max() < 1e-6
    assert np.abs(r["tip.slip_distance"][sliding] - exact[:, 4]).max() < 1e-7
    at_rest = r.time > stop["time"]
    assert np.abs(q[at_rest] - rest[:2]).max() < 1e-7 and np.all(r["tip.mode"][at_rest] == 1)
    assert r.stats["contacts"]["tip"]["slip_distance"] == pytest.approx(rest[2], abs=1e-7)
    # the friction against the current slip velocity, not a held direction (guard: eps/|s| <= 1e-4 rad)
    slip = np.column_stack([r["tip.slip_Y"], r["tip.slip_Z"]])
    lam = np.column_stack([r["tip.lambda_Y"], r["tip.lambda_Z"]])
    moving = sliding & (np.linalg.norm(slip, axis=1) > 1e-3)
    unit = slip[moving] / np.linalg.norm(slip[moving], axis=1)[:, None]
    assert np.abs(lam[moving] + MU_K * M * G * math.cos(alpha) * unit).max() < 2e-4 * MU_K * M * G
    turn = 1 - np.einsum("ij,j->i", unit, unit[0])
    assert turn.max() > 0.9                                         # it turned by ~90 deg
    check_energy(r, 0.5 * M * 0.3 ** 2)


# ------------------------------------------------------------------ the paper's plate and card

def _run(name, *overrides):
    return prepare(Scenario.load(SCENARIOS / f"{name}.yaml", overrides=list(overrides))).simulate()


def test_plate_with_mu_1_keeps_its_grasp():
    """paper_3d_coulomb (5 s): the tips start just touching, so both slip (f = 0 while rolling would
    need tangential force), stick within 50 ms (24 ms) and stick to the end; contact kept, the slip under a
    millimetre, |lambda|/f below mu_s in stick; not yet settled at 5 s (paper_3d needs 284 s)."""
    r = _run("paper_3d_coulomb")
    assert r.status == "ok"
    # a re-anchoring of d is a 90 deg turn of a slip: a handful (measured 1; the held direction's
    # zig-zag to rest made 649); at each onset the friction is continuous (mu_k = mu_s: the onset's d
    # makes (s + eps d)/|s + eps d| = -lambda/|lambda|; the bound is round-off on 0.1 N)
    assert sum(e["before"] == e["after"] == "slip" for e in r.events) <= 4
    onsets = [e for e in r.events if e["before"] == "stick"]
    assert onsets and all(np.allclose(e["lambda_after"], e["lambda_before"], rtol=0, atol=1e-12) for e in onsets)
    s = r.summary()
    assert s["outcome"] in ("converged", "not_settled"), s["reason"]
    assert s["reason"].startswith("Contact was kept")
    for tip in ("tip1", "tip2"):
        c = r.stats["contacts"][tip]
        assert c["mode_at_start"] == "slip" and c["mode_at_end"] == "stick" and not c["separated_at"]
        assert 0 < c["slip_distance"] < 1e-3 and 0 < c["time_in_slip"] < 0.05
        mine = [e for e in r.events if e["component"] == tip]
        assert mine[-1]["time"] < 0.05 and mine[-1]["after"] == "stick"
        late = r.time > 0.05
        assert np.all(r[f"{tip}.mode"][late] == 1) and r[f"{tip}.f"][late].min() > 0.05
        assert np.nanmax(r[f"{tip}.friction_ratio"][late]) < 1.0
        stick = (r[f"{tip}.mode"] == 1) & (r[f"{tip}.f"] > 0)
        assert np.all(r[f"{tip}.friction_ratio"][stick] <= 1.0 + 1e-9)


def test_card_with_mu_1_slips_out_over_the_faces_edges():
    """paper_3d_card_coulomb (0.1 s, on_contact_loss: continue, 0.1 ms samples): at rest the card
    needs |lambda|/f = 3 (paper_3d_card), the start more; with mu = 1 both tips slip from t = 0, at
    |lambda| = mu_k f, the card slides down through the fingers ~20 mm until tip 1's contact leaves
    its face over the edge (64.8 ms), then tip 2's: not converged, the slip in the stats and the
    event log; each edge event against a bisection, the energy identity across them
    (tests/test_edges.py's checks)."""
    prepared = load("paper_3d_card_coulomb.yaml", "simulation.stop_time=0.1")
    r = prepared.simulate()
    s = r.summary()
    assert s["outcome"] == "contact_lost" and s["reason"].startswith("tip1 slid off the face at t = 0.06475 s")
    edges = edge_events(r)
    assert [(e["component"], e["before"], e["after"]) for e in edges] == [("tip1", "slip", "separated"),
                                                                           ("tip2", "slip", "separated")]
    h = parameter(prepared, r, "object.h")
    for e in edges:
        check_edge_event(prepared, r, e, h)
        assert e["episode_slip_distance"] == e["slip_distance"] > 0.015          # one episode from t = 0
    check_energy_identity(r, ["tip1", "tip2"])
    for tip in ("tip1", "tip2"):
        c = s["contacts"][tip]
        assert c["mode_at_start"] == "slip" and c["slip_distance"] > 0.015 and c["mode_at_end"] == "separated"
        slip = (r[f"{tip}.mode"] == 2) & (r.time > 0)
        assert slip.sum() > 100
        lam = np.hypot(r[f"{tip}.lambda_Y"], r[f"{tip}.lambda_Z"])
        assert np.abs(lam - r[f"{tip}.f"])[slip].max() < 1e-12     # |lambda| = mu_k f to abstol (measured 6e-15 N)


# ------------------------------------------------------------------ bad input, and who refuses it

@pytest.mark.parametrize("kw, words", [
    ({"contact": "coulomb"}, ["'tip7' (SoftTip3D)", "coulomb", "mu_s"]),
    ({"contact": "coulomb", "mu_s": 0.5, "mu_k": 0.8}, ["'tip7'", "mu_k", "mu_s", "cannot exceed"]),
    ({"contact": "coulomb", "mu_s": -0.1}, ["'tip7'", "mu_s", ">= 0"]),
    ({"contact": "coulomb", "mu_s": 0.5, "mu_k": -1.0}, ["'tip7'", "mu_k"]),
    ({"mu_s": 0.5}, ["'tip7' (SoftTip3D)", "mu_s", "coulomb only"]),
    ({"contact": "slippery"}, ["'tip7' (SoftTip3D)", "'contact'", "rolling, coulomb"]),
])
def test_bad_friction_input_names_the_tip(kw, words):
    with pytest.raises(ModelError) as err:
        SoftTip3D("tip7", r=R_TIP, k=3e5, c=1000.0, **kw)
    assert all(w in str(err.value) for w in words), str(err.value)


def test_bad_friction_in_a_scenario_names_the_file_and_the_tip():
    with pytest.raises(ScenarioError) as err:
        Scenario.load(SCENARIOS / "paper_3d.yaml", overrides=["components.tip2.contact=coulomb"]).problem().build()
    assert "'tip2'" in str(err.value) and "mu_s" in str(err.value) and "paper_3d.yaml" in str(err.value)
    with pytest.raises(ScenarioError, match="'tip1'.*mu_k"):
        Scenario.load(SCENARIOS / "paper_3d_coulomb.yaml",
                      overrides=["components.tip1.mu_k=1.5"]).problem().build()


def test_mu_k_above_mu_s_set_in_p_is_refused_at_the_start():
    prepared, _, _ = incline3d(0.1, contact="coulomb", mu_s=MU_S, mu_k=MU_K, stop_time=0.01)
    p = np.array(prepared.flat.p_values)
    p[prepared.flat.p_index("tip.mu_k")] = 0.7
    with pytest.raises(ModelError, match="'tip'.*mu_k.*0.7"):
        prepared.simulate(p)


def test_the_plant_fmu_refuses_3d_coulomb_and_the_plant_slave_switches_it(tmp_path):
    """The plant FMU's mode rules in generated C are the 2-D tip's (slip_dir = +-1): a 3-D Coulomb
    tip is refused, naming it. The co-simulation's plant slave switches its modes inside its steps
    (cosim/plant_modes.py, on IDA; the LIMEX step locates no events and refuses it)."""
    from blindgrasp.cosim import CosimError, PlantSlave
    from blindgrasp.fmu import FmuExportError
    from blindgrasp.fmu.plant_export import export_plant
    problem = Scenario.load(SCENARIOS / "paper_3d_coulomb.yaml", ["solver.jit=false"]).problem()
    assert PlantSlave(problem).modes.hybrid.components == ["tip1", "tip2"]
    with pytest.raises(CosimError, match="method 'limex' runs rolling contacts only; tip1, tip2 switch"):
        PlantSlave(problem, method="limex")
    with pytest.raises(FmuExportError, match=r"2-D coulomb tips \(SoftTip\) only; tip1 \(SoftTip3D\), tip2"):
        export_plant(problem, tmp_path / "p.fmu", 2, "me")
    assert not (tmp_path / "p.fmu").exists()
