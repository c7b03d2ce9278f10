"""The result of a run: samples of every column at the output times, the run's status, statistics
and events, and what its judgement and its table need (`info`). Judged by solver/outcome.py,
written by solver/table.py; nothing here plots (figures are the face's: blindgrasp/plots.py)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .outcome import judge
from .table import write_table


@dataclass
class Result:
    """Samples at the output times; `columns` holds every state, observed variable and diagnostic."""

    time: np.ndarray
    columns: dict[str, np.ndarray]
    status: str = "ok"               # ok | contact_lost | terminated (a co-simulation slave asked) | failed
    message: str = ""
    stats: dict = field(default_factory=dict)
    p: np.ndarray | None = None      # parameter values used, captured values included
    mismatches: list[dict] = field(default_factory=list)   # own-valued controller knowledge != plant
    info: dict = field(default_factory=dict)   # what the judgement needs: tips, limits, scenario, units
    events: list = field(default_factory=list)   # mode switches in time order: {time, component,
                                                 # before, after, why} (modes rolling/stick/slip/separated)

    def __getitem__(self, name):
        """The column `name` (a state, observed variable or diagnostic), sampled at `time`."""
        return self.columns[name]

    def __contains__(self, name):
        return name in self.columns

    def __repr__(self):
        t = f"t = {self.time[0]:g}..{self.time[-1]:g} s" if len(self.time) else "no samples"
        return f"Result({self.status}, {len(self.time)} samples, {t}, {len(self.columns)} columns)"

    @property
    def ok(self):
        """True if the run reached its stop time without an event or failure."""
        return self.status == "ok"

    def summary(self, settings=None) -> dict:
        """The judged outcome (converged | not_settled | friction_exceeded | contact_lost | failed),
        its reason and the figures behind it, as in summary.json: see blindgrasp.solver.outcome.
        settings: a JudgementSettings (default: the problem's, stored by Prepared.simulate)."""
        return judge(self, settings)

    def to_csv(self, path, columns: str = "paper") -> Path:
        """results.csv (FMI cross-check style) and, beside it, <name>.units.json; both atomic.
        columns: paper | states | variables | all (solver/table.py, COLUMN_SETS)."""
        return write_table(self, path, columns, "csv")

    def to_parquet(self, path, columns: str = "paper") -> Path:
        """results.parquet (the same columns and values; units in the field metadata) and
        <name>.units.json; both atomic."""
        return write_table(self, path, columns, "parquet")
