"""A Model Exchange FMU (FMI 2.0 / 3.0) as a co-simulation slave: the FMU with an integrator.

The integrator is SUNDIALS CVode (BDF, dense Newton) as fmpy ships it (fmpy.sundials.CVodeSolver),
with its root finding on the FMU's event indicators; the inputs are held over each communication
step (zero-order hold), as for a Co-Simulation FMU. Between communication points the slave handles
the FMU's events as the standards prescribe (FMI 2.0, 3.2.3 "State Machine of Calling Sequence"
and 3.2.2 "Event Iteration"; FMI 3.0, 3.2 "Model Exchange", 3.2.1 "Event Mode"):
  - state events: CVode stops where an event indicator changes sign;
  - time events: the integration stops at nextEventTime (from fmi2NewDiscreteStates /
    fmi3UpdateDiscreteStates);
  - step events: fmi*CompletedIntegratorStep asks for Event Mode; it is called after each
    integration to a communication point, a time event or a state event (as fmpy's simulate_fmu
    does: CVode's internal steps are not reported one by one);
at each: fmi*EnterEventMode, the event iteration (fmi2NewDiscreteStates / fmi3UpdateDiscreteStates
until no new discrete states are needed), fmi*EnterContinuousTimeMode, and CVode restarts from
the states the FMU reports (they may jump: a bouncing ball's velocity).

Inputs. In Continuous-Time Mode only continuous inputs may be set: FMI 2.0, 3.2.3 (the calling
sequence table: fmi2SetReal only for continuous Reals there; fmi2SetInteger, fmi2SetBoolean and
fmi2SetString only in Initialization and Event Mode) and FMI 3.0, 3.2.1 (fmi3Set{VariableType} in
Continuous-Time Mode "only for variables with causality = input and variability = continuous").
A discrete input (Integer, Enumeration, Boolean, every FMI 3 integer type, and a Real / Float of
variability discrete) is therefore sent only when its value changes, and a change is an external
event at the slave's communication point: fmi*EnterEventMode, the changed discrete inputs (and the
continuous ones) set, the event iteration, fmi*EnterContinuousTimeMode (an "input" event in
`events`). Continuous inputs are set in Continuous-Time Mode; every input in Initialization Mode.

`events` lists (time, kind) of every event handled. The FMU asking to terminate (terminateSimulation
of fmi2NewDiscreteStates / fmi3UpdateDiscreteStates or of fmi*CompletedIntegratorStep) ends the
integration there: at the end of the step (or at a communication point) `terminated` is set and the
master ends the run there normally; inside the step a slave.Terminated is raised (see slave.Slave).

Tolerance: `rtol` if given, else the DefaultExperiment tolerance, else 1e-6; it is CVode's relative
tolerance and the tolerance given to fmi2SetupExperiment / fmi3EnterInitializationMode. CVode's
absolute tolerances are rtol times the states' nominal values (as fmpy does).
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path


from .fmu_slave import FmuSlave, _NUMERIC
from .slave import CosimError, SlaveError


class _HeldInputs:
    """fmpy's solver calls input.apply(t) at every right-hand side; the inputs are held (set by the master)."""

    def apply(self, time, continuous=True, discrete=True, after_event=False):
        pass


class MeSlave(FmuSlave):
    """A Model Exchange FMU stepped by CVode between communication points, with its events.

    path, name, parameters, workdir, logging, start  as for FmuSlave
    rtol       CVode's relative tolerance (default: the FMU's DefaultExperiment tolerance, else 1e-6)
    max_step   CVode's largest internal step [s] (default: unlimited)
    """

    interface = "ModelExchange"

    def __init__(self, path: str | Path, name: str | None = None, parameters: Mapping[str, object] | None = None,
                 workdir: str | Path | None = None, logging: bool = False, rtol: float | None = None,
                 max_step: float | None = None, max_events_per_step: int = 1000,
                 start: Mapping[str, object] | None = None):
        super().__init__(path, name, parameters, workdir, logging, start=start)
        md = self.model_description
        self.nx = int(md.numberOfContinuousStates)
        self.nz = int(md.numberOfEventIndicators)
        if rtol is not None and not (isinstance(rtol, (int, float)) and 0 < rtol < 1):
            raise CosimError(f"slave '{self.name}': rtol = {rtol!r}: expected a relative tolerance in (0, 1)")
        self.rtol, self.max_step, self.max_events_per_step = rtol, max_step, max_events_per_step
        self._discrete_inputs = {n for n in self._inputs
                                 if self._elements[n].variability in ("discrete", "fixed", "tunable")
                                 or _NUMERIC[self.fmi_version][self._elements[n].type][1] is not None}
        self.events: list[tuple[float, str]] = []
        self._solver = None

    def setup(self, t0: float):
        self.events = []
        self._solver = None
        self._mode = "initialization"
        self._last_set: dict[str, float] = {}
        super().setup(t0)

    def _experiment_tolerance(self) -> float:
        """The integrator's relative tolerance, also given to the FMU (see the module)."""
        if self.rtol is not None:
            return float(self.rtol)
        return super()._experiment_tolerance() or 1e-6

    def exit_initialization(self):
        self._require()
        # FMI 2.0 3.2.3 / FMI 3.0 3.2.1: after exitInitializationMode the FMU is in Event Mode
        self._call(f"fmi{self.fmi_version}ExitInitializationMode", self._fmu.exitInitializationMode)
        self._mode = "event"
        self._event_iteration(self.t, "initial")
        self._continuous_time()
        self._step_mode, self._set_since_step = True, False
        self._restart = True

    def set(self, values: Mapping[str, float]):
        self._require()
        if self.terminated is not None:
            return                              # asked to terminate: takes no more inputs
        if self._mode != "continuous":          # Initialization (or Event) Mode: every input may be set
            super().set(values)
        else:
            # FMI 2.0 3.2.3, FMI 3.0 3.2.1: discrete inputs change in Event Mode only, and are sent
            # only when they change; continuous inputs are set in Continuous-Time Mode
            discrete, last = self._discrete_inputs, self._last_set
            changed = {n: v for n, v in values.items() if n in discrete and last.get(n) != v}
            send = {n: v for n, v in values.items() if n not in discrete}
            if changed:
                self._call(f"fmi{self.fmi_version}EnterEventMode", self._enter_event_mode)
                self._mode = "event"
                super().set({**send, **changed})
                self._event_iteration(self.t, "input")
                self._continuous_time()
            elif send:
                super().set(send)
        self._last_set.update(values)
        self._restart = True                # the right-hand side jumped: CVode restarts at t

    def do_step(self, t: float, h: float):
        self._require()
        if self.terminated is not None:          # asked at this communication point (an input event)
            raise self.terminated
        self._check_step_start(t)
        t_end = t + h
        time, handled = self.t, 0
        if self._restart:
            self._solver.reset(time)
            self._restart = False
        eps = 1e-13 * max(1.0, abs(t_end))     # closer than this to the end: there
        while t_end - time > eps:
            target = t_end
            time_event = self._next_event is not None and self._next_event <= t_end + eps
            if time_event:
                target = max(self._next_event, time)
            if target - time <= eps:                # a time event now: nothing to integrate
                state_event, time = False, target
            else:
                try:
                    state_event, _roots, time = self._solver.step(time, target)
                except RuntimeError as err:
                    raise SlaveError(f"{self.name}: {err} between t = {time:.9g} s and t = {target:.9g} s",
                                     slave=self.name, time=t) from None
            if not state_event and target == t_end:
                time = t_end                # CVode returns tout itself; no roundoff on the grid
            self._call(f"fmi{self.fmi_version}SetTime", self._fmu.setTime, time)
            step_event, terminate = self._call(f"fmi{self.fmi_version}CompletedIntegratorStep",
                                               self._fmu.completedIntegratorStep)
            if terminate:
                self._stop(time, f"fmi{self.fmi_version}CompletedIntegratorStep")
                break
            kind = ("state" if state_event else
                    "time" if time_event and time >= self._next_event - eps else "step" if step_event else None)
            if kind is not None:
                handled += 1
                if handled > self.max_events_per_step:
                    raise SlaveError(f"{self.name}: more than {self.max_events_per_step} events between "
                                     f"t = {t:.9g} s and t = {t_end:.9g} s (chattering?)", slave=self.name, time=t)
                self._call(f"fmi{self.fmi_version}EnterEventMode", self._enter_event_mode)
                self._mode = "event"
                self._event_iteration(time, kind)
                if self.terminated is not None:
                    break
                self._continuous_time()
                self._solver.reset(time)
        if self.terminated is not None and t_end - time > eps:       # inside the step: the run ends at t
            self.t, err, self.terminated = time, self.terminated, None
            raise err.inside_step(t, t_end)
        if time != t_end:
            self._call(f"fmi{self.fmi_version}SetTime", self._fmu.setTime, t_end)
        self.t = t_end
        self._set_since_step = False

    # -- events ------------------------------------------------------------------------------------
    def _enter_event_mode(self):
        return self._fmu.enterEventMode()       # fmi2EnterEventMode / fmi3EnterEventMode

    def _event_iteration(self, time: float, kind: str):
        """fmi2NewDiscreteStates / fmi3UpdateDiscreteStates until no new discrete states are needed."""
        update = self._fmu.newDiscreteStates if self.fmi_version == 2 else self._fmu.updateDiscreteStates
        name = "fmi2NewDiscreteStates" if self.fmi_version == 2 else "fmi3UpdateDiscreteStates"
        for _ in range(self.max_events_per_step):
            need, terminate, _nominals, _values, defined, next_time = self._call(name, update)
            if terminate:
                self._stop(time, name)
                self.events.append((float(time), kind))
                return
            if not need:
                break
        else:
            raise SlaveError(f"{self.name}: the event iteration at t = {time:.9g} s does not converge",
                             slave=self.name, time=time)
        self._next_event = float(next_time) if defined else None
        self.events.append((float(time), kind))

    def _continuous_time(self):
        if self.terminated is not None:
            return                              # asked to terminate in Event Mode: it stays there
        self._call(f"fmi{self.fmi_version}EnterContinuousTimeMode", self._fmu.enterContinuousTimeMode)
        self._mode = "continuous"
        if self._solver is None:
            self._solver = self._make_solver()

    def _make_solver(self):
        from fmpy.sundials import CVodeSolver

        fmu = self._fmu
        return CVodeSolver(nx=self.nx, nz=self.nz, get_x=fmu.getContinuousStates, set_x=fmu.setContinuousStates,
                           get_dx=fmu.getDerivatives if self.fmi_version == 2 else fmu.getContinuousStateDerivatives,
                           get_z=fmu.getEventIndicators, get_nominals=fmu.getNominalsOfContinuousStates,
                           set_time=fmu.setTime, input=_HeldInputs(), startTime=self.t,
                           maxStep=self.max_step if self.max_step is not None else float("inf"),
                           relativeTolerance=self.tolerance, maxNumSteps=100000)

    def _stop(self, time, where):
        """The FMU asked to terminate at `time`: kept in `terminated` (do_step raises it if that is
        inside its step)."""
        self.terminated = self._termination(time, f"{where}: terminateSimulation = true",
                                            f"fmi{self.fmi_version}OK (terminateSimulation)")

    def terminate(self):
        self._solver = None                   # CVode's memory before the FMU's
        super().terminate()


def fmu_slave(path: str | Path, name: str | None = None, interface: str | None = None, **kw) -> FmuSlave:
    """The FMU at `path` as a slave: Co-Simulation if it has that interface (or interface="cs"),
    else Model Exchange through CVode (interface="me")."""
    from fmpy import read_model_description

    if interface not in (None, "cs", "me"):
        raise CosimError(f"FMU {path}: interface {interface!r}: expected 'cs' or 'me'")
    if interface is None:
        md = read_model_description(str(path))
        interface = "cs" if md.coSimulation is not None else "me"
    return (FmuSlave if interface == "cs" else MeSlave)(path, name, **kw)
