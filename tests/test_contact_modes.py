"""Hybrid contact: friction cone, stick-slip, separation and re-contact, located in time."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from blindgrasp.components import ModelError, SoftTip
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario, ScenarioError

sys.path.insert(0, str(Path(__file__).resolve().parent))
from contact_systems import G, bisect, incline  # noqa: E402

MU_S, MU_K = 0.5, 0.4


def along(r, name, t):
    return r[f"{name}[1]"] * t[0] + r[f"{name}[2]"] * t[1]


# ------------------------------------------------------------------ friction cone on an incline

@pytest.mark.parametrize("ratio", [0.99, 1.01])
def test_sticks_below_and_slips_above_tan_alpha_mu_s(ratio):
    alpha = math.atan(ratio * MU_S)
    prepared, n, t = incline(alpha, contact="coulomb", mu_s=MU_S, mu_k=MU_K)
    r = prepared.simulate()
    assert r.ok and r.events == []
    mode = r.stats["contacts"]["tip"]["mode_at_start"]
    a_t, v_t = along(r, "blk.a", t), along(r, "blk.v", t)
    assert np.allclose(r["tip.f"], 0.1 * G * math.cos(alpha), rtol=1e-9)       # normal equilibrium
    if ratio < 1:
        assert mode == "stick" and np.all(r["tip.mode"] == 1)
        assert np.abs(v_t).max() < 1e-12
        assert np.allclose(r["tip.lambda"], 0.1 * G * math.sin(alpha), rtol=1e-9)   # inside the cone
        assert abs(r["tip.slip_distance"][-1]) < 1e-15
    else:
        assert mode == "slip" and np.all(r["tip.mode"] == 2)
        expected = -G * (math.sin(alpha) - MU_K * math.cos(alpha))               # downhill: along -t
        assert np.abs(a_t - expected).max() < 1e-8
        assert r["tip.slip_distance"][-1] == pytest.approx(-0.5 * expected * 0.2 ** 2, rel=1e-8)
    E = r["E"] + r["dissipated"]
    assert np.abs(E - E[0]).max() < 1e-8 * 0.1 * G * 0.01


def test_restick_time_matches_the_analytic_value_and_an_independent_bisection():
    """Sliding downhill at 0.3 m/s with tan alpha < mu_k: decelerates at g (mu_k cos a - sin a), sticks."""
    alpha = math.atan(0.3)
    prepared, n, t = incline(alpha, contact="coulomb", mu_s=MU_S, mu_k=MU_K, v_along=-0.3, stop_time=0.5)
    r = prepared.simulate()
    assert r.ok and [(e["before"], e["after"]) for e in r.events] == [("slip", "stick")]
    t_event = r.events[0]["time"]
    t_exact = 0.3 / (G * (MU_K * math.cos(alpha) - math.sin(alpha)))
    assert abs(t_event - t_exact) < 1e-9
    k = int(np.searchsorted(r.time, t_event)) - 1
    assert abs(t_event - bisect(prepared, r, k, "tip.slip")) < 1e-9
    after = r.time > t_event
    assert np.abs(along(r, "blk.v", t)[after]).max() < 1e-9 and np.all(r["tip.mode"][after] == 1)
    assert r.stats["contacts"]["tip"]["time_in_slip"] == pytest.approx(t_event, abs=1e-15)
    assert r.stats["contacts"]["tip"]["slip_distance"] == pytest.approx(0.3 * t_exact / 2, rel=1e-8)
    work = r["tip.friction_work"]
    assert np.all(np.diff(work) >= -1e-12 * work[-1]) and work[-1] > 0   # dissipates (Baumgarte residue ~1e-15 J)
    E = r["E"] + r["dissipated"]
    assert np.abs(E - E[0]).max() < 1e-8 * 0.5 * 0.1 * 0.3 ** 2


# ------------------------------------------------------------------ separation and re-contact

@pytest.mark.parametrize("contact", [{}, {"contact": "coulomb", "mu_s": MU_S, "mu_k": MU_K}])
def test_pull_off_and_push_back(contact):
    """Launched off a floor: separation at dx = 0, a ballistic flight, re-contact at dx = 0 again."""
    v_along = 0.2 if contact else 0.0             # a rolling tip must start without slip
    prepared, n, t = incline(0.0, c=0.0, v_normal=0.6, v_along=v_along, stop_time=0.3, **contact)
    r = prepared.simulate()
    assert r.ok and "contact lost at t = " in r.message
    st = r.stats["contacts"]["tip"]
    assert len(st["separated_at"]) >= 1 and len(st["recontact_at"]) >= 1
    t_s, t_r = st["separated_at"][0], st["recontact_at"][0]
    k = int(np.searchsorted(r.time, t_s)) - 1
    assert abs(t_s - bisect(prepared, r, k, "tip.dx")) < 1e-9
    free = (r.time > t_s) & (r.time < t_r)
    assert free.sum() > 10
    assert np.all(r["tip.f"][free] == 0) and np.abs(r["tip.lambda"][free]).max() < 1e-20   # no force in flight
    assert np.allclose(r["blk.a[2]"][free], G, rtol=1e-12) and np.all(r["tip.mode"][free] == 3)
    # the flight: the normal coordinate is a parabola leaving and returning at dx = 0
    v_sep = -(r["blk.v[2]"][k + 1] - G * (r.time[k + 1] - t_s))
    assert t_r - t_s == pytest.approx(2 * v_sep / G, rel=1e-8)
    # the energy identity to the integration error: each step's local error is below reltol of the
    # state, so the identity's error grows at most linearly with the steps (measured: 2.4e-10 J after
    # 794 steps with events on every step, 7.7e-11 J after 4787 with events at the samples)
    E = r["E"] + r["dissipated"]
    solver = r.stats["solver"]
    bound = solver["steps"] * solver["reltol"] * 0.5 * 0.1 * (0.6 ** 2 + v_along ** 2)
    assert np.abs(E - E[0]).max() < bound
    if contact:                                    # touched down sliding: slip, then friction stops it
        modes = [e["after"] for e in r.events]
        assert modes[:3] == ["separated", "slip", "stick"]
        assert r["tip.friction_work"][-1] > 0


def test_separation_stops_the_run_located_in_time():
    prepared, n, t = incline(0.0, c=20.0, v_normal=0.6, stop_time=0.3, on_contact_loss="stop")
    r = prepared.simulate()
    assert r.status == "contact_lost"
    t_s = r.events[-1]["time"]
    assert r.message == f"contact lost at t = {t_s:.9g} s (tip separated)"
    assert r.time[-1] < t_s <= r.time[-1] + 0.001                       # samples up to the event
    assert r.stats["contacts"]["tip"]["separated_at"] == [t_s]


# ------------------------------------------------------------------ the paper's grasp with friction

def paper(*overrides):
    return prepare(Scenario.load(Path(__file__).resolve().parent.parent / "scenarios" / "paper_2d.yaml",
                                 ["solver.jit=false", *overrides]))


def coulomb(mu):
    return [f"components.{tip}.{k}={v}" for tip in ("tip1", "tip2")
            for k, v in (("contact", "coulomb"), ("mu_s", mu), ("mu_k", mu))]


@pytest.fixture(scope="module")
def paper_coulomb():
    return paper(*coulomb(1.0))


def test_paper_start_slips_without_chatter_and_keeps_the_energy_identity(paper_coulomb):
    r = paper_coulomb.simulate()
    assert r.ok
    st = r.stats["contacts"]
    assert st["tip1"]["mode_at_start"] == st["tip2"]["mode_at_start"] == "slip"    # f = 0, lambda != 0
    times = [e["time"] for e in r.events]
    assert times == sorted(times) and len(times) < 10 and min(times) > 1e-4      # no Zeno at t = 0
    assert all(e["after"] != "separated" for e in r.events)
    lost = (r["W"] - r["W"][0]) + r["damping_work"] + r["dissipated"]
    assert np.abs(lost).max() < 1e-8 * r["W"][0]
    for tip in ("tip1", "tip2"):
        dw = np.diff(r[f"{tip}.friction_work"])
        assert dw.min() >= -1e-7 * r[f"{tip}.friction_work"][-1], dw.min()     # Baumgarte residue in stick


def test_coulomb_approaches_rolling_as_mu_grows(paper_coulomb, paper_2d):
    _, rolling = paper_2d
    diffs = []
    for mu in (10.0, 100.0, 1000.0):
        p = np.array(paper_coulomb.flat.p_values)
        for tip in ("tip1", "tip2"):
            for k in ("mu_s", "mu_k"):
                p[paper_coulomb.flat.p_index(f"{tip}.{k}")] = mu
        r = paper_coulomb.simulate(p)
        assert r.ok
        diffs.append(max(abs(r[q][-1] - rolling[q][-1]) for q in ("theta", "dY")))
    print("coulomb - rolling at t = 6 s, mu = 10, 100, 1000:", diffs)
    assert diffs[0] > diffs[1] > diffs[2] and diffs[2] < 0.3 * diffs[0]


def test_heavy_object_slides_out_when_the_run_continues():
    """M = 1 kg: with rolling tips tip2 separates and touches again 0.4 ms later, and only the
    unlimited friction of rolling catches the object (|lambda_2|/f_2 > 3 at the end: no pad gives
    that); with Coulomb tips (mu = 1) the object slides down through the grasp while both tips slip,
    until tip 2's contact slides off its face (tests/test_edges.py) and the object falls."""
    cont = ("components.object.M=1.0", "simulation.on_contact_loss=continue", "simulation.stop_time=0.5")
    r = paper(*cont).simulate()
    assert r.ok and "contact lost at t = " in r.message
    st = r.stats["contacts"]["tip2"]
    assert len(st["separated_at"]) == len(st["recontact_at"]) == 1
    assert 0 < st["recontact_at"][0] - st["separated_at"][0] < 1e-3
    assert r["friction_ratio2"][-1] > 3 and r["object.x[2]"][-1] - r["object.x[2]"][0] < 0.02
    r = paper(*coulomb(1.0), *cont).simulate()
    assert r.ok
    assert r["object.x[2]"][-1] - r["object.x[2]"][0] > 0.05            # slides down (y down) by > 5 cm
    st = r.stats["contacts"]
    assert st["tip2"]["separated_at"] and st["tip2"]["separated_at"][0] < 0.1   # off the 50 mm face
    for tip in ("tip1", "tip2"):
        assert st[tip]["time_in_slip"] > 0.05 and abs(st[tip]["slip_distance"]) > 0.01


# ------------------------------------------------------------------ normal force laws

@pytest.mark.parametrize("law, k", [("paper", 3e5), ("hertz", 1.3e4), ("linear", 550.0)])
def test_force_law_energy_and_contact(law, k):
    expo = {"paper": 2, "hertz": 1.5, "linear": 1}[law]
    prepared, n, t = incline(0.0, k=k, c=5.0, law=law, dx0=1e-3, stop_time=0.2)
    r = prepared.simulate()
    assert r.ok
    dx = r["tip.dx"]
    assert np.allclose(r["tip.f"][0], k * 1e-3 ** expo, rtol=1e-12)
    E = r["E"] + r["dissipated"]
    assert np.abs(E - E[0]).max() < 1e-8 * 0.1 * G * 0.01                  # of m g r
    assert np.ptp(dx) > 1e-4                                                    # it oscillates on the law
    grasp = paper(f"components.tip1.law={law}", f"components.tip2.law={law}", f"components.tip1.k={k}",
                  f"components.tip2.k={k}", "simulation.stop_time=2.0").simulate()
    assert grasp.ok and (grasp["f1"][1:] > 0).all() and (grasp["f2"][1:] > 0).all()
    lost = (grasp["W"] - grasp["W"][0]) + grasp["damping_work"] + grasp["dissipated"]
    assert np.abs(lost).max() < 1e-8 * grasp["W"][0]


# ------------------------------------------------------------------ progress and bad input

def test_progress_segments_and_same_result(paper_2d):
    prepared, rolling = paper_2d
    ticks = []
    r = prepared.simulate(progress=lambda done, end: ticks.append((done, end)))
    assert r.ok and len(ticks) >= 50 and ticks[-1] == (pytest.approx(6.0), 6.0)
    steps = np.diff([0.0] + [d for d, _ in ticks])
    assert np.all(steps > 0) and steps.max() <= 6.0 / 50 + 1e-12
    assert abs(r["theta"][-1] - rolling["theta"][-1]) < 1e-8
    assert rolling.events == [] and rolling.stats["contacts"]["tip1"]["mode_at_end"] == "rolling"


@pytest.mark.parametrize("kw, words", [
    ({"contact": "coulomb", "mu_s": -0.1}, ["'tip1'", "mu_s", ">= 0"]),
    ({"contact": "coulomb", "mu_s": 0.5, "mu_k": 0.8}, ["'tip1'", "mu_k", "mu_s"]),
    ({"contact": "coulomb", "mu_s": 0.5, "mu_k": -1}, ["'tip1'", "mu_k"]),
    ({"contact": "sliding"}, ["'tip1'", "contact", "rolling, coulomb"]),
    ({"law": "cubic"}, ["'tip1'", "law", "paper, hertz, linear"]),
    ({"mu_s": 0.5}, ["'tip1'", "mu_s", "coulomb only"]),
    ({"contact": "coulomb"}, ["'tip1'", "mu_s"]),
])
def test_bad_contact_input_names_the_tip(kw, words):
    with pytest.raises(ModelError) as err:
        SoftTip("tip1", r=0.01, k=3e5, c=1000, **kw)
    assert all(w in str(err.value) for w in words), str(err.value)
    with pytest.raises(ScenarioError) as err:
        paper(*[f"components.tip1.{k}={v}" for k, v in kw.items()])
    assert all(w in str(err.value) for w in words) and "paper_2d.yaml" in str(err.value)


def test_mu_k_above_mu_s_is_refused_when_set_later(paper_coulomb):
    p = np.array(paper_coulomb.flat.p_values)
    p[paper_coulomb.flat.p_index("tip2.mu_k")] = 2.0
    with pytest.raises(ModelError, match="'tip2'.*mu_k"):
        paper_coulomb.simulate(p)
