"""A problem: what a run needs, whatever it was written in (a scenario file, Python).

The face turns a scenario file into a Problem; the solver, the FMU export and the co-simulation
take Problems, so none of them needs to know about YAML, the CLI or result files.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from blindgrasp.components import System

from .initialize import InitialSpec
from .outcome import JudgementSettings
from .simulate import SolverOptions


@dataclass
class Problem:
    """A system (built afresh by `build`), its partial initial state and the run settings."""

    name: str
    build: Callable[[], System]            # a new System on every call (components are not shared)
    initial: InitialSpec = field(default_factory=InitialSpec)
    solver: SolverOptions = field(default_factory=SolverOptions)
    stop_time: float = 5.0                 # [s]
    output_interval: float = 0.005         # [s]
    on_contact_loss: str = "stop"          # "stop" | "continue"
    max_wall_time: float | None = 3600.0   # [s] a run that takes longer ends as failed (None: no limit)
    source: str = "<python>"               # where it came from, for messages
    description: str = ""
    judgement: JudgementSettings = field(default_factory=JudgementSettings)   # when a run counts as converged
    document: str = ""                     # the resolved scenario text it came from (hashed in the summary)

    @property
    def n_samples(self) -> int:
        """Output samples, t = 0 included."""
        return int(round(self.stop_time / self.output_interval)) + 1

    def to_dict(self) -> dict:
        """The problem as a scenario document (the schema of blindgrasp/scenario.py): the system's
        components (constructor arguments as given) and connections, the initial specification and
        the run settings. Scenario.from_dict(problem.to_dict()) flattens to the same DAE."""
        doc = self.build().to_dict()
        ini = self.initial
        doc = {"name": self.name, "description": self.description, **{k: v for k, v in doc.items() if k != "name"}}
        doc["initial"] = {"values": {k: float(v) for k, v in ini.values.items()},
                          "free": {k: float(v) for k, v in ini.free.items()},
                          "conditions": list(ini.conditions)}
        doc["simulation"] = {"stop_time": float(self.stop_time), "output_interval": float(self.output_interval),
                             "on_contact_loss": self.on_contact_loss, "max_wall_time": self.max_wall_time}
        doc["solver"] = asdict(self.solver)
        doc["judgement"] = asdict(self.judgement)
        return doc

    def __repr__(self):
        return f"Problem({self.name!r}, t = 0..{self.stop_time:g} s, from {self.source})"
