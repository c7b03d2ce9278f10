"""Axes of a sweep and the points they span: lists, `{lin: [a, b], n: N}`, `{log: [a, b], n: N}`,
`linked:` parameters that move together, `variants:` (named sets of overrides: a structural choice
such as soft against rigid tips), and grid, random or Latin-hypercube sampling with a seed.

Engine layer (no scenario files here): an axis is a label, the override paths it sets and its values;
`points(axes, sampling)` is the list of cases, each a dict label -> value, in a fixed order (a grid:
the last axis fastest), so that case k is the same case on every machine and in every resumed run.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

SAMPLINGS = ("grid", "random", "latin", "one_at_a_time")


class SweepError(ValueError):
    """A sweep file is wrong; the message names the file, the entry and what was expected."""


@dataclass(frozen=True)
class Axis:
    """label: the table's column; paths: the override keys it sets (several when linked);
    values: its points (a grid axis) or None for a range sampled at random; scale: lin | log | list;
    bounds: (a, b) of a range; variants: a variant axis's values, each name -> its ((path, value), ...)."""

    label: str
    paths: tuple[str, ...]
    values: tuple | None = None
    scale: str = "list"
    bounds: tuple[float, float] | None = None
    variants: tuple[tuple[str, tuple], ...] | None = None

    @property
    def numeric(self) -> bool:
        vals = self.values if self.values is not None else self.bounds
        return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals)

    def overrides(self, value) -> list[str]:
        """The `--set` items of this axis at value (one per linked path; a variant's own items)."""
        if self.variants is not None:
            return [f"{p}={format_value(v)}" for p, v in dict(self.variants)[value]]
        return [f"{p}={format_value(value)}" for p in self.paths]

    def midpoint(self, lo: float, hi: float) -> float:
        """Bisection's next point: arithmetic on a linear axis, geometric on a log axis."""
        return math.sqrt(lo * hi) if self.scale == "log" else 0.5 * (lo + hi)


def format_value(value) -> str:
    """A value as YAML text that reads back exactly (repr of a float round-trips)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if value is None:
        return "null"
    import json
    return json.dumps(value)


def _number(v, where) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SweepError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def parse_axis(label: str, spec, paths: tuple[str, ...], where: str, ranged: bool) -> Axis:
    """One `axes:` entry. ranged: the sampling is random/latin (an axis is a range without n) or the
    axis is searched (find:)."""
    if isinstance(spec, list):
        spec = {"values": spec}
    if not isinstance(spec, dict):
        raise SweepError(f"{where}: expected a list of values, {{lin: [a, b], n: N}} or {{log: [a, b], n: N}}, "
                         f"got {spec!r}")
    kinds = [k for k in ("values", "lin", "log") if k in spec]
    unknown = [k for k in spec if k not in ("values", "lin", "log", "n", "linked")]
    if unknown:
        raise SweepError(f"{where}: unknown key '{unknown[0]}'; expected values, lin, log, n, linked")
    if len(kinds) != 1:
        raise SweepError(f"{where}: give exactly one of values: [...], lin: [a, b], log: [a, b] (got "
                         f"{', '.join(kinds) or 'none'})")
    kind = kinds[0]
    if kind == "values":
        values = spec["values"]
        if not isinstance(values, list) or not values:
            raise SweepError(f"{where}: values: expected a non-empty list, got {values!r}")
        if "n" in spec:
            raise SweepError(f"{where}: n applies to lin/log ranges; a list gives its values itself")
        if ranged:
            raise SweepError(f"{where}: random/latin sampling and find: need a range {{lin: [a, b]}} or "
                             f"{{log: [a, b]}}, not a list")
        return Axis(label, paths, tuple(values), "list")
    ab = spec[kind]
    if not isinstance(ab, list) or len(ab) != 2:
        raise SweepError(f"{where}: {kind}: expected [a, b], got {ab!r}")
    a, b = (_number(v, f"{where}: {kind}") for v in ab)
    if not a < b:
        raise SweepError(f"{where}: {kind}: expected a < b, got [{a:g}, {b:g}]")
    if kind == "log" and a <= 0:
        raise SweepError(f"{where}: log: [{a:g}, {b:g}]: a log-spaced range needs a > 0")
    if ranged:
        if "n" in spec:
            raise SweepError(f"{where}: n is set by the sampling (random/latin: n cases) or the search "
                             "(find:), not per axis")
        return Axis(label, paths, None, kind, (a, b))
    n = spec.get("n")
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise SweepError(f"{where}: {kind}: [a, b] needs n: an integer >= 2 (points, ends included), got {n!r}")
    vals = np.geomspace(a, b, n) if kind == "log" else np.linspace(a, b, n)
    return Axis(label, paths, tuple(float(v) for v in vals), kind, (a, b))


def variant_axis(label: str, variants: dict, where: str, ranged: bool) -> Axis:
    """`{variants: {name: {path: value, ...}, ...}}` (paths already resolved to override keys): an
    axis whose values are the names, each setting its own overrides (a whole component: `tip1:
    {type: RigidTip, ...}` replaces the base's entry). Not for random/latin sampling or a search."""
    if ranged:
        raise SweepError(f"{where}: variants: are named choices; random/latin sampling and find: need a range")
    if not isinstance(variants, dict) or not variants:
        raise SweepError(f"{where}: variants: expected a mapping name -> {{path: value, ...}}, got {variants!r}")
    for name, items in variants.items():
        if not isinstance(items, dict):
            raise SweepError(f"{where}: variants.{name}: expected a mapping path -> value ({{}}: the base as it "
                             f"is), got {items!r}")
    paths = tuple(dict.fromkeys(p for items in variants.values() for p in items))
    return Axis(label, paths, tuple(str(n) for n in variants), "list",
                variants=tuple((str(n), tuple(items.items())) for n, items in variants.items()))


def parse_sampling(spec, where: str) -> tuple[str, int, int]:
    """grid | one_at_a_time | {random: N, seed: S} | {latin: N, seed: S} -> (method, n, seed)."""
    if spec is None or spec in ("grid", "one_at_a_time"):
        return spec or "grid", 0, 0
    if isinstance(spec, dict) and len([k for k in spec if k in SAMPLINGS]) == 1:
        method = next(k for k in spec if k in SAMPLINGS)
        unknown = [k for k in spec if k not in (method, "seed")]
        n, seed = spec[method], spec.get("seed", 0)
        if method != "grid" and not unknown and isinstance(n, int) and not isinstance(n, bool) and n >= 1 \
                and isinstance(seed, int) and not isinstance(seed, bool):
            return method, n, seed
    raise SweepError(f"{where}: expected grid, one_at_a_time, {{random: N, seed: S}} or {{latin: N, seed: S}} "
                     f"(N cases, an integer seed), got {spec!r}")


def points(axes: list[Axis], method: str = "grid", n: int = 0, seed: int = 0) -> list[dict]:
    """The cases, each label -> value. grid: every combination; one_at_a_time: the base (no axis set),
    then each axis's values with the others at the base's; random: n points uniform in each range
    (log-uniform on a log axis); latin: n points, each axis's range cut in n strata, one point in each."""
    if not axes:
        return [{}]
    if method == "one_at_a_time":
        return [{}] + [{a.label: v} for a in axes for v in a.values]
    if method == "grid":
        return [dict(zip([a.label for a in axes], combo)) for combo in itertools.product(*[a.values for a in axes])]
    rng = np.random.default_rng(seed)
    if method == "random":
        u = rng.random((n, len(axes)))
    else:
        u = np.empty((n, len(axes)))
        for j in range(len(axes)):
            u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    out = []
    for row in u:
        case = {}
        for a, t in zip(axes, row):
            lo, hi = a.bounds
            v = lo * (hi / lo) ** t if a.scale == "log" else lo + (hi - lo) * t
            case[a.label] = float(v)
        out.append(case)
    return out
