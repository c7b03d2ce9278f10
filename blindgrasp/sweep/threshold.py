"""Threshold search: the boundary of an outcome along one axis by bisection, one bisection per value
of the other axes (a curve), all of them in flight together.

A bisection runs both ends of the range first; if one holds (its outcome is among `holds`) and the
other does not, it halves the bracket until it is within the tolerance (absolute; relative on a log
axis, which is halved geometrically). The boundary is the holding end of the last bracket: the
smallest value that holds when the upper end holds, the largest when the lower end does.
Engine layer: rows in, points out.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Point:
    """A case to run: its key in the table, its axis values and extra columns (group, step)."""
    key: str
    values: dict
    extra: dict = field(default_factory=dict)


class Bisection:
    def __init__(self, group: int, label: str, others: dict, bounds, tolerance: float, log: bool, holds):
        self.group, self.label, self.others = group, label, dict(others)
        self.lo, self.hi = bounds
        self.tolerance, self.log, self.holds = tolerance, log, set(holds)
        self.runs = {}                  # value -> holds?
        self.step = 0
        self.bracket = None             # (not holding, holding) once the ends differ
        self.done = False
        self.note = ""

    def point(self, value) -> Point:
        p = Point(f"g{self.group}.s{self.step}", {**self.others, self.label: float(value)},
                  {"group": self.group, "step": self.step})
        self.step += 1
        return p

    def start(self) -> list[Point]:
        return [self.point(self.lo), self.point(self.hi)]

    def width(self, a, b) -> float:
        lo, hi = sorted((a, b))
        return hi / lo - 1 if self.log else hi - lo

    def feed(self, point: Point, row: dict) -> list[Point]:
        self.runs[point.values[self.label]] = row["outcome"] in self.holds
        if self.bracket is None:
            if len(self.runs) < 2:
                return []
            at_lo, at_hi = self.runs[self.lo], self.runs[self.hi]
            if at_lo == at_hi:
                self.done = True
                self.note = f"{'both ends hold' if at_lo else 'neither end holds'}: no boundary in the range"
                return []
            self.bracket = (self.hi, self.lo) if at_lo else (self.lo, self.hi)
        else:
            v = point.values[self.label]
            bad, good = self.bracket
            self.bracket = (bad, v) if self.runs[v] else (v, good)
        bad, good = self.bracket
        if self.width(bad, good) <= self.tolerance:
            self.done = True
            return []
        lo, hi = sorted(self.bracket)
        return [self.point((lo * hi) ** 0.5 if self.log else 0.5 * (lo + hi))]

    def result(self) -> dict:
        bad, good = self.bracket or (None, None)
        return {"group": self.group, **self.others, "axis": self.label,
                "boundary": good, "not_holding": bad, "runs": len(self.runs),
                "width": None if self.bracket is None else self.width(bad, good),
                "holds_above": None if self.bracket is None else good > bad, "note": self.note}


class SearchPlan:
    """Every bisection of a curve; the driver feeds each finished row back to its own."""

    def __init__(self, bisections: list[Bisection], max_runs: int):
        self.bisections, self.max_runs = bisections, max_runs
        self.total = len(bisections) * max_runs

    def start(self) -> list[Point]:
        return [p for b in self.bisections for p in b.start()]

    def feed(self, point: Point, row: dict) -> list[Point]:
        return self.bisections[point.extra["group"]].feed(point, row)

    def results(self) -> list[dict]:
        return [b.result() for b in self.bisections]


class GridPlan:
    """Every case known at the start (a grid or sampled sweep)."""

    def __init__(self, points: list[Point]):
        self.points = points
        self.total = len(points)

    def start(self) -> list[Point]:
        return list(self.points)

    def feed(self, point: Point, row: dict) -> list[Point]:
        return []
