"""Objects have edges: a contact point that leaves its face (|Y| > h/2 in 2-D; |Y| > h/2 or |Z| > depth/2
on the plate) is an event; the tip is free from then on, the run says which tip slid (or rolled) off
when, the energy identity holds across it, and the paper's grasps never come near an edge."""
import json
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from blindgrasp.components import ModelError
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from cli_inprocess import blindgrasp

HERE = Path(__file__).resolve().parent
SCENARIOS = HERE.parent / "scenarios"
sys.path.insert(0, str(HERE))
from contact_systems import bisect, incline  # noqa: E402

FINE = ["solver.jit=false", "simulation.output_interval=1e-4", "simulation.on_contact_loss=continue"]
HEAVY = ["components.object.M=1.0", "simulation.stop_time=0.2"]        # the docs' 1 kg case
SHORT_FACE = ["components.object.M=1.0", "components.object.h1=0.02", "simulation.stop_time=0.06"]   # face 1: 20 mm
EVENT_TOL = 1e-9                  # [s] the event search locates to 1e-10 s; the bisection below to 1e-13 s


def load(name, *overrides):
    return prepare(Scenario.load(SCENARIOS / name, [*FINE, *overrides]))


def edge_events(result):
    return [e for e in result.events if "off the face" in e["why"]]


def parameter(prepared, result, name):
    return float(result.p[prepared.flat.p_index(name)])


def check_edge_event(prepared, result, event, extent, axis="Y"):
    """The event is where |axis| = extent/2, to EVENT_TOL against an independent bisection of
    extent/2 - |axis| on the same DAE; after it the tip transmits nothing and stays off."""
    tip, t_e = event["component"], event["time"]
    k = int(np.searchsorted(result.time, t_e)) - 1
    margin = extent / 2 - ca.fabs(prepared.flat.expr(f"{tip}.{axis}"))
    assert abs(t_e - bisect(prepared, result, k, margin)) < EVENT_TOL
    assert abs(result[f"{tip}.{axis}"][k]) < extent / 2 < abs(result[f"{tip}.{axis}"][k + 1])
    after = result.time > t_e
    assert np.all(result[f"{tip}.off_face"][after] == 1) and np.all(result[f"{tip}.mode"][after] == 3)
    assert np.all(result[f"{tip}.f"][after] == 0)
    assert not [e for e in result.events if e["component"] == tip and e["time"] > t_e and e["after"] != "separated"]
    return after


def check_energy_identity(result, tips):
    """W(t) - W(0) + damping work + dissipated = 0 to 1e-8 of |W(0)| across the edge events: the
    deformation energy the tips held at the edge (edge_energy, in W) is far above that bound, so
    the identity would fail without it."""
    lost = (result["W"] - result["W"][0]) + result["damping_work"] + result["dissipated"]
    bound = 1e-8 * abs(result["W"][0])
    assert np.abs(lost).max() < bound
    assert sum(result[f"{tip}.edge_energy"][-1] for tip in tips) > 100 * bound


def check_free_fall(prepared, result, t_free):
    """From t_free on nothing touches the object: a = g e_y, dw = 0, and x follows the parabola."""
    free = result.time > t_free
    g = parameter(prepared, result, "object.g")
    assert free.sum() > 100
    assert np.abs(result["object.a[2]"][free] - g).max() < 1e-12 * g
    assert np.abs(result["object.a[1]"][free]).max() < 1e-12 * g and np.abs(result["object.dw"][free]).max() < 1e-9
    t, j = result.time[free], int(np.flatnonzero(free)[0])
    y = result["object.x[2]"][j] + result["object.v[2]"][j] * (t - t[0]) + g / 2 * (t - t[0]) ** 2
    assert np.abs(result["object.x[2]"][free] - y).max() < 1e-9
    assert np.ptp(result["object.v[1]"][free]) < 1e-9


# ------------------------------------------------------------------ the docs' 1 kg case, mu = 1

@pytest.fixture(scope="module")
def heavy_coulomb():
    prepared = load("paper_2d_friction.yaml", *HEAVY)
    return prepared, prepared.simulate()


def test_heavy_object_slides_off_the_face_and_then_falls_freely(heavy_coulomb):
    """1 kg between coulomb tips with mu = 1: both tips slip; tip 2's contact slides down its 50 mm
    face and off its edge at 76 ms (it used to slide on to 129 mm along a 50 mm face). Tip 1 then
    lets go (dx = 0) and, when it swings back to the plane, is beyond the face: no re-contact.
    From then on the object falls freely."""
    prepared, r = heavy_coulomb
    h = parameter(prepared, r, "object.h")
    (edge,) = edge_events(r)
    assert edge["component"] == "tip2" and (edge["before"], edge["after"]) == ("slip", "separated")
    assert edge["why"].startswith("slid off the face: the contact point reached the face's edge at Y = -25 mm")
    assert 0.07 < edge["time"] < 0.08
    after = check_edge_event(prepared, r, edge, h)
    assert (r["tip2.dx"][after] > 0).any()          # still 'inside' the plane beyond the edge, yet f = 0
    tip1 = [e for e in r.events if e["component"] == "tip1" and e["before"] != e["after"]]
    assert tip1[-1]["after"] == "separated" and tip1[-1]["why"] == "dx reached 0: the tip left the surface"
    beyond = [e for e in r.events if e["component"] == "tip1" and e["time"] > tip1[-1]["time"]]
    assert beyond and "beyond the face's edge" in beyond[0]["why"] and r["tip1.off_face"][-1] == 1
    check_free_fall(prepared, r, tip1[-1]["time"])
    check_energy_identity(r, ["tip2"])
    assert r["tip2.edge_energy"][-1] > 0 and r["tip2.elastic_energy"][-1] == 0   # released at the edge
    s = r.summary()
    assert s["outcome"] == "contact_lost" and s["contact_lost_tip"] == "tip2"
    assert s["reason"].startswith(f"tip2 slid off the face at t = {edge['time']:.4g} s (the contact point")
    assert s["contacts"]["tip2"]["separated_at"] == [edge["time"]]


def test_the_cli_reports_the_slide_off_the_face_with_exit_3(heavy_coulomb, tmp_path):
    _, r = heavy_coulomb
    sets = [a for s in (*FINE, *HEAVY, "simulation.stop_time=0.08") for a in ("--set", s)]   # just past the edge
    p = blindgrasp("run", SCENARIOS / "paper_2d_friction.yaml", "-o", tmp_path / "out", *sets)
    assert p.returncode == 3, p.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    (edge,) = edge_events(r)
    assert summary["outcome"] == "contact_lost"
    assert summary["reason"].startswith(f"tip2 slid off the face at t = {edge['time']:.4g} s")
    assert abs([e for e in summary["events"] if "off the face" in e["why"]][0]["time"] - edge["time"]) < EVENT_TOL


# ------------------------------------------------------------------ rolling tips roll off too

def test_rolling_tip_rolls_off_a_short_face():
    """The paper's rolling tips, 1 kg, face 1 only 20 mm (h1; face 2 keeps h = 50 mm): tip 1's contact
    rolls up face 1 and over its edge (a rolling contact moves along the face as the tip turns)."""
    prepared = load("paper_2d.yaml", *SHORT_FACE)
    assert prepared.flat.bindings["tip1.extent"] == "object.h1" and prepared.flat.bindings["tip2.extent"] == "object.h"
    r = prepared.simulate()
    (edge,) = edge_events(r)
    assert edge["component"] == "tip1" and (edge["before"], edge["after"]) == ("rolling", "separated")
    assert edge["why"].startswith("rolled off the face: the contact point reached the face's edge at Y = +10 mm")
    check_edge_event(prepared, r, edge, 0.02)
    check_energy_identity(r, ["tip1"])
    assert r.summary()["reason"].startswith(f"tip1 rolled off the face at t = {edge['time']:.4g} s")


def test_stop_ends_the_run_at_the_edge():
    """on_contact_loss: stop ends the run where tip 1 rolls off, with the samples before it."""
    prepared = load("paper_2d.yaml", *SHORT_FACE, "simulation.on_contact_loss=stop")
    r = prepared.simulate()
    (edge,) = edge_events(r)
    assert r.status == "contact_lost" and r.message == f"contact lost at t = {edge['time']:.9g} s (tip1 separated)"
    assert r.time[-1] < edge["time"] <= r.time[-1] + 1e-4
    assert r.summary()["reason"].startswith(f"tip1 rolled off the face at t = {edge['time']:.4g} s")


# ------------------------------------------------------------------ 3-D: the plate's h and depth

def test_plate_edge_in_3d():
    """paper_3d with a 50 g plate only 10.003 mm high: tip 1's contact, 5.0002 mm above the centre,
    rolls the last 1.3 um up the face as the plate sags and leaves it over its edge."""
    prepared = load("paper_3d.yaml", "components.object.M=0.05", "components.object.h=0.010003",
                    "simulation.stop_time=0.0025", "simulation.output_interval=2e-5")
    b = prepared.flat.bindings
    assert (b["tip1.extent[1]"], b["tip1.extent[2]"]) == ("object.h", "object.depth")
    r = prepared.simulate()
    (edge,) = edge_events(r)
    assert edge["component"] == "tip1" and edge["why"].startswith("rolled off the face: the contact point "
                                                                 "reached the face's edge at Y = +5.0015 mm")
    check_edge_event(prepared, r, edge, 0.010003)
    check_energy_identity(r, ["tip1"])


# ------------------------------------------------------------------ the paper's grasps stay on their faces

def test_paper_2d_contacts_stay_within_their_faces(paper_2d):
    prepared, r = paper_2d
    h = parameter(prepared, r, "object.h")
    assert r.events == [] and {"tip1.edge", "tip2.edge"} <= {n for n, _, _ in prepared.flat.zero_crossings}
    assert max(np.abs(r["tip1.Y"]).max(), np.abs(r["tip2.Y"]).max()) < 0.34 * h / 2      # 8.3 mm of 25 mm
    # Y is the paper's face coordinate (eq. 4 with r'_Yi): Y'_1 = -tip1.Y (surface 1's t = -r'_Y1), Y'_2 = tip2.Y
    assert np.abs(r["dY"] + r["tip1.Y"] + r["tip2.Y"]).max() < 1e-12


def test_paper_3d_contacts_stay_within_their_faces():
    prepared = load("paper_3d.yaml", "simulation.stop_time=0.3", "simulation.output_interval=0.005")
    r = prepared.simulate()
    h, depth = parameter(prepared, r, "object.h"), parameter(prepared, r, "object.depth")
    assert r.ok and r.events == []
    for tip, sign, face in (("tip1", -1, "surface1"), ("tip2", 1, "surface2")):
        assert np.abs(r[f"{tip}.Y"]).max() < 0.21 * h / 2 and np.abs(r[f"{tip}.Z"]).max() < 0.23 * depth / 2
        # the face coordinates are the contact's body coordinates about the foot of the normal
        # (t_Y = -+ the plate's Y axis, t_Z = its Z axis)
        R = np.stack([r[f"object.R[{k}]"] for k in range(1, 10)], axis=1).reshape(-1, 3, 3)   # R[n, j]: axis j
        c = np.stack([r[f"{tip}.contact[{k}]"] - r[f"object.x[{k}]"] for k in (1, 2, 3)], axis=1)
        body = np.einsum("njk,nk->nj", R, c)     # c along the axes X, Y, Z
        assert np.abs(sign * body[:, 1] - r[f"{tip}.Y"]).max() < 1e-12
        assert np.abs(body[:, 2] - r[f"{tip}.Z"]).max() < 1e-12


# ------------------------------------------------------------------ what the tip knows, bad input

def test_a_tip_on_a_surface_without_faces_has_no_edge():
    """A fixed plane (tests/contact_systems.py) names no face: no extent, no edge indicator."""
    prepared, _, _ = incline(0.0, stop_time=0.05)
    assert "tip.extent" not in prepared.flat.p_names and "tip.extent" not in prepared.flat.bindings
    assert [n for n, _, _ in prepared.flat.zero_crossings] == ["tip.contact"]
    assert prepared.simulate().events == []


def test_the_extent_is_bound_to_the_object(paper_2d):
    prepared, _ = paper_2d
    table = {row["name"]: row for row in prepared.system.parameter_table()}
    assert table["tip1.extent"]["knowledge"] == "bound to object.h" and table["tip1.extent"]["value"] == 0.05
    p = np.array(prepared.flat.p_values)
    p[prepared.flat.p_index("object.h")] = 0.015          # tip 1 sits 8.2 mm from the face's centre
    with pytest.raises(ModelError, match=r"'tip1' \(SoftTip\): the contact point starts off its face, 0\.7\d+ mm "
                                         r"beyond the edge.*bound to object\.h"):
        prepared.simulate(p)
