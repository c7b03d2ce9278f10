"""The judged outcome of a run: did the grasp work?

`judge(result)` answers with one of
  converged          contact kept, friction within the limit, every paper quantity settled;
  not_settled        contact kept, friction within the limit, some quantity still moving at the end;
  friction_exceeded  the rolling contact needed more friction than the limit mu for longer than
                     `friction_grace` (a real contact would slip);
  contact_lost       a tip's normal force reached `min_normal_force` (or a tip separated, or slid
                     off its face over an edge);
  failed             the solver stopped (IDAS error), with the time and the reason.
When several apply, the first in the order failed, contact_lost, friction_exceeded, not_settled wins.

Definitions (documented in the summary too):
- settling time of a quantity q: the first output time after which |q - target| stays within its
  tolerance to the end of the run; target = 0 for the quantities the paper drives to zero
  (Delta f'_i, Delta lambda'_i, Delta N'_i, Delta M, S', eqs. 42-47) and the final value for those
  that converge to constants (theta, Y'_1 - Y'_2). None if the last sample is outside the band.
  A 3-D run (Sec. VI) is judged on PAPER_QUANTITIES_3D: eq. (51)'s Deltas, S_Y, S_Z and the plate's
  pose settle to constants, and the pairs of eq. (51) (pair_f, pair_lambdaY, pair_lambdaZ) to zero.
  q is settled if its settling time falls before the judgement window (the last `window` fraction
  of the horizon), i.e. it stayed in its band over the whole window.
- friction ratio |lambda_i| / f_i (3-D: |(lambda_Yi, lambda_Zi)| / f_i), judged only on samples with
  a meaningful normal force f_i > `meaningful_force` x max f_i (so f ~ 1e-30 N at t = 0 does not
  read as a ratio of 1e29).
"""
from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field

import numpy as np

from .diagnostics3d import has_3d_diagnostics
from .events import log as event_log

# The paper's analysis quantities: (column, tends to, default tolerance, unit). Defaults sit two
# to three orders above what paper_2d reaches at 6 s (1e-6 N, 1e-8 kg, 1e-9 N.m; theta changes
# by 6e-7 rad over the last 10 %) and one to two below its transients (forces ~1 N, theta ~0.05 rad):
# forces 1e-3 N is 0.1 % of the paper's f_d = 1 N; dM 1e-4 kg is 0.25 % of M = 40 g; S' 1e-5 N.m is
# the force tolerance times the 1 cm tip radius; theta 1e-4 rad (0.006 deg); dY 1e-5 m (10 um).
PAPER_QUANTITIES = {
    "delta_f1": ("zero", 1e-3, "N"), "delta_f2": ("zero", 1e-3, "N"),
    "delta_lambda1": ("zero", 1e-3, "N"), "delta_lambda2": ("zero", 1e-3, "N"),
    "delta_N1": ("zero", 1e-3, "N"), "delta_N2": ("zero", 1e-3, "N"),
    "delta_M": ("zero", 1e-4, "kg"), "S": ("zero", 1e-5, "N.m"),
    "theta": ("constant", 1e-4, "rad"), "dY": ("constant", 1e-5, "m"),
}
# The 3-D grasp (Sec. VI, eq. 51; solver/diagnostics3d.py): the Deltas settle to constants, not to 0
# (5 finger joints cannot zero all 10 of them), paired as eq. (51) says (pair_* -> 0). Bands suit
# f_d = 0.1 N and a 6.7 g plate (paper_3d): forces 1e-4 N (0.1 % of f_d), dM 1e-5 kg (0.15 % of M),
# S 1e-6 N.m (the force band times the 1 cm tip radius), angles 1e-4 rad, lengths 1e-5 m; the card
# (f_d = 0.01 N, 1.3 g) states its own, ten times tighter, in its scenario file.
_F3, _A3, _L3 = 1e-4, 1e-4, 1e-5
PAPER_QUANTITIES_3D = {
    **{f"{k}{i}": ("constant", _F3, "N") for k in ("delta_f", "delta_lambdaY", "delta_lambdaZ", "delta_N")
       for i in (1, 2)},
    "delta_N0": ("constant", _F3, "N"), "delta_M": ("constant", 1e-5, "kg"),
    "pair_f": ("zero", _F3, "N"), "pair_lambdaY": ("zero", _F3, "N"), "pair_lambdaZ": ("zero", _F3, "N"),
    "S_Y": ("constant", 1e-6, "N.m"), "S_Z": ("constant", 1e-6, "N.m"),
    "theta": ("constant", _A3, "rad"), "psi": ("constant", _A3, "rad"), "phi": ("constant", _A3, "rad"),
    "x_obj": ("constant", _L3, "m"), "y_obj": ("constant", _L3, "m"), "z_obj": ("constant", _L3, "m"),
}


def quantity_table(columns) -> dict:
    """The paper quantities a run has: the 3-D set if it has the 3-D diagnostics, else the 2-D one."""
    return PAPER_QUANTITIES_3D if has_3d_diagnostics(columns) else PAPER_QUANTITIES


OUTCOMES = ("converged", "not_settled", "friction_exceeded", "contact_lost", "failed")


@dataclass
class JudgementSettings:
    """When a run counts as converged (scenario section `judgement:`); every field has a default.

    tolerances: per paper quantity (delta_f1, ..., S, theta, dY) its band, in its unit; an entry
        given here replaces the default (PAPER_QUANTITIES).
    targets: per paper quantity "zero" or "constant": what it must settle to (default from
        PAPER_QUANTITIES). A non-redundant grasp (2 joints per finger) balances with Delta's at
        non-zero constants (end of Sec. IV), so its scenario judges them as "constant". For a system without the grasp
        quantities every differential state is judged with `state_tolerance` (its own unit).
    window: the last fraction of the horizon over which every quantity must stay in its band.
    friction_limit: the friction coefficient mu a rolling contact may use, |lambda| <= mu f.
        Default 1.0: finger-pad materials give mu ~ 0.5-1.5 (rubber, silicone, skin on dry rigid
        surfaces), and 1.0 is the value a designer can count on for rubber-like pads. None: not
        judged. A tip with its own Coulomb coefficient (parameter mu_s) is judged against that.
    friction_grace: [s] total time the demand may exceed mu and still count as a micro-slip a real
        contact rides out (the paper's start needs 1.09 for one 5 ms sample while the tips load).
    min_normal_force: [N] contact counts as kept while every f_i stays above this for t > 0.
    meaningful_force: fraction of a tip's peak normal force below which |lambda|/f is not judged.
    """

    tolerances: dict[str, float] = field(default_factory=dict)
    targets: dict[str, str] = field(default_factory=dict)
    window: float = 0.1
    state_tolerance: float = 1e-6
    friction_limit: float | None = 1.0
    friction_grace: float = 0.02
    min_normal_force: float = 0.0
    meaningful_force: float = 0.01

    def target(self, name: str, table=PAPER_QUANTITIES) -> str:
        return self.targets.get(name, table.get(name, ("constant",))[0])

    def tolerance(self, name: str, table=PAPER_QUANTITIES) -> float:
        return self.tolerances.get(name, table[name][1] if name in table else self.state_tolerance)


def settling_time(t: np.ndarray, q: np.ndarray, tol: float, target: float) -> float | None:
    """First time after which |q - target| <= tol to the end; None if the last sample is outside."""
    outside = np.flatnonzero(~(np.abs(q - target) <= tol))      # NaN counts as outside
    if not outside.size:
        return float(t[0])
    k = outside[-1] + 1
    return round(float(t[k]), 12) if k < len(t) else None


def friction_demand(t, f, lam, limit, settings: JudgementSettings) -> dict:
    """|lambda|/f over the samples with a meaningful normal force (t > 0) and the time above limit."""
    later = t > 0
    peak = float(np.max(f[later])) if later.any() else 0.0
    ok = later & (f > settings.meaningful_force * peak) & (f > 0)
    if not ok.any():
        return {"max_ratio": None, "at": None, "limit": limit, "time_over_limit": 0.0}
    ratio = np.abs(lam[ok]) / f[ok]
    k = int(np.argmax(ratio))
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    # a Coulomb tip in slip sits at |lambda| = mu_k f exactly: round-off above mu is not an excess
    over = 0.0 if limit is None else float(np.count_nonzero(ratio > limit * (1 + 1e-9))) * dt
    return {"max_ratio": float(ratio[k]), "at": float(t[ok][k]), "limit": limit, "time_over_limit": over}


def _contact(result, tips, settings):
    """(min normal force over t > 0, the tip, when contact was lost or None, on which tip, why).
    t > info["contact_from"] instead where a run says so (the MuJoCo plant: both tips first touched then)."""
    t, c = result.time, result.columns
    later = t > result.info.get("contact_from", 0.0)     # a plant whose tips start apart (MuJoCo): from first touch
    f_min, f_tip = None, None
    lost_at, lost_tip, why = None, None, ""
    for tip in tips:
        f = c.get(f"{tip}.f")
        if f is None or not later.any():
            continue
        k = int(np.argmin(f[later]))
        if f_min is None or f[later][k] < f_min:
            f_min, f_tip = float(f[later][k]), tip
        low = np.flatnonzero(later & ~(f > settings.min_normal_force))
        if low.size and (lost_at is None or t[low[0]] < lost_at):
            lost_at, lost_tip = float(t[low[0]]), tip
            why = f"its normal force fell to {f[low[0]]:.3g} N"
            if settings.min_normal_force > 0 and f[low[0]] > 0:     # still pressing: a judgement, not a loss
                why = f"{why}, below judgement.min_normal_force = {settings.min_normal_force:g} N"
    for ev in getattr(result, "events", None) or []:           # hybrid contact modes, when present
        if ev.get("after") == "separated" and (lost_at is None or ev["time"] < lost_at):
            lost_at, lost_tip, why = float(ev["time"]), ev.get("component"), ev.get("why") or "it separated"
    if result.status == "contact_lost" and lost_at is None:   # the run stopped: the lost sample is not kept
        m = _LOST.search(result.message)
        lost_at = float(m.group(1)) if m else (float(t[-1]) if len(t) else 0.0)
        lost_tip = m.group(2).split(".")[0] if m else None
        why = f"{m.group(2)} {m.group(3)}".strip() if m else result.message
    return f_min, f_tip, lost_at, lost_tip, why


_LOST = re.compile(r"at t = ([-+0-9.eE]+) s \((\w+(?:\.\w+)?)\s*([^)]*)\)")   # "at t = 0.06 s (tip2.f = 0.000e+00)"


def _settling(result, settings, stop_time):
    """Per quantity: settling time, settled or not, and how far outside its band it ends
    (max |q - target| over the window, in tolerances)."""
    t, c = result.time, result.columns
    table = quantity_table(c)
    names = [n for n in table if n in c] or list(result.info.get("states", []))
    times, settled, excess = {}, {}, {}
    start = stop_time * (1 - settings.window)
    for n in names:
        q = np.asarray(c[n], float)
        if not len(q):
            continue
        target = 0.0 if settings.target(n, table) == "zero" else float(q[-1])
        tol = settings.tolerance(n, table)
        times[n] = settling_time(t, q, tol, target)
        settled[n] = times[n] is not None and times[n] <= start + 1e-12
        excess[n] = float(np.max(np.abs(q[t >= start] - target), initial=0.0)) / tol
    return times, settled, excess


def _fmt(x, unit=""):
    return "n/a" if x is None else f"{x:.3g}{' ' + unit if unit else ''}"


def judge(result, settings: JudgementSettings | None = None) -> dict:
    """The summary of a run (what DIR/summary.json holds); see the module docstring for the rules.

    Reads what Prepared.simulate stored in `result.info` (tips and their own mu, scenario name and
    hash, horizon, the settings unless given) and `result.stats` (solver counters, timing); works on any Result."""
    info = result.info
    settings = settings or info.get("judgement") or JudgementSettings()
    t, c = result.time, result.columns
    stop_time = info.get("stop_time", float(t[-1]) if len(t) else 0.0)
    t_end = float(t[-1]) if len(t) else 0.0
    tips = info.get("tips", [])

    f_min, f_tip, lost_at, lost_tip, lost_why = _contact(result, tips, settings)
    contact_kept = lost_at is None and result.status != "contact_lost"
    own = info.get("tip_mu", {})       # a tip with its own Coulomb coefficient is judged against it
    limits = {tip: own.get(tip, settings.friction_limit) for tip in tips}
    friction = {}
    for tip in tips:
        lam = _tangential(c, tip)
        if f"{tip}.f" in c and lam is not None:
            friction[tip] = friction_demand(t, np.asarray(c[f"{tip}.f"]), lam, limits.get(tip), settings)
    ratios = [(d["max_ratio"], tip) for tip, d in friction.items() if d["max_ratio"] is not None]
    max_ratio, ratio_tip = max(ratios) if ratios else (None, None)
    slipping = sorted((tip for tip, d in friction.items() if d["time_over_limit"] > settings.friction_grace),
                      key=lambda tip: -friction[tip]["time_over_limit"])
    times, settled, excess = _settling(result, settings, stop_time)
    moving = [n for n, ok in settled.items() if not ok]
    table = quantity_table(c)

    stats = result.stats
    if result.status not in ("ok", "contact_lost"):
        outcome = "failed"
        reason = f"The solver stopped at t = {t_end:.4g} s of {stop_time:g} s: {result.message}"
    elif not contact_kept:
        outcome = "contact_lost"
        head, _, detail = lost_why.partition(": ")
        if head.endswith("off the face"):        # an edge event (components/contact.py): say so first
            reason = f"{lost_tip} {head} at t = {lost_at:.4g} s ({detail.split(';')[0]}): the grip did not hold."
        elif "below judgement.min_normal_force" in lost_why:
            reason = (f"{lost_tip}'s normal force fell below min_normal_force at t = {lost_at:.4g} s ({lost_why}): "
                      "the grip is judged too weak.")
        else:
            reason = (f"{lost_tip} lost contact with the object at t = {lost_at:.4g} s ({lost_why}): "
                      "the grip did not hold.")
    elif slipping:
        d = friction[slipping[0]]
        outcome = "friction_exceeded"
        reason = (f"{slipping[0]} needed |lambda|/f up to {d['max_ratio']:.3g} (at t = {d['at']:.3g} s), above "
                  f"the friction limit mu = {d['limit']:g} for {d['time_over_limit']:.3g} s: a real contact "
                  "would slip.")
    elif moving or t_end < stop_time * (1 - 1e-9):
        outcome = "not_settled"
        if moving:
            worst = max(moving, key=lambda n: excess[n])
            unit = table.get(worst, ("", 0, ""))[2]
            what = "ends at" if settings.target(worst, table) == "zero" else "still changes by"
            size = abs(c[worst][-1]) if what == "ends at" else excess[worst] * settings.tolerance(worst, table)
            which = (f"none of the {len(times)} quantities settled" if len(moving) == len(times)
                     else f"{', '.join(moving)} did not settle")
            reason = (f"Contact was kept but {which} over the last "
                      f"{settings.window:.0%} of the {stop_time:g} s horizon ({worst} {what} {size:.3g} {unit}, "
                      f"tolerance {settings.tolerance(worst, table):g}).")
        else:
            reason = f"The run ended at t = {t_end:.4g} s, before the horizon ({stop_time:g} s)."
    else:
        outcome = "converged"
        last = max(times, key=lambda n: times[n] or 0.0) if times else None
        grip = f"Contact kept (min f = {_fmt(f_min, 'N')})"
        if max_ratio is not None and friction[ratio_tip]["time_over_limit"] > 0:
            d = friction[ratio_tip]
            grip += (f", friction within mu = {d['limit']:g} but for {d['time_over_limit']:.3g} s (peak "
                     f"|lambda|/f = {max_ratio:.3g} at t = {d['at']:.3g} s)")
        elif max_ratio is not None:
            grip += f", friction within mu (peak |lambda|/f = {max_ratio:.3g})"
        slips = [f"{tip} slipped for {d['time_in_slip']:.3g} s and stuck again"
                 for tip, d in (stats.get("contacts") or {}).items() if d.get("time_in_slip")]
        constants = [n for n in times if settings.target(n, table) == "constant" and
                     table.get(n, ("constant",))[0] == "zero"]
        rest = f" ({', '.join(constants)} at constants, as the scenario's judgement asks)" if constants else ""
        reason = grip + (f"; {', '.join(slips)}" if slips else "") + \
            (f"; every quantity settled{rest} (the last, {last}, at t = {times[last]:.3g} s)." if last else ".")

    summary = {
        "outcome": outcome,
        "converged": outcome == "converged",
        "reason": reason,
        "status": result.status,
        "message": result.message,
        "scenario": {"name": info.get("name", ""), "description": info.get("description", ""),
                     "source": info.get("source", ""), "sha256": info.get("sha256"),
                     "overrides": list(info.get("overrides", []))},
        "horizon": {"stop_time": stop_time, "reached": t_end},
        "contact_kept": contact_kept,
        "contact_lost_at": lost_at,
        "contact_lost_tip": lost_tip,
        "min_normal_force": f_min,
        "min_normal_force_tip": f_tip,
        "max_friction_ratio": max_ratio,
        "max_friction_ratio_tip": ratio_tip,
        "friction_limit": _one(limits),
        "friction": friction,
        "friction_ratio_definition": (f"|lambda_i|/f_i over samples t > 0 with f_i > "
                                      f"{settings.meaningful_force:g} x max f_i; exceeded if above mu for "
                                      f"more than {settings.friction_grace:g} s in total"),
        "settling_time": times,
        "settled": settled,
        "tolerances": {n: settings.tolerance(n, table) for n in times},
        "final": _final(result),
        "solver": stats.get("solver", {}),
        "timing": _timing(stats),
        "events": event_log(getattr(result, "events", None) or []),    # without the states (solver/events.py)
        "mismatches": list(getattr(result, "mismatches", None) or []),   # controller knowledge != plant
        "contacts": stats.get("contacts"),
        "judgement": asdict(settings),
    }
    if info.get("contact_from"):                  # the contact check's start, where a run gives one
        summary["contact_from"] = float(info["contact_from"])
    return _clean(summary)


def _one(limits: dict):
    values = set(limits.values())
    return values.pop() if len(values) == 1 else (dict(limits) if limits else None)


def _tangential(c, tip):
    """The tangential contact force magnitude's samples: lambda (2-D), |(lambda_Y, lambda_Z)| (3-D)."""
    if f"{tip}.lambda" in c:
        return np.asarray(c[f"{tip}.lambda"])
    if f"{tip}.lambda_Y" in c and f"{tip}.lambda_Z" in c:
        return np.hypot(np.asarray(c[f"{tip}.lambda_Y"]), np.asarray(c[f"{tip}.lambda_Z"]))
    return None


def _final(result) -> dict:
    c, info = result.columns, result.info
    extra = ("f1", "f2", "lambda1", "lambda2", "lambdaY1", "lambdaY2", "lambdaZ1", "lambdaZ2")
    names = [n for n in quantity_table(c) if n in c] + [n for n in extra if n in c]
    names += [n for n in info.get("states", []) if n in c]
    return {n: float(c[n][-1]) for n in names if len(c[n])}


def _timing(stats) -> dict:
    """setup (build, flatten, consistent start), compile (integrator and JIT), integrate, write [s]."""
    return {"setup": stats.get("prepare_time", 0.0) + stats.get("init_time", 0.0) + stats.get("load_time", 0.0),
            "compile": stats.get("setup_time", 0.0), "integrate": stats.get("wall_time", 0.0),
            "write": stats.get("write_time")}


def _clean(x):
    """JSON-safe: numpy scalars to floats, NaN/inf to None."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x
