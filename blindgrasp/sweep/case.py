"""One case of a sweep, run in a worker process: the scenario with its structural overrides,
prepared (built, flattened, compiled through the on-disk cache) once per structure and process,
then simulated with the case's parameter values, judged as `blindgrasp run` judges it, and reduced
to a row of metrics. The face's side (it builds scenarios); the engine only calls `run_case`.

A parameter override (components.tip1.k=2e5, a number the flattened system has as a parameter) is a
value of p, not a new build: the controller's bound knowledge follows the plant as in `run`
(Prepared.simulate applies the bindings). Anything else (a section such as simulation.stop_time, a
structural choice such as contact: coulomb) is part of the structure the Prepared is cached by.
"""
from __future__ import annotations

import math
import os
import time
from collections import OrderedDict

import numpy as np

from blindgrasp import yamlfile

# metric -> unit; `outcome` and `reason` are always kept
METRICS = {"outcome": "", "settling_time": "s", "min_normal_force": "N", "max_friction_ratio": "1",
           "rest_friction_ratio": "1", "slip_distance": "m", "final_theta": "rad", "theta_efold": "s",
           "roll_swing": "rad", "roll_efold": "s", "sim_time": "s", "simulate_time": "s", "wall_time": "s"}
DESCRIPTIONS = {
    "settling_time": "the time the last paper quantity settled (null unless every one did)",
    "min_normal_force": "smallest normal force of any tip over t > 0",
    "max_friction_ratio": "largest |lambda_i|/f_i over the run (summary.json's)",
    "rest_friction_ratio": "largest |lambda_i|/f_i at the end: the friction the grasp at rest needs",
    "slip_distance": "largest distance a Coulomb tip slipped (0 for rolling tips)",
    "final_theta": "object angle theta at the end",
    "theta_efold": "e-folding time of theta's motion, from its swing over the second and the last tenth "
                   "(the slowest mode of the grasp: a smaller time, a larger stability margin)",
    "roll_swing": "3-D: peak-to-peak of the roll phi over the last 10 % of the horizon",
    "roll_efold": "3-D: e-folding time of the roll swing, from its swing over the second and the last tenth",
    "sim_time": "IDA's integration alone (summary.json's timing.integrate) [s]",
    "simulate_time": "the whole run: consistent initial state, integration, events, outputs [s]",
    "wall_time": "the whole case in its worker: prepare (first of a structure), simulate, judge [s]",
}
TEST_ABORT = "BLINDGRASP_SWEEP_TEST_ABORT"      # tests only: "abort:ITEM" / "hang:ITEM", the case with override ITEM

_PREPARED: OrderedDict = OrderedDict()          # (base sha256, structural overrides) -> Prepared
_KEEP = 4                                       # structures kept per worker process


def candidates(overrides) -> tuple[dict, list[str]]:
    """(name -> number, the rest) of overrides: components.C.P=<number> may be a parameter of p."""
    params, rest = {}, []
    for item in overrides:
        key, _, raw = item.partition("=")
        if key.startswith("components.") and key.count(".") >= 2:
            value, _ = yamlfile.parse(raw, f"override '{item}'")
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                params[key.removeprefix("components.")] = (float(value), item)
                continue
        rest.append(item)
    return params, rest


def run_case(task: dict) -> dict:
    """task: base (the resolved base scenario), base_sha, source, structural (overrides), params
    (name -> value), test_abort (tests: the case named by $BLINDGRASP_SWEEP_TEST_ABORT). -> the metrics row (outcome failed with the
    reason if the case cannot be run)."""
    t0 = time.perf_counter()
    if task.get("test_abort") == "abort":
        os.abort()
    if task.get("test_abort") == "hang":
        time.sleep(3600)
    try:
        prepared = _prepared(task)
        t1 = time.perf_counter()
        result = prepared.simulate(task["params"] or None)
        t2 = time.perf_counter()
        row = {**metrics(result.summary(), result), "simulate_time": t2 - t1}
    except Exception as err:      # noqa: BLE001 - a case that cannot run is a failed row, the sweep goes on
        row = {"outcome": "failed", "reason": f"{type(err).__name__}: {str(err).strip()[:500]}"}
    row["wall_time"] = time.perf_counter() - t0
    return row


def _prepared(task):
    from blindgrasp.extends import Origins
    from blindgrasp.overrides import apply_override
    from blindgrasp.runner import prepare
    from blindgrasp.scenario import Scenario, ScenarioModel
    import copy

    key = (task["base_sha"], tuple(task["structural"]))
    if key in _PREPARED:
        _PREPARED.move_to_end(key)
        return _PREPARED[key]
    data, origins = copy.deepcopy(task["base"]), Origins(source=task["source"])
    for item in task["structural"]:
        apply_override(data, origins, item, ScenarioModel)
    prepared = prepare(Scenario.from_dict(data, task["source"], task["structural"], origins))
    _PREPARED[key] = prepared
    while len(_PREPARED) > _KEEP:
        _PREPARED.popitem(last=False)
    return prepared


def metrics(s: dict, result) -> dict:
    """The row of one judged run (summary as summary.json has it)."""
    times = s.get("settling_time") or {}
    settled = s.get("settled") or {}
    done = times and all(settled.values()) and all(v is not None for v in times.values())
    final = s.get("final") or {}
    c = result.columns if len(result.time) else {}
    rest = [abs(final[f"lambda{i}"]) / final[f"f{i}"] for i in (1, 2)
            if f"lambda{i}" in final and final.get(f"f{i}", 0) > 0]
    rest += [math.hypot(c[f"lambdaY{i}"][-1], c[f"lambdaZ{i}"][-1]) / c[f"f{i}"][-1] for i in (1, 2)
             if f"lambdaY{i}" in c and f"lambdaZ{i}" in c and f"f{i}" in c and c[f"f{i}"][-1] > 0]
    slips = [c.get("slip_distance") for c in (s.get("contacts") or {}).values() if c.get("slip_distance") is not None]
    return {"outcome": s["outcome"], "reason": s["reason"],
            "settling_time": max(times.values()) if done else None,
            "min_normal_force": s.get("min_normal_force"),
            "max_friction_ratio": s.get("max_friction_ratio"),
            "rest_friction_ratio": max(rest) if rest else None,
            "slip_distance": max(slips) if slips else None,
            "final_theta": final.get("theta"),
            "theta_efold": efold(result, "theta")[1],
            **roll(result),
            "sim_time": (s.get("timing") or {}).get("integrate")}


def efold(result, column) -> tuple:
    """(swing, e-folding time) of a column: its peak-to-peak over the last tenth of the horizon, and
    the e-folding time of that swing between the second tenth and the last (inf if it does not
    decay); (None, None) without the column or with fewer than 20 samples."""
    t = np.asarray(result.time)
    if column not in result.columns or len(t) < 20:
        return None, None
    q, T = np.asarray(result.columns[column]), float(t[-1])
    swing = lambda a, b: float(np.ptp(q[(t >= a * T) & (t <= b * T)]))   # noqa: E731
    early, late = swing(0.1, 0.2), swing(0.9, 1.0)
    return late, 0.8 * T / math.log(early / late) if late > 0 and early > late else math.inf


def roll(result) -> dict:
    """3-D: the plate's roll phi about the line through the contacts, its swing (peak-to-peak) over
    the last tenth of the horizon and the e-folding time of the swing (efold)."""
    swing, tau = efold(result, "phi")
    return {"roll_swing": swing, "roll_efold": tau}
