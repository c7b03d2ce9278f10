"""The event log of a run, and its switches as rows of the result table.

Each mode switch in Result.events (from Hybrid.switch, in time order) is a dict:
  time, component, before, after, why      the switch (modes rolling | stick | slip | separated)
  f [N], slip [m/s], slip_distance [m]     the component's values at the instant (continuous there)
  lambda_before, lambda_after [N]          its tangential force on both sides (tipK.lambda's sign)
  slip_dir_before, slip_dir_after [1]      0 sticking, +1/-1 slipping along +t/-t
                                           (3-D tips: slip, lambda and slip_dir are [t_Y, t_Z] lists,
                                           slip_dir the unit slip direction, [0, 0] sticking)
  episode_slip_distance [m]                a switch that ends a slip episode: the distance slipped in it
  x_before, z_before, x_after, z_after     the states on both sides (STATES: not in summary.json)
  q                                        the quadratures at the instant (continuous)
Hybrid.switch records the states; the IDA driver's runs add q at the root (solver/segments.py);
`add_episodes` adds the episodes, `fill_quadratures` a missing q (CasADi's IDAS runs), `event_rows` evaluates every column at both sides of every switch, and `table` merges those rows
into the samples in time order: two rows at the switch's time (FMI cross-check CSVs allow equal
times at an event), told apart by the column `event` (EVENT_CODES; only in a run that switched).
"""
from __future__ import annotations

import numpy as np

STATES = ("x_before", "z_before", "x_after", "z_after", "q")
EVENT_CODES = {"sample": 0, "before": 1, "after": 2}      # the column `event`
EVENT_DESCRIPTION = ("0 an output sample; 1 the instant just before a mode switch, 2 just after it "
                     "(both rows at the switch's time; summary.json `events` says which switch)")


def log(events) -> list[dict]:
    """The events without their states: what summary.json lists."""
    return [{k: v for k, v in e.items() if k not in STATES} for e in events]


def columns_at(sim, t, X, Z, Q, p) -> dict[str, np.ndarray]:
    """Every column a Simulator's Result has (time, states, algebraics, quadratures, outputs) at
    rows of states X, Z, Q (one row per time in t)."""
    X, Z, Q = (np.asarray(a, float) for a in (X, Z, Q))
    n = X.shape[0]
    cols = {"time": np.asarray(t, float)}
    for names, data in ((sim.flat.x_names, X), (sim.flat.z_names, Z), (sim.quad_names, Q)):
        for k, name in enumerate(names):
            cols[name] = data[:, k]
    if sim._outputs is not None:
        out = np.array(sim._outputs.map(n)(X.T, Z.T, p)).reshape(len(sim.output_names), n) if n \
            else np.zeros((len(sim.output_names), 0))
        for k, name in enumerate(sim.output_names):
            cols[name] = out[k]
    return cols


def add_episodes(events, start_modes: dict, start_distance: dict):
    """episode_slip_distance on each switch that ends a slip episode: slip_distance there minus at
    the episode's start (the switch into slip, or t = 0 for a component that starts in slip)."""
    since = {c: start_distance.get(c, 0.0) for c, mode in start_modes.items() if mode == "slip"}
    for e in events:
        c = e["component"]
        if "slip_distance" not in e:
            continue
        if e["before"] == "slip" and c in since:
            e["episode_slip_distance"] = e["slip_distance"] - since.pop(c)
        if e["after"] == "slip":
            since[c] = e["slip_distance"]


def fill_quadratures(sim, result, dt: float):
    """q of every event that lacks it (the IDA driver records q at the located crossing; CasADi's
    IDAS runs do not): integrated in the old mode from the last output sample or switch before it,
    one short IDAS call per switch, outside the run's counters."""
    cols, p = result.columns, result.p
    if not any("q" not in e for e in result.events):
        return
    F = sim.integrator(dt, 1, restart=True)
    samples = [np.column_stack([cols[n] for n in names]) for names in (sim.flat.x_names, sim.flat.z_names, sim.quad_names)]
    last = None                                    # (t, x, z, q) just after the previous switch
    for e in result.events:
        if "q" not in e:
            j = max(int(np.searchsorted(result.time, e["time"], side="left")) - 1, 0)   # sample before
            start = (result.time[j], *(s[j] for s in samples))
            if last is not None and last[0] >= start[0]:
                start = last
            t0, x0, z0, q0 = start
            tau = e["time"] - t0
            if tau > 0:
                sol = F(x0=x0, z0=z0, p=p, u=tau / dt)
                q0 = q0 + np.array(sol["qf"]).ravel()
            e["q"] = np.array(q0, float)
        last = (e["time"], e["x_after"], e["z_after"], e["q"])


def event_rows(sim, result) -> dict[str, np.ndarray]:
    """Every column at both sides of every switch, in event order (before, after, before, ...),
    with the column `event`; the events must carry their states and q."""
    ev = result.events
    t = np.repeat([e["time"] for e in ev], 2)
    X = [e[f"x_{side}"] for e in ev for side in ("before", "after")]
    Z = [e[f"z_{side}"] for e in ev for side in ("before", "after")]
    Q = [e["q"] for e in ev for _ in range(2)]
    nx, nz, nq = len(sim.flat.x_names), len(sim.flat.z_names), len(sim.quad_names)
    rows = columns_at(sim, t, np.reshape(X, (-1, nx)), np.reshape(Z, (-1, nz)), np.reshape(Q, (-1, nq)),
                      result.p)
    rows["event"] = np.tile([EVENT_CODES["before"], EVENT_CODES["after"]], len(ev)).astype(float)
    return rows


def has_rows(result) -> bool:
    """Whether the result has event rows (a run with modes that switched): then the table has `event`."""
    rows = result.info.get("event_rows")
    return rows is not None and len(rows["time"]) > 0


def table(result) -> dict[str, np.ndarray]:
    """The result's columns with its event rows (result.info["event_rows"], when the run switched)
    merged in time order and the column `event`; at equal times the switch's rows come first (a
    sample at a switch's time is already in the new mode). Without event rows: the columns as they
    are (no `event` column: a run without switches has the columns of one without modes)."""
    cols = result.columns
    if not has_rows(result):
        return cols
    rows = result.info["event_rows"]
    n = len(result.time)
    m = len(rows["time"])
    order = np.argsort(np.concatenate([rows["time"], result.time]), kind="stable")
    merged = {}
    for name in [*cols, "event"]:
        mine = rows.get(name, np.full(m, np.nan))
        theirs = cols.get(name, np.zeros(n))           # `event` of a sample: 0
        merged[name] = np.concatenate([np.asarray(mine, float), np.asarray(theirs, float)])[order]
    return merged
