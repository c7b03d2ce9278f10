"""The event search: it terminates whatever the indicator, finds every sign change of an indicator on
IDA's internal steps (not at output samples), in order, at the analytic times, and its answer does
not depend on the output interval. A run never hangs: its wall-clock budget ends it as failed."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from blindgrasp.components import System
from blindgrasp.components.component import Component
from blindgrasp.solver import InitialSpec, Problem, SolverOptions, prepare
from blindgrasp.solver.hybrid import LOCATE_ITERATIONS, Point, locate

SHAPES = ("smooth", "step", "kink")
ROOTS = 3


def shape_value(kind: str, roots, s):
    """The indicator h(s) (numpy or casadi): roots r_1 <= r_2 <= r_3, a sign change at each root of odd
    multiplicity. smooth: prod (r_i - s); step: prod sign(r_i - s) (discontinuous); kink: prod of
    (r_i - s) with slope 1 before and 3 after the root."""
    sign = ca.sign if isinstance(s, ca.SX) else np.sign
    if_else = ca.if_else if isinstance(s, ca.SX) else (lambda c, a, b: np.where(c, a, b))
    out = 1.0
    for r in roots:
        out = out * {"smooth": r - s, "step": sign(r - s), "kink": if_else(s < r, r - s, 3 * (r - s))}[kind]
    return out


class RootClock(Component):
    """s' = v, v = 1 (a clock), and a mode m = +-1 whose indicator m h(s) changes sign at h's roots:
    each crossing flips m, so every sign change of h is one event."""

    type_name = "RootClock"

    def __init__(self, name, kind, roots, w=0.0):
        super().__init__(name)
        r = [self.parameter(f"r{i + 1}", v, "s", f"root {i + 1}") for i, v in enumerate(roots)]
        w = self.parameter("w", w, "1/s", "frequency of an oscillator beside the clock (work for IDA)")
        s = self.state("s", 1, "s", "time")
        y = self.state("y", 2, "1", "oscillator")
        v = self.algebraic("v", 1, "1", "rate of s")
        m = self.discrete("m", "1", "mode sign")
        self.der(s, v)
        self.der(y, ca.vertcat(y[1], -w ** 2 * y[0]))
        self.equation(v - 1, "clock")
        h = shape_value(kind, r, s)
        self.observe("h", h, "1")
        self.observe("h_ahead", shape_value(kind, r, s + 1e-9), "1")
        self.frequent_events = True
        self.zero_crossing("root", m * h, "h changes sign")

    def initial_modes(self, ctx):
        h = ctx.value("h")
        return {"m": 1.0 if (h if h != 0 else ctx.value("h_ahead")) > 0 else -1.0}, "sign of h at the start"

    def switch(self, event, ctx):
        return {"m": -ctx.discrete("m")}, "h changed sign"

    def mode_name(self, ctx):
        return "plus" if ctx.discrete("m") > 0 else "minus"


# A discontinuous indicator (step) is seen only where it is checked, at IDA's steps: on the bare
# clock (a linear problem, no local error) IDA doubles its step to beyond the 0.3 s between the
# step shape's roots; the oscillator y'' = -w^2 y (2 pi rad/s, amplitude 1) bounds the steps at
# the default tolerances to a small part of its 1 s period.
W_STEP = 2 * math.pi


def clock(kind, roots, stop_time=1.0, dt=0.1, **solver):
    def build():
        sys_ = System("clock")
        sys_.add(RootClock("c", kind, roots, w=W_STEP if kind == "step" else 0.0))
        return sys_
    y2 = 1.0 if kind == "step" else 0.0
    return prepare(Problem("clock", build, InitialSpec({"c.s": 0.0, "c.y[1]": 0.0, "c.y[2]": y2}),
                           SolverOptions(**solver), stop_time, dt, "continue"))


def expected_roots(kind, roots, stop_time):
    """The roots in (0, stop_time) of odd multiplicity, in time order (one at the horizon itself may
    or may not count: round-off decides on which side s(t_end) lies)."""
    vals, counts = np.unique(np.round(roots, 15), return_counts=True)
    return [(float(v), int(c)) for v, c in zip(vals, counts) if c % 2 == 1 and 0 < v < stop_time - 1e-9]


def crossings(events):
    """The event times, a pair at one instant that cancels dropped: where the indicator only touches 0
    (a double root) the search may take the touch for a crossing; the new mode then cannot hold and
    switches back at that instant ("could not hold"), which leaves the modes as they were."""
    out = []
    for e in events:
        if out and "could not hold" in e["why"] and abs(out[-1] - e["time"]) <= 1e-12:
            out.pop()
        else:
            out.append(e["time"])
    return out


@pytest.fixture(scope="module")
def clocks():
    return {kind: {dt: clock(kind, [0.5, 0.5, 0.5], dt=dt) for dt in (0.1, 0.001)} for kind in SHAPES}


def _roots_case(rng, kind="smooth"):
    """Random roots: anywhere, on output samples, at t = 0, paired into double roots, past the horizon.
    A discontinuous indicator (step) gives no sign of a pulse between two points where it is checked
    (no sampling search could see it), so its distinct roots are drawn at least 0.3 s apart."""
    while True:
        r = _draw_roots(rng)
        gaps = np.diff(np.unique(r))
        if kind != "step" or not len(gaps) or gaps.min() > 0.3:
            return r


def _draw_roots(rng):
    r = rng.uniform(0.0, 1.2, ROOTS)
    for i in range(ROOTS):
        u = rng.uniform()
        if u < 0.2:
            r[i] = round(r[i], 1)           # on an output sample (of 0.1 s and of 0.001 s)
        elif u < 0.25:
            r[i] = 0.0                      # at the start
        elif u < 0.4 and i:
            r[i] = r[i - 1]                 # a double root: no sign change, no event
    r[np.abs(r - 1.0) < 1e-6] += 0.5         # none at the horizon itself
    return np.sort(r)


@pytest.mark.parametrize("kind", SHAPES)
def test_every_sign_change_is_an_event_at_its_time_whatever_the_output(clocks, kind):
    """150 random root sets per shape: the events are exactly the odd-multiplicity roots in (0, 1),
    the same at output 0.1 s and 1 ms. A simple root is located to 1e-9 s (the search's width is
    ~100 ulp of t; the interpolant's error in s is ~rtol): a triple root of the smooth shape,
    g ~ (r - s)^3, only to the cube root of that error, 1e-5 s."""
    rng = np.random.default_rng({"smooth": 1, "step": 2, "kink": 3}[kind])
    for _ in range(150):
        roots = _roots_case(rng, kind)
        want = expected_roots(kind, roots, 1.0)
        got = {}
        for dt, pr in clocks[kind].items():
            res = pr.simulate({f"c.r{i + 1}": v for i, v in enumerate(roots)})
            assert res.status == "ok", (roots, res.message)
            got[dt] = crossings(res.events)
        for dt, times in got.items():
            assert len(times) == len(want), (kind, roots, dt, times, want)
            for t, (r, mult) in zip(times, want):
                assert abs(t - r) <= (1e-9 if mult == 1 or kind != "smooth" else 1e-5), (kind, roots, dt, times)
        assert got[0.1] == got[0.001]


def test_a_short_episode_between_two_samples_is_found(clocks):
    """Two roots 0.2 ms apart between output samples 0.1 s apart: both events are found."""
    res = clocks["smooth"][0.1].simulate({"c.r1": 0.4301, "c.r2": 0.4303, "c.r3": 2.0})
    assert [round(e["time"], 9) for e in res.events] == [0.4301, 0.4303]


def _sign_change(rng):
    """A random indicator g(t) with g(a) > 0 > g(b) on a random bracket [a, b]: (g, a, b, root or None)."""
    a = rng.uniform(-10, 1e4)
    b = a + 10 ** rng.uniform(-9, 2)
    kind = rng.choice(["smooth", "step", "kink", "double", "at_right", "at_left", "nan", "flat"])
    r = a + (b - a) * rng.uniform(0.0, 1.0)
    if kind == "at_right":
        r = np.nextafter(b, a)
    if kind == "at_left":
        r = a
    g = {"smooth": lambda t: (r - t) * (1 + (t - a) ** 2),
         "step": lambda t: 1.0 if t < r else -1.0,
         "kink": lambda t: (r - t) if t < r else 50 * (r - t),
         "double": lambda t: (t - (a + b) / 2) ** 2 * (r - t) if r > (a + b) / 2 else (r - t),
         "at_right": lambda t: 1.0 if t < r else -1e-300,
         "at_left": lambda t: 0.0 if t == a else -1.0,
         "nan": lambda t: 1.0 if t < r else float("nan"),
         "flat": lambda t: 1e-300 if t < r else -1e300}[kind]
    return g, a, b, r, kind


def test_locate_terminates_and_brackets_the_crossing_in_random_brackets():
    """The fallback search on 5000 random brackets and indicator shapes (smooth, steps, kinks, double
    roots, roots at either end, NaN past the root, 600 orders of magnitude across it): it returns
    within its trial cap, at a point where g is no longer positive, no earlier than the last point it
    saw positive; where the root is known, within the bracket tolerance of it."""
    rng = np.random.default_rng(7)
    for _ in range(5000):
        g_t, a, b, r, kind = _sign_change(rng)
        calls = []

        def advance(pt, tau):
            calls.append(tau)
            return Point(pt.t + tau, pt.x, pt.z, pt.q)
        g = lambda pt: g_t(pt.t)                              # noqa: E731
        nothing = np.zeros(0)
        left, right = Point(a, nothing, nothing, nothing), Point(b, nothing, nothing, nothing)
        hit, g_hit = locate(g, advance, left, right, g_t(a), g_t(b))
        assert len(calls) <= 30 + LOCATE_ITERATIONS
        assert a <= hit.t <= b
        assert not g_hit > 0
        if kind == "at_left":
            assert hit.t == a
            continue
        width = max(1e-10, 8 * math.ulp(b))
        assert hit.t >= r - width, (kind, a, b, r, hit.t)
        assert hit.t <= r + width or kind == "double", (kind, a, b, r, hit.t)


def test_the_issue_hang_case_returns(tmp_path):
    """paper_2d_friction with mu_s = mu_k = 0.3203 at 1 ms output used to hang in the search: it returns,
    and its events are those of the 5 ms run."""
    from blindgrasp.runner import prepare as prepare_file
    from blindgrasp.scenario import Scenario
    mu = {f"components.tip{i}.{k}=0.3203" for i in (1, 2) for k in ("mu_s", "mu_k")}
    runs = {}
    for dt in (0.001, 0.005):
        pr = prepare_file(Scenario.load("scenarios/paper_2d_friction.yaml",
                                        [*sorted(mu), "simulation.stop_time=0.1", f"simulation.output_interval={dt}"]))
        res = pr.simulate()
        assert res.status in ("ok", "contact_lost"), res.message
        runs[dt] = [(e["component"], e["after"], e["time"]) for e in res.events]
    assert runs[0.001] and [e[:2] for e in runs[0.001]] == [e[:2] for e in runs[0.005]]
    assert np.allclose([e[2] for e in runs[0.001]], [e[2] for e in runs[0.005]], rtol=0, atol=1e-9)


def test_a_run_over_its_wall_budget_fails_with_its_samples():
    """max_wall_time: the run ends as failed, says so and when, and keeps the samples before."""
    def build():
        sys_ = System("clock")
        sys_.add(RootClock("c", "smooth", [0.5, 2.0, 3.0], w=1e3))
        return sys_
    pr = prepare(Problem("clock", build, InitialSpec({"c.s": 0.0, "c.y[1]": 1.0, "c.y[2]": 0.0}),
                         SolverOptions(max_num_steps=10 ** 8), 1e4, 0.01, "continue", max_wall_time=0.2))
    res = pr.simulate()
    assert res.status == "failed"
    assert "max_wall_time = 0.2 s" in res.message and "after t = " in res.message
    assert 1 < len(res.time) < 1e6 and res.time[-1] == pytest.approx(res["c.s"][-1], abs=1e-6)


def test_progress_chunks_give_the_same_run(clocks):
    """A run that reports progress returns to Python every 1/50 of the horizon (counted from the last
    event) and continues IDA where it stopped: its
    samples and events equal the run without progress, bit for bit, and the progress rises to the end."""
    pr = clocks["kink"][0.001]
    p = {"c.r1": 0.3, "c.r2": 0.3003, "c.r3": 0.71}
    seen = []
    a = pr.simulate(p)
    b = pr.simulate(p, progress=lambda t, t_end: seen.append(t))
    assert [e["time"] for e in a.events] == [e["time"] for e in b.events] and len(a.events) == 3
    for name in ("c.s", "c.m", "c.v"):
        np.testing.assert_array_equal(a[name], b[name])
    # a chunk ends at the first internal step past it: one long step (before a crossing) spans several
    assert len(seen) >= 30 and seen == sorted(seen) and seen[-1] == pytest.approx(1.0)
