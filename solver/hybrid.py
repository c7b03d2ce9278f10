"""Hybrid modes: discrete states switched at zero crossings, located in time by the simulator.

A component declares discrete states, indicators (> 0 while its mode is valid) and its rule for the
next mode (Component.initial_modes / switch). This module gives the component a view of the state
(ModeContext), applies the rule with a consistent re-initialisation of the algebraic variables, logs
every switch. Runs locate crossings with IDA's own root finding on every internal step
(solver/ida.py, solver/segments.py); `locate` (a safeguarded regula falsi on an integrator restarted
from the left end of a bracket) is the fallback where that driver is unavailable.

CasADi 3.8's own IDAS events (DAE "zero" + option "transition") are not used: IDAS ignores the
zero crossings silently (casadi#4393), and an earlier release located a crossing only inside the
last internal step of an output interval (docs/contact-modes.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from blindgrasp.components.system import FlatSystem

from .initialize import algebraic_state

EVENT_TIME_TOL = 1e-10       # [s] width of the final bracket of a located crossing (tests: <= 1e-9 s)
ZENO_LIMIT = 6               # switches of one component at one instant before the run gives up
LOCATE_ITERATIONS = 200      # trials of `locate` at most (bisection alone halves 1 s to 1e-10 s in 34)


class ModeContext:
    """One component's view of a state (t, x, z, p): its variables, discrete states, parameters."""

    def __init__(self, hybrid: "Hybrid", component: str, t: float, x, z, p):
        self.hybrid, self.component, self.t = hybrid, component, t
        self.x, self.z, self.p = np.asarray(x, float), np.asarray(z, float), p

    def value(self, name: str) -> float:
        """The component's observed variable `name` (e.g. 'f', 'lambda', 'slip')."""
        return self.hybrid.observe(f"{self.component}.{name}", self.x, self.z, self.p)

    def discrete(self, name: str) -> float:
        return float(np.round(self.x[self.hybrid.x_index[f"{self.component}.{name}"]]))

    def values(self, name: str):
        """The variable `name` as a float, or a list of its components (a vector: name[1], ...);
        + 0.0: no -0.0 in the event log."""
        hybrid, k, full = self.hybrid, 1, f"{self.component}.{name}"
        if hybrid.x_index.get(full, -1) in hybrid.discrete_index:
            return self.discrete(name) + 0.0
        if full in hybrid.flat.observed:
            return self.value(name) + 0.0
        out = []
        while f"{self.component}.{name}[{k}]" in hybrid.flat.observed:
            out.append(self.value(f"{name}[{k}]") + 0.0)
            k += 1
        return out

    def param(self, name: str) -> float:
        return float(self.p[self.hybrid.flat.p_index(f"{self.component}.{name}")])

    def trial(self, assign: dict) -> "ModeContext":
        """The same instant with discrete states set as in `assign` and z solved anew."""
        x, z = self.hybrid.assign(self.component, assign, self.x, self.z, self.p)
        return ModeContext(self.hybrid, self.component, self.t, x, z, self.p)


class Hybrid:
    """The discrete side of one flattened system; built once, used by every run."""

    def __init__(self, flat: FlatSystem):
        self.flat = flat
        self.x_index = {n: k for k, n in enumerate(flat.x_names)}
        self.zeros = flat.zero_crossings
        self.indicators = flat.function("zero_crossings", [e for _, e, _ in self.zeros])
        self.owners = [n.split(".", 1) for n, _, _ in self.zeros]          # (component, event)
        self.components = list(dict.fromkeys(c for c, _ in self.owners))
        self.discrete_index = [self.x_index[n] for c in flat.components.values() for n in c.discretes
                               if n in c.integral]
        self.frequent = any(flat.components[c].frequent_events for c in self.components)
        self._observers: dict[str, ca.Function] = {}
        self._maps: dict[int, ca.Function] = {}

    def observe(self, name, x, z, p) -> float:
        if name not in self._observers:
            self._observers[name] = self.flat.function("observe", [self.flat.expr(name)])
        return float(self._observers[name](x, z, p))

    def snap(self, x) -> np.ndarray:
        """x (a state, or rows of states) with its integral discrete states exactly integral (IDAS
        leaves round-off of 1e-29 on x' = 0)."""
        x = np.array(x, float)
        x[..., self.discrete_index] = np.round(x[..., self.discrete_index])
        return x

    def values_at(self, X, Z, p) -> np.ndarray:
        """The indicators at rows of states: (number of indicators, rows)."""
        n = X.shape[0]
        if n not in self._maps:
            self._maps[n] = self.indicators.map(n)
        return np.array(self._maps[n](X.T, Z.T, p)).reshape(len(self.zeros), n)

    def values(self, x, z, p) -> np.ndarray:
        return np.array(self.indicators(x, z, p)).ravel()

    def assign(self, component, assign, x, z, p):
        x = self.snap(x)
        for name, v in assign.items():
            x[self.x_index[f"{component}.{name}"]] = v
        return x, algebraic_state(self.flat, x, p, guess=z)

    def mode(self, component, x, z, p) -> str:
        return self.flat.components[component].mode_name(ModeContext(self, component, 0.0, x, z, p))

    def modes(self, x, z, p) -> dict[str, str]:
        return {c: self.mode(c, x, z, p) for c in self.components}

    def initial(self, x, z, p):
        """Each component chooses its mode at t = 0 -> (x, z, {component: (mode, why)})."""
        start = {}
        for c in self.components:
            choice = self.flat.components[c].initial_modes(ModeContext(self, c, 0.0, x, z, p))
            why = ""
            if choice is not None:
                assign, why = choice
                x, z = self.assign(c, assign, x, z, p)
            start[c] = (self.mode(c, x, z, p), why)
        return x, z, start

    def switch(self, k: int, t: float, x, z, p):
        """Apply the rule of the component owning indicator k -> (x, z, event).

        The event records the states on both sides (x_before, z_before, x_after, z_after: the rows
        of results.csv, solver/events.py) and, where the component has them, its f, slip velocity
        and slip distance at the instant, lambda and slip_dir on both sides (tipK.lambda's sign;
        a 3-D tip's lambda, slip and slip_dir are lists of their (t_Y, t_Z) components)."""
        comp, event = self.owners[k]
        ctx = ModeContext(self, comp, t, np.array(x, float), np.array(z, float), p)
        before = self.mode(comp, ctx.x, ctx.z, p)
        assign, why = self.flat.components[comp].switch(event, ctx)
        x, z = self.assign(comp, assign, ctx.x, ctx.z, p)
        later = ModeContext(self, comp, t, x, z, p)
        record = {"time": float(t), "component": comp, "before": before,
                  "after": self.mode(comp, x, z, p), "why": why,
                  "x_before": ctx.x, "z_before": ctx.z, "x_after": x.copy(), "z_after": np.array(z, float)}
        for name in ("f", "slip", "slip_distance"):            # continuous across the switch
            if self._has(comp, name):
                record[name] = ctx.values(name)
        for name in ("lambda", "slip_dir"):                    # may jump
            if self._has(comp, name):
                record[f"{name}_before"] = ctx.values(name)
                record[f"{name}_after"] = later.values(name)
        return x, z, record

    def _has(self, comp, name) -> bool:
        """Whether the component has variable `name`, a scalar or a vector (name[1], ...)."""
        return any(f"{comp}.{n}" in self.flat.observed for n in (name, f"{name}[1]"))


@dataclass
class Point:
    """A state on the trajectory: time, x, z and the quadratures integrated from t = 0."""

    t: float
    x: np.ndarray
    z: np.ndarray
    q: np.ndarray


def locate(g, advance, left: Point, right: Point, g_left: float, g_right: float, tol=EVENT_TIME_TOL,
           max_iter: int = LOCATE_ITERATIONS):
    """The first time in (left.t, right.t] at which g turns negative, g_right < 0 (the fallback
    search of runs without IDA's root finding; solver/segments.py is the main one).

    advance(point, tau) integrates from `point` over tau; g(point) is the indicator. Illinois' regula
    falsi, safeguarded: a trial is kept strictly inside the bracket (or bisects it where the bracket
    is a few ulp of t wide), the third of every three trials bisects unless they halved it, and the
    search stops at max_iter trials or once the bracket is tol or 8 ulp of t wide: it terminates by
    construction, whatever g is (steps, kinks, double roots, NaN: not > 0 counts as crossed).
    An indicator that is not positive at `left` (a mode entered with the indicator at 0) is probed
    at left.t + 2^-k (right.t - left.t) for a positive value first; none: the crossing is at left.t.
    -> (the point just past the crossing, its indicator value)."""
    if not g_left > 0:
        span = right.t - left.t
        for k in range(30, 0, -1):
            probe = advance(left, span * 2.0 ** -k)
            gp = g(probe)
            if gp > 0:
                left, g_left = probe, gp
                break
        else:                                 # never positive: the mode cannot hold at all
            return left, g_left
    floor = max(tol, 8 * math.ulp(max(abs(left.t), abs(right.t), 1e-300)))
    side, checked = 0, right.t - left.t
    for it in range(max_iter):
        span = right.t - left.t
        if span <= floor:
            break
        if it % 3 == 0:
            checked = span
        bisect = it % 3 == 2 and span > checked / 2   # the bracket must halve every three trials
        w = 0.5 if bisect or not math.isfinite(g_left / (g_left - g_right)) else g_left / (g_left - g_right)
        tau = span * min(max(w, 0.01), 0.99)
        if not left.t < left.t + tau < right.t:
            tau = span / 2
            if not left.t < left.t + tau < right.t:
                break                         # no float between the ends
        mid = advance(left, tau)
        gm = g(mid)
        if gm == 0:
            return mid, gm
        if not gm > 0:                        # negative (or NaN): the crossing is at or before mid
            right, g_right = mid, gm if math.isfinite(gm) else -abs(g_left)
            if side == -1:
                g_left /= 2                   # Illinois: the stagnant end's value is halved
            side = -1
        else:
            left, g_left = mid, gm
            if side == 1:
                g_right /= 2
            side = 1
    return right, g_right


def contact_stats(hybrid: Hybrid, start: dict, events: list[dict], t_final: float, last: dict) -> dict:
    """Per component: mode at end, time in slip, slip distance, switches, separations, re-contacts."""
    out = {}
    for c in hybrid.components:
        mode, t_prev, slip_time = start[c][0], 0.0, 0.0
        sep, rec, n = [], [], 0
        for e in (e for e in events if e["component"] == c):
            if mode == "slip":
                slip_time += e["time"] - t_prev
            n += e["after"] != e["before"]
            if e["after"] == "separated" and e["before"] != "separated":
                sep.append(e["time"])
            if e["before"] == "separated" and e["after"] != "separated":
                rec.append(e["time"])
            mode, t_prev = e["after"], e["time"]
        if mode == "slip":
            slip_time += max(t_final - t_prev, 0.0)
        dist = last.get(f"{c}.slip_distance", 0.0)
        out[c] = {"mode_at_start": start[c][0], "why_at_start": start[c][1], "mode_at_end": mode,
                  "time_in_slip": slip_time, "slip_distance": float(dist) if math.isfinite(dist) else dist,
                  "switches": n, "separated_at": sep, "recontact_at": rec}
    return out
