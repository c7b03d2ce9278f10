"""Contact modes across communication steps: the plant slave's steps with located mode switches.

A plant whose tips switch modes routinely (contact: coulomb: stick / slip / separated) is stepped
as the monolithic run is (solver/segments.py): SUNDIALS IDA with the indicators as root functions
on every internal step (solver/ida.py), the owning component's rule at a located crossing
(solver/hybrid.py Hybrid.switch, z re-initialised consistently), and IDA restarted there until the
step's end. The discrete states (tipK.separated, tipK.slip_dir, ...) are differential states with
x' = 0, so they persist from one step to the next like every other state.

The step's DAE is the plant slave's (cosim/plant_slave.py): the input over the step is
u = u_k + D (x - x_ref) + r tau^2 (D = 0, r = 0: the zero-order hold), tau = (t - t_k) / h carried by
a clock state with tau' = 1 / h (the driver's DAE sees no time). The indicators see the same input.
At a crossing the component's rule runs on the plant's own DAE with the input's value at that
instant written into the input parameters (`effective_p`), so its trial multipliers and the
re-initialised z solve the step's equations exactly.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from blindgrasp.solver.hybrid import Hybrid
from blindgrasp.solver.ida import IdaDriver, Unavailable
from blindgrasp.solver.segments import SegmentRun

from .slave import CosimError


class ModeSteps:
    """The hybrid side of a PlantSlave: its Hybrid, the IDA driver of its step DAE, the step."""

    def __init__(self, slave):
        flat = slave.flat
        self.slave, self.hybrid = slave, Hybrid(flat)
        self.nx = flat.x.numel()
        clock, h = ca.SX.sym("tau_clock"), ca.SX.sym("h")
        tau = slave._tau
        ode, alg = ca.substitute([slave._ode, slave._alg], [tau], [clock])
        g = ca.substitute(slave._with_input(ca.vertcat(*[e for _, e, _ in flat.zero_crossings])), tau, clock)
        self._dae = (ca.vertcat(flat.x, clock), flat.z, ca.vertcat(slave._P, h), ca.vertcat(ode, 1 / h), alg, g)
        # the flat system's parameters with the inputs at their value over the step
        p = [flat.p[k] for k in range(flat.p.numel())]
        for j, k in enumerate(slave.input_positions):
            p[int(k)] = slave._u_affine[j]
        self.effective_p = ca.Function("effective_p", [flat.x, tau, slave._P], [ca.vertcat(*p)])
        self._driver = None

    def driver(self) -> IdaDriver:
        """IDA with root finding on the step DAE (compiled once into the cache, solver/ida.py)."""
        if self._driver is None:
            x, z, P, ode, alg, g = self._dae
            try:
                self._driver = IdaDriver(x, z, P, ode, alg, ca.SX(0, 1), g)
            except Unavailable as err:
                raise CosimError(f"slave '{self.slave.name}': contact modes (contact: coulomb) need IDA with root "
                                 f"finding, which is unavailable: {err}") from None
        return self._driver

    def p_at(self, x, tau: float, P) -> np.ndarray:
        """The flat system's parameters with the inputs' values at state x, tau over the step."""
        return np.array(self.effective_p(x, tau, P)).ravel()

    def initial(self, x, z, P):
        """Each component's mode at the start (Hybrid.initial) with the inputs set now
        -> (x, z, {component: (mode, why)})."""
        p = self.p_at(x, 0.0, P)
        x, z, start = self.hybrid.initial(x, z, p)
        self._g_end = self.hybrid.values(x, z, p)
        return x, z, start

    def step(self, x, z, P, t: float, h: float, on_contact_loss: str) -> "StepRun":
        """One communication step from (x, z) at t over h with parameters P = [p, vec(D), x_ref, r]:
        the switches the inputs' jump at t calls for (`at_jump`), then IDA with its events to t + h.
        The run's events include those at t; its status ok | contact_lost | failed."""
        run = StepRun(self, np.append(P, h), t, t + h, on_contact_loss)
        x, z = self.at_jump(run, x, z, P, t)
        if run.status == "ok":
            run.go(np.append(x, 0.0), z)
        if run.status == "ok":
            xe, ze = run.end()
            self._g_end = self.hybrid.values(xe, ze, self.p_at(xe, 1.0, P))
        return run

    def at_jump(self, run: "StepRun", x, z, P, t: float):
        """The inputs jump at a communication point (a zero-order hold, the controller's new
        output), and with them the multipliers: an indicator positive at the end of the last step
        may start this one negative (a stick force now outside the friction cone). IDA's root
        finding sees only crossings after the start, so that mode switches here, at t, as a located
        crossing would (Hybrid.switch), each indicator at most once; one at 0 (a mode entered at its
        boundary) is left to the driver -> (x, z) to start from (run.status says if it failed)."""
        before, done = self._g_end, set()
        while True:
            p = self.p_at(x, 0.0, P)
            g = self.hybrid.values(x, z, p)
            crossed = [k for k in np.flatnonzero(~(g >= 0)) if before[k] > 0 and k not in done]
            if not crossed:
                return x, z
            k = int(min(crossed, key=lambda i: g[i]))
            done.add(k)
            try:
                x, z, event = self.hybrid.switch(k, t, x, z, p)
            except Exception as err:       # noqa: BLE001 - a failed re-initialisation ends the step here
                run.status, run.message = "failed", f"mode switch at t = {t:.9g} s failed: {err}"
                return x, z
            event["why"] += " (at a communication point: the inputs' jump)"
            run.events.append(event)
            if run._lost(event):
                return x, z


class StepRun(SegmentRun):
    """SegmentRun over one communication step of the clocked step DAE (see the module docstring)."""

    def __init__(self, steps: ModeSteps, P, t: float, t_next: float, on_contact_loss: str):
        self.steps = steps
        super().__init__(steps.driver(), steps.hybrid, steps.slave.options, P, t_next, 2, on_contact_loss,
                         None, None, t0=t)

    def _at_root(self, y):
        nx, d = self.steps.nx, self.driver
        x = self.hybrid.snap(y[:nx])
        return x, y[d.nx: d.nx + d.nz], self.steps.p_at(x, y[nx], self.p[:-1])

    def _resumed(self, x, y):
        return np.append(x, y[self.steps.nx])

    def end(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, z) at the step's end (discrete states snapped)."""
        X, Z, _ = self.samples()
        return X[-1, : self.steps.nx], Z[-1]
