"""The slave interface the master algorithms see, and nothing more (MasterSim's slave abstraction).

A slave has named real-valued inputs and outputs and advances its own time in communication steps.
The life cycle, in FMI terms:

    setup(t0)              instantiate (again) and enter initialisation at t0
    set(...) / get(...)    during initialisation: the input values set now are the initial ones
    exit_initialization()  end of initialisation (an FMU freezes its captured values here)
    do_step(t, h)          advance from the communication point t to t + h, inputs held constant
    set(...) / get(...)    between steps: outputs at the current communication point
    terminate()            release what setup acquired; setup may be called again for a new run

Outputs may depend on the inputs set since the last step (direct feedthrough, like the blind-grasp
controller): `get` returns values consistent with the current inputs, unless the slave says
`outputs_after_set = False` (an FMI 3 FMU in Step Mode: FMI 3.0, 4.2.1 "State: Step Mode", forbids
fmi3Get after fmi3Set without an fmi3DoStep in between); the master then reads such a slave's
outputs only right after exit_initialization and after each do_step.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence

import numpy as np


class CosimError(ValueError):
    """A co-simulation is set up wrongly (unknown slave or variable, doubly driven input, bad step)."""


class SlaveError(RuntimeError):
    """A slave could not do what the master asked. `status` is how the run ends: the master keeps
    the samples computed so far and reports the time and this message.

    Where known: `slave` (its name), `time` [s] (the communication point of the failed call),
    `fmi_status` (e.g. "fmi2Discard") and `variable` (e.g. the output that is not finite)."""

    status = "failed"

    def __init__(self, message: str = "", *, slave: str | None = None, time: float | None = None,
                 fmi_status: str | None = None, variable: str | None = None):
        super().__init__(message)
        self.slave, self.time, self.fmi_status, self.variable = slave, time, fmi_status, variable

    def details(self) -> dict:
        """The known fields (slave, time, fmi_status, variable), for Result.stats["failure"]."""
        return {k: v for k, v in (("slave", self.slave), ("time", self.time), ("fmi_status", self.fmi_status),
                                  ("variable", self.variable)) if v is not None}

    def with_message(self, message: str) -> "SlaveError":
        """The same error (class and fields) with another message."""
        err = type(self)(message)
        err.slave, err.time, err.fmi_status, err.variable = self.slave, self.time, self.fmi_status, self.variable
        return err


class Terminated(SlaveError):
    """A slave asked to end the simulation (FMI 3 terminateSimulation, FMI 2 fmi2Terminated after
    fmi2Discard, a Model Exchange FMU's terminateSimulation): the run ends normally at `time`, with
    the samples up to there, as status "terminated" (not a failure)."""

    status = "terminated"

    def inside_step(self, t: float, t_end: float) -> "Terminated":
        """The same request, made inside the communication step (t, t_end): the run ends at t."""
        return self.with_message(f"{self}, inside the communication step from t = {t:.9g} s to t = {t_end:.9g} s; "
                                 "the run ends at its start (this master cannot continue the other slaves from "
                                 "an intermediate time)")


class ContactLost(SlaveError):
    """A monitored quantity of the plant (a tip contact force) is no longer > 0 and the scenario
    says to stop there."""

    status = "contact_lost"


class Slave(ABC):
    """A co-simulation slave: named inputs and outputs, stepped by a master.

    Subclasses fill `_inputs` and `_outputs` (names, in a fixed order) in their constructor."""

    _inputs: Sequence[str] = ()
    _outputs: Sequence[str] = ()
    outputs_after_set: bool = True
    """False: `get` must not follow `set` without a `do_step` in between (FMI 3 Step Mode)."""
    unsupported: Mapping[str, str] = {}
    """Variables the slave has but cannot exchange, name -> type (an FMU's String or Clock variables)."""
    terminated: Terminated | None = None
    """Set (in do_step, or in set at a communication point) when the slave asked to end the simulation
    at its current communication point: the master completes that communication point (the other
    slaves step to it, its samples are recorded) and ends the run there, status "terminated".
    A slave that asks inside a step raises Terminated instead (the run ends at the step's start)."""
    mode_switches: Sequence[dict] = ()
    """Contact mode switches located inside the slave's steps since setup, in time order, as a
    monolithic Result.events lists them ({time, component, before, after, why, ...}, plus slave)."""

    def __init__(self, name: str):
        if not name or "." in name:
            raise CosimError(f"slave name {name!r}: expected a non-empty name without '.'")
        self.name = name

    @property
    def inputs(self) -> list[str]:
        """Names of the inputs, in a fixed order."""
        return list(self._inputs)

    @property
    def outputs(self) -> list[str]:
        """Names of the outputs the master may read and record, in a fixed order."""
        return list(self._outputs)

    def feedthrough(self) -> dict[str, set[str]]:
        """Output -> the inputs it depends on directly (without a step in between). Default: every
        output on every input (safe: a slave that says nothing may have direct feedthrough)."""
        return {o: set(self._inputs) for o in self._outputs}

    def expand(self, name: str) -> list[str]:
        """The scalar variables `name` stands for: the elements of an array, else [name]."""
        return [name]

    @property
    def default_experiment(self) -> tuple[float | None, float | None, float | None]:
        """(start, stop, step) [s] the slave proposes (an FMU's DefaultExperiment); None: no proposal."""
        return (None, None, None)

    @abstractmethod
    def setup(self, t0: float) -> None:
        """Start a run at t0 and enter initialisation (all inputs back at their start values)."""

    def exit_initialization(self) -> None:
        """End initialisation; values captured from the inputs are frozen now."""

    @abstractmethod
    def set(self, values: Mapping[str, float]) -> None:
        """Set inputs by name; raises SlaveError if the slave rejects a value."""

    @abstractmethod
    def get(self, names: Sequence[str]) -> np.ndarray:
        """Values of the named outputs, in the order asked."""

    @abstractmethod
    def do_step(self, t: float, h: float) -> None:
        """Advance from communication point t to t + h; raises SlaveError on failure."""

    def terminate(self) -> None:
        """End the run and release resources (setup may start a new run afterwards)."""

    def _check_step_start(self, t: float):
        """A slave that keeps its own time (`self.t`) steps only from where it is: the master's t to 1e-9."""
        if not abs(t - self.t) <= 1e-9 * max(1.0, abs(t)):
            raise SlaveError(f"{self.name}: asked to step from t = {t:.9g} s, but it is at t = {self.t:.9g} s",
                             slave=self.name, time=t)

    def _checked_inputs(self, values: Mapping[str, float], index: Mapping[str, int]):
        """(position, value) for each input set; unknown names and non-finite values are errors."""
        for n, v in values.items():
            k = index.get(n)
            if k is None:
                self._check_names([n], self._inputs, "input")
            v = float(v)
            if not math.isfinite(v):
                raise SlaveError(f"{self.name}: input {n} = {v} is not finite")
            yield k, v

    def _check_names(self, names, known, what):
        unknown = [n for n in names if n not in known]
        if unknown:
            raise CosimError(f"slave '{self.name}': unknown {what} {', '.join(map(repr, unknown))}; "
                             f"its {what}s are: {', '.join(known)}")

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}: {len(self.inputs)} inputs, {len(self.outputs)} outputs)"
