"""A hybrid run on IDA with root finding (solver/ida.py): integrate to a crossing, switch, restart.

IDA checks every indicator on every internal step and locates a crossing to a few ulp of t, so
the run's events (and hence its answer) do not depend on the output interval. At a crossing the
owning component picks its next mode (solver/hybrid.py `Hybrid.switch`, with a consistent
re-initialisation of z) and IDA restarts there; the samples before it are kept. A mode that cannot
hold at all (its indicator falls from 0 at once) comes back as a crossing at the same instant;
more than ZENO_LIMIT of those at one instant end the run as chatter.

Budgets: the wall clock (Problem.max_wall_time), the steps per output interval
(SolverOptions.max_num_steps) and the switches per instant. A spent budget or an IDA failure ends
the run as `failed`, naming the time, the modes and the reason, with the samples computed so far.
"""
from __future__ import annotations

import math
import time

import numpy as np

from .hybrid import ZENO_LIMIT, Hybrid
from .ida import CODES, DONE, ROOT_AT_START, IdaDriver

PROGRESS_CHUNKS = 50       # a run that reports progress returns to Python 50 times over the horizon
Z_ABSTOL = 1e-10           # absolute tolerance of the algebraic variables in Newton's test (see go)


class SegmentRun:
    """One run's samples, events and status (status ok | contact_lost | failed).

    t0: the start time. The driver samples at k dt from t = 0, so a run from t0 > 0 (a
    co-simulation step, cosim/plant_slave.py) has one output interval: its samples are t0 and t_end.
    A driver on more than the hybrid system's (x, z, p) (the plant slave's clock state and input
    Jacobian) maps its state at a root with `_at_root` and back with `_resumed`."""

    def __init__(self, driver: IdaDriver, hybrid: Hybrid, options, p, t_end: float, n_out: int,
                 on_contact_loss: str, progress, max_wall_time: float | None, t0: float = 0.0):
        self.driver, self.hybrid, self.options, self.p = driver, hybrid, options, p
        self.t_end, self.M, self.t0 = float(t_end), n_out - 1, float(t0)
        if self.t0 != 0.0 and self.M != 1:
            raise ValueError("a run from t0 > 0 has exactly one output interval (n_out = 2)")
        self.dt = (self.t_end - self.t0) / self.M
        self.on_contact_loss, self.progress = on_contact_loss, progress
        self.deadline = time.monotonic() + max_wall_time if max_wall_time else None
        self.max_wall_time = max_wall_time
        d = driver
        self.X, self.Z, self.Q = (np.zeros((n_out, n)) for n in (d.nx, d.nz, d.nq))
        self.events: list[dict] = []
        self.status, self.message, self.t_reached, self.n = "ok", "", 0.0, 1

    def go(self, x0, z0):
        d, o = self.driver, self.options
        # z is outside the error test (suppress_algebraic): its absolute tolerance enters Newton's
        # convergence test only, where 1e-12 on accelerations and multipliers asks for round-off and
        # fails the iteration on 4 % of paper_2d's steps (2 of 5128 steps with 1e-10)
        d.set_options(atol_z=max(o.abstol, Z_ABSTOL) if o.suppress_algebraic else o.abstol)
        self.X[0], self.Z[0] = x0, z0
        y = np.concatenate([x0, z0, np.zeros(d.nq)])
        t, k, reinit, same_instant = self.t0, 1, True, []
        chunk = self.M if self.progress is None else max(1, math.ceil(self.M / PROGRESS_CHUNKS))
        while k <= self.M:
            k1 = min(self.M, k + chunk - 1)
            rc, k, message = d.run(self.p, reinit, t, y, self.dt, k, k1, self.M, self.t_end, self.X, self.Z,
                                   self.Q, o.reltol, o.abstol, o.suppress_algebraic, o.max_num_steps, self.deadline)
            self.n = k
            if rc == DONE:
                reinit = False
                self.t_reached = min(self.t0 + self.dt * (k - 1), self.t_end)
                if self.progress is not None:
                    self.progress(self.t_reached, self.t_end)
                continue
            if rc < 0:
                self._failed(rc, message)
                return
            t, y = d.t_root, d.y_root.copy()
            event = self._switch(t, y, rc)
            if event is None:
                return
            same_instant = [e for e in same_instant if abs(e["time"] - t) <= 1e-12 * max(1.0, t)] + [event]
            if len(same_instant) > ZENO_LIMIT:
                self.status = "failed"
                self.message = (f"contact modes chatter at t = {t:.9g} s ({event['component']}: "
                                f"{', '.join(e['after'] for e in same_instant)}): no consistent mode")
                return
            y = np.concatenate([event.pop("_x"), event.pop("_z"), y[d.nx + d.nz:]])
            if self._lost(event):
                return
            reinit = True
            if self.deadline is not None and time.monotonic() > self.deadline:
                self._failed(-2, f"the wall-clock budget ran out at t = {t:.9g} s")
                return
        self.t_reached = self.t_end

    def _switch(self, t: float, y: np.ndarray, rc: int) -> dict | None:
        """The mode switch at a root (the first indicator that crossed) -> its event, or None (failed)."""
        d, h = self.driver, self.hybrid
        crossed = np.flatnonzero(d.roots[: d.ng])
        i = int(crossed[0])
        self.t_reached = t
        try:
            x, z, p = self._at_root(y)
            x, z, event = h.switch(i, t, x, z, p)
        except Exception as err:           # noqa: BLE001 - a failed re-initialisation ends the run here
            self.status, self.message = "failed", f"mode switch at t = {t:.9g} s failed: {err}"
            return None
        if rc == ROOT_AT_START:
            event["why"] += " (the mode entered at this instant could not hold)"
        event["q"] = np.array(y[d.nx + d.nz:], float)      # the quadratures at the root (continuous)
        self.events.append(event)
        return {**event, "_x": self._resumed(x, y), "_z": z}

    def _at_root(self, y: np.ndarray):
        """The driver's state y at a root -> the hybrid system's (x, z, p) there."""
        d = self.driver
        return self.hybrid.snap(y[: d.nx]), y[d.nx: d.nx + d.nz], self.p

    def _resumed(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The driver's differential states after a switch to x (y: the state at the root)."""
        return x

    def _lost(self, event: dict) -> bool:
        """A separation: stop the run (True) or note it and go on, as the scenario asks."""
        if not (event["after"] == "separated" and event["before"] != "separated"):
            return False
        note = f"contact lost at t = {event['time']:.9g} s ({event['component']} separated)"
        if self.on_contact_loss == "stop":
            self.status, self.message = "contact_lost", note
            return True
        if "contact lost" not in self.message:
            self.message = (self.message + "; " if self.message else "") + note + ", run continued as the scenario asks"
        return False

    def _failed(self, rc: int, message: str):
        t = self.t0 + self.dt * (self.n - 1)
        modes = ", ".join(f"{c} {m}" for c, m in self._modes().items())
        why = {"wall_time": f"the run exceeded max_wall_time = {self.max_wall_time:g} s",
               "steps": "too many IDA steps", "setup": "IDA could not start",
               "failed": "IDA failed"}[CODES.get(rc, "failed")]
        self.status = "failed"
        self.message = (f"{why} after t = {t:.6g} s ({message})" + (f"; modes: {modes}" if modes else ""))

    def _modes(self) -> dict[str, str]:
        k = self.n - 1
        try:
            return self.hybrid.modes(self.X[k], self.Z[k], self.p)
        except Exception:                  # noqa: BLE001 - only for the message
            return {}

    def samples(self):
        """X, Z, Q of the samples written (discrete states snapped)."""
        n = self.n
        return self.hybrid.snap(self.X[:n]), self.Z[:n], self.Q[:n]
