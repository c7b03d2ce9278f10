"""Slip you can see (issue 13): contact.png, the event log's fields, the switches as rows of
results.csv, the sign of lambda in the units file, and how far mu may go."""
import json
import re

import numpy as np
import pytest

from blindgrasp.cli import main
from blindgrasp.components.contact import MODE_CODES
from blindgrasp.contact_plot import ROWS, TRANSIENT, contact_figure
from blindgrasp.errors import ScenarioError, ScenarioWarning
from blindgrasp.plots import outcome_phrase
from blindgrasp.report import figure_title, write_outputs
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver.events import EVENT_CODES
from blindgrasp.solver.hybrid import EVENT_TIME_TOL
from blindgrasp.solver.table import read_csv

csv = np.vectorize(lambda v: float(f"{v:.15g}"))    # a value as results.csv spells it
HORIZON = 0.3       # [s] the switches of paper_2d_friction are over by 10 ms
TIPS = ("tip1", "tip2")


@pytest.fixture(scope="module")
def friction_run(tmp_path_factory, scenario_dir):
    """`blindgrasp run scenarios/paper_2d_friction.yaml --plots --columns variables` over 0.3 s,
    in-process: what the CLI writes, and the Prepared and Result it wrote them from."""
    out = tmp_path_factory.mktemp("friction")
    scenario = Scenario.load(scenario_dir / "paper_2d_friction.yaml",
                             [f"simulation.stop_time={HORIZON}", "solver.jit=false"])
    prepared = prepare(scenario)
    result = prepared.simulate()
    result.info.update(title=figure_title(scenario), overrides=list(scenario.overrides))
    summary, written = write_outputs(prepared, scenario, result, out, plots=True, columns="variables")
    return prepared, result, summary, out


def test_contact_png_shows_the_switches_in_the_first_50_ms_and_the_horizon(friction_run):
    prepared, result, summary, out = friction_run
    assert "contact.png" in summary["files"] and "figures_error" not in summary
    png = (out / "contact.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 50_000
    fig = contact_figure(prepared, result, result.info["title"], summary)
    axes = np.array(fig.axes[:len(ROWS) * len(TIPS) * 2]).reshape(-1, 2)
    for left, right in axes:
        assert left.get_xlim() == (0.0, TRANSIENT) and right.get_xlim() == (0.0, HORIZON)
    times = [e["time"] for e in result.events]
    assert 0 < min(times) and max(times) < TRANSIENT          # the transient column holds every switch
    head = fig._suptitle.get_text()
    assert head.splitlines()[0] == f"paper_2d_friction — {outcome_phrase(summary)}"
    assert summary["outcome"] == "not_settled" and head.splitlines()[0].startswith("paper_2d_friction — not settled")
    assert "simulation.stop_time=0.3" in head and " ".join(head.split()).endswith(summary["reason"])
    for k, tip in enumerate(TIPS):
        strip = axes[len(ROWS) * k][0]
        assert strip.get_title(loc="left").startswith(tip)
        # the bands' edges are the located switch times of this tip, from t = 0 to the end
        edges = sorted({round(x, 15) for p in strip.patches for x in (p.get_x(), p.get_x() + p.get_width())})
        mine = [e["time"] for e in result.events if e["component"] == tip]
        assert np.allclose(edges, [0.0, *mine, HORIZON], rtol=0, atol=1e-15)
        for r, (_, _, _, label) in enumerate(ROWS[1:], start=1):    # units on every y axis
            assert "[" in axes[len(ROWS) * k + r][0].get_ylabel() == label
        ratio = axes[len(ROWS) * k + 3][1]
        levels = {round(float(l.get_ydata()[0]), 12) for l in ratio.lines if len(set(l.get_ydata())) == 1}
        mu = [float(result.p[prepared.flat.p_index(f"{tip}.{m}")]) for m in ("mu_s", "mu_k")]
        assert set(mu) <= levels


def test_switches_are_two_rows_of_results_csv_at_their_time(friction_run):
    prepared, result, summary, out = friction_run
    rows = read_csv(out / "results.csv")
    kind, t = rows["event"], rows["time"]
    assert np.all(np.diff(t) >= 0)                                   # time order, equal times at events
    assert np.array_equal(t[kind == EVENT_CODES["sample"]], csv(result.time))
    before, after = np.flatnonzero(kind == EVENT_CODES["before"]), np.flatnonzero(kind == EVENT_CODES["after"])
    assert len(before) == len(after) == len(result.events) >= 4 and np.array_equal(after, before + 1)
    for e, b, a in zip(result.events, before, after):
        assert t[b] == t[a] == csv(e["time"])
        tip = e["component"]
        assert rows[f"{tip}.mode"][b] == MODE_CODES[e["before"]] and rows[f"{tip}.mode"][a] == MODE_CODES[e["after"]]
        for name in ("object.theta", "object.w", "finger1.qd[2]", f"{tip}.slip_distance", "work_in"):
            assert rows[name][b] == rows[name][a]                     # positions, velocities, q: continuous
    # every column computed at the event states: the energy identity holds there as at the samples
    W0 = rows["W"][0]
    lost = rows["W"] - W0 + rows["damping_work"] + rows["dissipated"]
    assert np.abs(lost).max() < 1e-8 * W0 and np.abs(rows["passivity_residual"]).max() < 1e-8 * W0
    units = json.loads((out / "results.units.json").read_text())
    assert units["units"]["event"] == "1" and "just before" in units["descriptions"]["event"]


def test_lambda_sign_of_the_tips_and_of_the_paper_is_written_in_the_units_file(friction_run):
    _, _, _, out = friction_run
    rows = read_csv(out / "results.csv")
    said = json.loads((out / "results.units.json").read_text())["descriptions"]
    for i, tip, sign in ((1, "tip1", -1), (2, "tip2", 1)):
        assert np.abs(rows[f"lambda{i}"] - sign * rows[f"{tip}.lambda"]).max() < 1e-12
        relation = f"= {'-' if sign < 0 else '+'}{tip}.lambda"
        assert relation in said[f"lambda{i}"] and relation in said[f"{tip}.lambda"]
        assert "eqs. 7, 14-16" in said[f"lambda{i}"]


def test_event_log_gives_direction_episode_distance_and_forces(friction_run):
    prepared, result, summary, out = friction_run
    logged = json.loads((out / "summary.json").read_text())["events"]
    assert [e["time"] for e in logged] == [e["time"] for e in result.events]
    assert all(not any(k.startswith(("x_", "z_")) or k == "q" for k in e) for e in logged)
    c, contacts = result.columns, result.stats["contacts"]
    for tip in TIPS:
        mine = [e for e in logged if e["component"] == tip]
        mu_s, mu_k = (float(result.p[prepared.flat.p_index(f"{tip}.{m}")]) for m in ("mu_s", "mu_k"))
        start, episodes, s_max = 0.0, [], np.abs(c[f"{tip}.slip"]).max()
        for prev, e in zip([None] + mine[:-1], mine):
            assert e["f"] > 0
            if e["before"] == "stick" and e["after"] == "slip":          # the static cone's edge
                assert abs(abs(e["lambda_before"]) - mu_s * e["f"]) < 1e-6 * e["f"]
            if e["after"] == "slip":          # Coulomb: lambda = -mu_k f sign(s), against the slip
                assert e["lambda_after"] == pytest.approx(-mu_k * e["f"] * e["slip_dir_after"], rel=1e-9)
                start = e["slip_distance"]
            if e["before"] == "slip":
                # the slip velocity crossed 0, located to EVENT_TIME_TOL where it changes by ~s_max per ms
                assert abs(e["slip"]) < 1e3 * s_max * EVENT_TIME_TOL * 10
                t0 = prev["time"] if prev else 0.0
                if prev is None:
                    assert contacts[tip]["mode_at_start"] == "slip" and start == 0.0
                inside = (result.time > t0) & (result.time < e["time"])
                assert np.all(np.sign(c[f"{tip}.slip"][inside]) == e["slip_dir_before"])   # direction = sign(s)
                assert e["episode_slip_distance"] == pytest.approx(e["slip_distance"] - start, abs=1e-15)
                episodes.append(e["episode_slip_distance"])
        # no slip distance outside the episodes (each run here ends sticking)
        assert contacts[tip]["mode_at_end"] == "stick"
        assert sum(episodes) == pytest.approx(contacts[tip]["slip_distance"], rel=1e-12)
        assert c[f"{tip}.slip_distance"][-1] == pytest.approx(sum(episodes), rel=1e-12)


def friction(mu):
    return [f"components.tip1.mu_s={mu}", f"components.tip1.mu_k={mu}"]


def test_mu_up_to_1e6_is_accepted_with_a_warning_above_10(scenario_dir, capsys):
    path = scenario_dir / "paper_2d_friction.yaml"
    with pytest.warns(ScenarioWarning) as said:
        Scenario.load(path, friction(20)).build()
    assert sorted(re.search(r"yaml: (components\.\S+)", str(w.message)).group(1) for w in said) == \
        ["components.tip1.mu_k", "components.tip1.mu_s"]
    assert all("= 20 is above 10: no finger pad has mu > 10" in str(w.message) for w in said)
    with pytest.warns(ScenarioWarning, match="no finger pad"):
        Scenario.load(path, friction("1e6")).build()               # the rolling limit, accepted
    with pytest.raises(ScenarioError, match=r"tip1\.mu_s.*1e\+07 is implausible for a friction coefficient: "
                                            r"expected 0 to 1e\+06"):
        Scenario.load(path, friction("1e7")).build()
    assert main(["validate", str(path), *[a for s in friction(20) for a in ("--set", s)]]) == 0
    err = capsys.readouterr().err
    assert "warning: " in err and "components.tip1.mu_k" in err and "no finger pad has mu > 10" in err
