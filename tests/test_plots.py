"""Figures that show the transient (issue 16): every time-series panel has a left column over the
first 0.2 s (where the forces load and the tips switch) beside the horizon, on one y scale with the
unit on the y axis; the title says the judged outcome; the GIF spends its frames where the pinch
moves (frame_indices by arc length, with a floor in time)."""
import re

import numpy as np
import pytest

from blindgrasp.animation import FLOOR, arc_length, frame_indices
from blindgrasp.cosim_report import comparison_figure
from blindgrasp.plots import FIG4_PANELS, TRANSIENT, fig4_figure, joints_figure, outcome_phrase, unit_text
from blindgrasp.report import figure_title
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver import Result

HORIZON = 1.0          # [s] long enough that the left column is the full 0.2 s (at most half the horizon)
SETS = [f"simulation.stop_time={HORIZON}", "solver.jit=false"]
UNIT = re.compile(r"\[(.+)\]$")


@pytest.fixture(scope="module")
def run2d(scenario_dir):
    scenario = Scenario.load(scenario_dir / "paper_2d.yaml", SETS)
    prepared = prepare(scenario)
    result = prepared.simulate()
    result.info.update(title=figure_title(scenario), overrides=list(scenario.overrides))
    return prepared, result


def _panels(fig):
    """(transient axes, horizon axes) of each panel, in order (the figures add them so)."""
    return list(zip(fig.axes[0::2], fig.axes[1::2]))


def _check_panels(fig, result, units_expected):
    """Every panel: left 0..0.2 s, right 0..horizon, one shared y scale, a unit on the y label."""
    panels = _panels(fig)
    assert len(panels) == len(units_expected)
    for (first, whole), unit in zip(panels, units_expected):
        assert first.get_xlim() == pytest.approx((0.0, TRANSIENT), abs=1e-12)
        assert whole.get_xlim() == pytest.approx((0.0, HORIZON), abs=1e-12)
        assert first.get_shared_y_axes().joined(first, whole) and first.get_ylim() == whole.get_ylim()
        m = UNIT.search(first.get_ylabel())
        assert m and m.group(1) == unit_text(unit), first.get_ylabel()
        assert whole.get_ylabel() == ""            # its y is the left one's (shared, no tick labels)
    return panels


def test_fig4_shows_the_first_0_2_s_beside_the_horizon_with_units(run2d):
    _, result = run2d
    units = result.info["units"]
    fig = fig4_figure(result, result.info["title"])
    panels = _check_panels(fig, result, [units[col] for col, _, _ in FIG4_PANELS])
    assert [u for _, _, u in FIG4_PANELS] == [units[col] for col, _, _ in FIG4_PANELS]   # the run's units
    t = result.time
    for (first, whole), (col, caption, _) in zip(panels, FIG4_PANELS):
        assert first.get_title(loc="left") == caption
        line = first.get_lines()[0]
        assert np.array_equal(line.get_xdata(), t) and np.array_equal(line.get_ydata(), result[col])
    # what the left column is for: the forces' errors peak in it (on the horizon's axes, a spike at t = 0)
    for col in ("delta_f1", "delta_f2", "delta_lambda1", "delta_lambda2", "delta_M"):
        y = np.abs(result[col])
        assert t[np.argmax(y)] < TRANSIENT and y[t > TRANSIENT].max() < 0.2 * y.max(), col


def test_title_says_the_judged_outcome(run2d):
    _, result = run2d
    summary = result.summary()
    head = fig4_figure(result, result.info["title"])._suptitle.get_text().splitlines()
    assert summary["outcome"] == "not_settled"                 # theta settles at ~3 s; this run ends at 1 s
    assert head[0] == f"paper_2d — {outcome_phrase(summary)}"
    assert head[0].startswith("paper_2d — not settled (") and head[0].endswith(f"still moving at {HORIZON:g} s)")
    assert head[1:] == result.info["title"].splitlines()


def test_outcome_phrases_carry_the_judged_numbers():
    converged = {"outcome": "converged", "settling_time": {"theta": 3.2, "S": 1.1, "dY": None}}
    assert outcome_phrase(converged) == "converged (settled at 3.2 s)"
    lost = {"outcome": "contact_lost", "contact_lost_tip": "tip2", "contact_lost_at": 0.123456}
    assert outcome_phrase(lost) == "contact lost (tip2 at t = 0.1235 s)"
    slip = {"outcome": "friction_exceeded", "max_friction_ratio_tip": "tip1",
            "friction": {"tip1": {"max_ratio": 1.37, "limit": 0.8}}}
    assert outcome_phrase(slip) == "friction exceeded (tip1: |λ|/f up to 1.37 > μ = 0.8)"
    failed = {"outcome": "failed", "horizon": {"stop_time": 6.0, "reached": 2.5}}
    assert outcome_phrase(failed) == "failed (the solver stopped at t = 2.5 s)"


def test_joints_figure_has_the_transient_and_units(run2d):
    _, result = run2d
    fig = joints_figure(result, "t")
    units = result.info["units"]
    panels = _check_panels(fig, result, [units["finger1.q[1]"], units["finger1.torque.u[1]"], units["tip1.f"],
                                         units["tip1.lambda"]])
    (aq, _), _, (af, _), _ = panels
    assert len(aq.get_lines()) >= 5 and UNIT.search(aq.get_ylabel()).group(1) == "rad"
    f1 = [l for l in af.get_lines() if l.get_label() == "tip1 $f_1$"][0]
    assert np.array_equal(f1.get_ydata(), result["tip1.f"])
    # the normal force loads from 0 within the left column: f(0) = 0, its peak before 0.2 s
    t, f = result.time, result["tip1.f"]
    assert f[0] == pytest.approx(0, abs=1e-9) and t[np.argmax(f)] < TRANSIENT


def test_compare_figure_has_units_and_both_outcomes(run2d):
    _, mono = run2d
    offset = {"theta": 1e-4, "f1": 2e-3, "f2": -3e-3}
    co = Result(mono.time, {**mono.columns, **{n: mono[n] + v for n, v in offset.items()}}, info=dict(mono.info),
                stats=dict(mono.stats))
    fig = comparison_figure(mono, co, list(offset), "cosim title")
    units = mono.info["units"]
    panels = _check_panels(fig, co, [units[n] for n in offset])
    for (first, _), (n, v) in zip(panels, offset.items()):
        assert first.get_ylabel().startswith(f"Δ{n} [")
        assert np.allclose(first.get_lines()[0].get_ydata(), v, rtol=0, atol=1e-12)    # the difference drawn
    head = fig._suptitle.get_text().splitlines()
    assert head[0] == f"paper_2d — {outcome_phrase(co.summary())}"
    assert head[1] == f"monolithic run: {outcome_phrase(mono.summary())}" and head[2] == "cosim title"


# -- the GIF's frames ---------------------------------------------------------------------------
def _fast_then_slow(n=2000, fast=0.05, slow_share=0.05):
    """A pose path (samples, 2 points, 2) over t = 0..1: it covers distance 1 in the first `fast`
    of the time (an exponential approach, tau = fast / 6) and `slow_share` more over the rest."""
    t = np.linspace(0.0, 1.0, n)
    x = (1 - np.exp(-6 * t / fast)) + slow_share * np.clip((t - fast) / (1 - fast), 0, None)
    path = np.stack([np.stack([x, 0 * x], -1), np.stack([0 * x, -x], -1)], axis=1)
    return t, path


def test_frames_go_where_the_pose_moves_fast():
    t, path = _fast_then_slow()
    idx = frame_indices(path, 60, t)
    assert len(idx) == 60 and idx[0] == 0 and idx[-1] == len(t) - 1
    assert np.all(np.diff(idx) > 0)                                    # strictly increasing
    s = arc_length(path)
    k = np.searchsorted(t, 0.05)
    a, b = s[k] / s[-1], 0.05                     # the first 5 %: its share of the arc length and of the time
    expected = (1 - FLOOR) * a + FLOOR * b        # ~ 0.72: u spaces the frames evenly
    share = np.mean(t[idx] <= 0.05)
    assert share > 0.5 and share == pytest.approx(expected, abs=2 / 60)
    # the floor: the slow 95 % still gets its time share of the floor's frames
    assert np.count_nonzero(t[idx] > 0.05) >= FLOOR * 0.95 * 60 - 1
    even = frame_indices(path, 60, t, floor=1.0)                      # all floor: evenly in time
    assert np.mean(t[even] <= 0.05) < 0.1


def test_jitter_below_the_ruler_takes_no_frames():
    """A plate rocking by a fraction of a pixel for the whole run must not draw the frames away from
    the transient; measured without the ruler it would (and that is what the ruler is for)."""
    t, path = _fast_then_slow()
    jitter = 0.004 * np.sin(2 * np.pi * 400 * t)              # 400 swings of 4e-3 (0.4 % of the view)
    path = path.copy()
    path[:, 0, 1] += jitter
    bare = np.mean(t[frame_indices(path, 60, t)] <= 0.05)
    ruled = np.mean(t[frame_indices(path, 60, t, resolution=0.01)] <= 0.05)
    assert bare < 0.4 < 0.5 < ruled


def test_frame_indices_edges():
    assert list(frame_indices(np.zeros((5, 3)), 60)) == [0, 1, 2, 3, 4]     # fewer samples than frames
    still = frame_indices(np.zeros((101, 1, 2)), 11, np.linspace(0, 1, 101))
    assert list(still) == list(range(0, 101, 10))                          # nothing moves: even in time
    assert list(frame_indices(np.zeros((1, 2)), 60)) == [0]
    with pytest.raises(ValueError, match="between 0 and 1"):
        frame_indices(np.zeros((5, 2)), 3, floor=1.5)


def test_the_gif_spends_its_frames_on_the_transient(run2d, tmp_path, monkeypatch):
    """paper_2d over 1 s: the forces load and the object is pinched in the first 0.2 s; evenly in time
    a fifth of the frames would fall there, by the motion more than half."""
    import blindgrasp.animation as animation
    prepared, result = run2d
    taken = {}

    def record(fig, moving, draw, idx, before_draw=None):
        taken["idx"] = np.asarray(idx)
        labels = []
        for k in idx[:3]:
            draw(k)
            labels.append(moving[-2].get_text())            # the title label: the time of the frame
        taken["labels"] = labels
        return [np.zeros((4, 4, 3), np.uint8)] * len(idx)

    monkeypatch.setattr(animation, "record", record)
    animation.animate(prepared, result, tmp_path / "pinch.gif", frames=30, title="paper_2d")
    idx, t = taken["idx"], result.time
    assert len(idx) == 30 and idx[0] == 0 and idx[-1] == len(t) - 1 and np.all(np.diff(idx) > 0)
    assert np.mean(t[idx] <= TRANSIENT) > 0.5
    assert taken["labels"] == [f"paper_2d\nt = {t[k]:.3f} s" for k in idx[:3]]
