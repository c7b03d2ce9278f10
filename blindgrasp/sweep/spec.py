"""A sweep file (scenarios/sweeps/*.yaml): a base scenario, axes by parameter name, the sampling, the
metrics per case and an optional threshold search. The face's side: it reads YAML; check.py checks every
case's overrides against the scenario schema and the components before the first case runs.

    extends: ../paper_2d.yaml          # the base scenario (relative to this file)
    set:                               # overrides of every case, as --set key.path: value
      simulation.stop_time: 0.2
    axes:                              # label -> values; a parameter name is component.parameter
      tip1.k: {log: [1.0e4, 1.0e7], n: 8}
      object.M: [0.02, 0.04]
      c:                               # a linked axis: both tips' c move together
        linked: [tip1.c, tip2.c]
        lin: [0.5, 2.0]
        n: 4
      tips:                            # a variant axis: named sets of overrides (values: the names)
        variants:
          soft: {}                     # the base as it is
          rigid:                       # a component of another type replaces the base's entry whole
            tip1: {type: RigidTip, r: 0.010}
            tip2: {type: RigidTip, r: 0.020}
    sampling: grid                     # or one_at_a_time (the base, then each axis alone),
                                       # {random: N, seed: S}, {latin: N, seed: S} (axes are ranges)
    metrics: [settling_time, min_normal_force]   # default: all of case.METRICS
    find:                              # a threshold search along one axis (the others: a curve)
      axis: mu
      holds: converged                 # outcome(s) on the side that holds
      tolerance: 1.0e-4                # absolute (a log axis: relative)
      max_runs: 14                     # per bisection, both ends included

Every error is a ScenarioError naming the sweep file (and line), the axis and, for a case, its overrides.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

from blindgrasp import yamlfile
from blindgrasp.errors import ScenarioError, suggest
from blindgrasp.extends import resolve, shown

from .axes import Axis, SweepError, parse_axis, parse_sampling, points, variant_axis
from .case import METRICS
from .check import CaseChecks

KEYS = ("name", "description", "extends", "set", "axes", "derived", "sampling", "metrics", "find")
FIND_KEYS = ("axis", "holds", "tolerance", "max_runs")
SECTIONS = ("simulation", "solver", "judgement", "initial", "cosimulation", "components")


def is_sweep_file(path) -> bool:
    """A YAML mapping with `axes:` or `find:` at the top: a sweep file, not a scenario."""
    try:
        data, _ = yamlfile.read(Path(path))
    except ScenarioError:
        return False
    return isinstance(data, dict) and ("axes" in data or "find" in data)


@dataclass
class Find:
    axis: str
    holds: tuple[str, ...]
    tolerance: float
    max_runs: int

    def steps(self, axis: Axis) -> int:
        """Runs of one bisection: both ends, then halvings until the bracket is within the tolerance."""
        lo, hi = axis.bounds
        width = math.log(hi / lo) / math.log1p(self.tolerance) if axis.scale == "log" else (hi - lo) / self.tolerance
        return 2 + max(0, math.ceil(math.log2(width) - 1e-12))


@dataclass
class Case:
    """One case: its key in the table, its axis values, its overrides (after the sweep's `set:`)."""
    key: str
    values: dict
    overrides: list[str]
    extra: dict = field(default_factory=dict)        # group and step of a threshold search


@dataclass
class Sweep(CaseChecks):
    path: Path
    name: str
    description: str
    base: dict                    # the base scenario, resolved (extends applied), before any override
    base_source: str
    fixed: list[str]
    axes: list[Axis]
    sampling: tuple[str, int, int]
    metrics: list[str]
    find: Find | None
    text: str                     # the sweep file as read
    lines: dict
    units: dict = field(default_factory=dict)   # axis label -> unit
    _checked: dict = field(default_factory=dict, repr=False)
    derived: list = field(default_factory=list)  # Derived parameters, set per case after the axes

    # -- reading --------------------------------------------------------------------------------
    @classmethod
    def load(cls, path) -> "Sweep":
        path = Path(path)
        name = shown(path)
        data, lines = yamlfile.read(path, name)
        if not isinstance(data, dict):
            raise ScenarioError(f"{name}: expected a sweep mapping (extends, axes, ...), got {data!r:.60}")

        def where(*keys):
            line = lines.get(tuple(keys))
            at = ".".join(str(k) for k in keys)
            return f"{name}:{line}: {at}" if line else f"{name}: {at}"

        for key in data:
            if key not in KEYS:
                raise ScenarioError(f"{where(key)}: unknown key '{key}'{suggest(key, KEYS)}; a sweep file has "
                                    f"{', '.join(KEYS)}")
        ref = data.get("extends")
        if not isinstance(ref, str) or not ref.strip():
            raise ScenarioError(f"{where('extends')}: expected the base scenario file (relative to this file), "
                                f"got {ref!r}")
        base_path = path.parent / ref
        if not base_path.exists():
            raise ScenarioError(f"{where('extends')}: no such file '{ref}' (looked for {shown(base_path)})")
        base_source = shown(base_path)
        base, _, _ = resolve(base_path, base_source)
        components = base.get("components") if isinstance(base.get("components"), dict) else {}
        fixed = _fixed(data.get("set"), where, components)
        find = _find(data.get("find"), where)
        try:
            sampling = parse_sampling(data.get("sampling"), where("sampling"))
        except SweepError as err:
            raise ScenarioError(str(err)) from None
        axes_spec = data.get("axes") or {}
        if not isinstance(axes_spec, dict) or (not axes_spec and find is None):
            raise ScenarioError(f"{where('axes')}: expected a mapping label -> values (e.g. tip1.k: [1e5, 1e6]), "
                                f"got {axes_spec!r}")
        if find is not None and find.axis not in axes_spec:
            raise ScenarioError(f"{where('find', 'axis')}: '{find.axis}' is not an axis{suggest(find.axis, axes_spec)}"
                                f" (axes: {', '.join(axes_spec) or 'none'})")
        axes = []
        for label, spec in axes_spec.items():
            at = where("axes", label)
            ranged = sampling[0] in ("random", "latin") or (find is not None and find.axis == label)
            if isinstance(spec, dict) and "variants" in spec:
                axes.append(_variants(label, spec, at, ranged, components))
                continue
            linked = spec.get("linked") if isinstance(spec, dict) else None
            if linked is not None and (not isinstance(linked, list) or not linked
                                       or not all(isinstance(p, str) for p in linked)):
                raise ScenarioError(f"{at}: linked: expected a list of parameter names, got {linked!r}")
            paths = tuple(_path(p, at, components) for p in (linked or [label]))
            try:
                axes.append(parse_axis(label, spec, paths, at, ranged))
            except SweepError as err:
                raise ScenarioError(str(err)) from None
        if find is not None:
            labels = [a.label for a in axes]
            if sampling[0] != "grid":
                raise ScenarioError(f"{where('find')}: a threshold search runs over a grid of the other axes; "
                                    "drop sampling:")
            searched = axes[labels.index(find.axis)]
            if not searched.numeric:
                raise ScenarioError(f"{where('axes', find.axis)}: find: needs a numeric range")
            need = find.steps(searched)
            if need > find.max_runs:
                raise ScenarioError(f"{where('find', 'tolerance')}: bisecting [{searched.bounds[0]:g}, "
                                    f"{searched.bounds[1]:g}] to {find.tolerance:g} takes {need} runs, more than "
                                    f"max_runs = {find.max_runs}: narrow the range or loosen the tolerance")
        metrics = data.get("metrics", list(METRICS))
        if not isinstance(metrics, list) or not all(isinstance(m, str) for m in metrics):
            raise ScenarioError(f"{where('metrics')}: expected a list of metric names ({', '.join(METRICS)})")
        for m in metrics:
            if m not in METRICS:
                raise ScenarioError(f"{where('metrics')}: unknown metric '{m}'{suggest(m, METRICS)}; known: "
                                    f"{', '.join(METRICS)}")
        text = path.read_text(encoding="utf-8-sig")
        sweep = cls(path, str(data.get("name") or path.stem), str(data.get("description") or ""), base,
                    base_source, fixed, axes, sampling, metrics, find, text, lines,
                    derived=_derived(data.get("derived"), where, components))
        return sweep

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()

    def where(self, *keys) -> str:
        line = self.lines.get(tuple(keys))
        return f"{shown(self.path)}:{line}: {'.'.join(keys)}" if line else f"{shown(self.path)}: {'.'.join(keys)}"

    # -- cases ----------------------------------------------------------------------------------
    def case(self, key: str, values: dict, extra: dict | None = None) -> Case:
        items = list(self.fixed)
        for a in self.axes:
            if a.label in values:
                items += a.overrides(values[a.label])
        if self.derived:
            from .axes import format_value
            known = dict(item.split("=", 1) for item in items)          # path -> value as written
            for d in self.derived:
                v = d.value(lambda path: self._number(path, known, d))
                known[d.path] = format_value(v)
                items.append(f"{d.path}={known[d.path]}")
        return Case(key, dict(values), items, dict(extra or {}))

    def _number(self, path: str, known: dict, d) -> float:
        """A derived expression's name: the case's value (axes, set:), else the base scenario's."""
        from blindgrasp.quantities import parse
        at = self.where("derived", d.path.removeprefix("components."))
        if path in known:
            value = yamlfile.parse(known[path], at)[0]
        else:
            value = self.base
            for part in path.split("."):
                if not isinstance(value, dict) or part not in value:
                    raise ScenarioError(f"{at}: {{{path.removeprefix('components.')}}} has no value in this "
                                        f"case: not an axis, not in set:, not in the base scenario {self.base_source}")
                value = value[part]
        return parse(value, f"{at}: {{{path.removeprefix('components.')}}}")[0]

    def cases(self) -> list[Case]:
        """The cases of a grid or sampled sweep, in table order (not a threshold search's)."""
        method, n, seed = self.sampling
        return [self.case(str(k), v) for k, v in enumerate(points(self.axes, method, n, seed))]

    def groups(self) -> list[dict]:
        """A threshold search: the values of the other axes, one bisection each."""
        others = [a for a in self.axes if a.label != self.find.axis]
        return points(others, "grid")

    def search_axis(self) -> Axis:
        return next(a for a in self.axes if a.label == self.find.axis)

    def planned(self) -> list[Case]:
        """What check() covers: every case; for a search, both ends of every bisection (the points
        between lie inside the range)."""
        if self.find is None:
            return self.cases()
        ax = self.search_axis()
        return [self.case(f"g{g}.s{s}", {**vals, ax.label: end}) for g, vals in enumerate(self.groups())
                for s, end in enumerate(ax.bounds)]

    def run(self, executor=None, out=None, resume: bool = False, progress=False):
        """Run every case (checked first) on executor (default: a process pool of 2) into out (default: a
        temporary directory): -> the pyarrow Table (results.parquet); self.run_summary: counts, times,
        a search's boundaries."""
        from .run import run
        table, self.run_summary = run(self, executor, out, resume, progress)
        return table


def _variants(label, spec, where, ranged, components) -> Axis:
    extra = [k for k in spec if k != "variants"]
    if extra:
        raise ScenarioError(f"{where}: a variant axis has variants: only, got '{extra[0]}'")
    variants = spec["variants"]
    if isinstance(variants, dict):
        variants = {name: ({_path(p, f"{where}.variants.{name}", components, whole=True): v
                            for p, v in items.items()} if isinstance(items, dict) else items)
                    for name, items in variants.items()}
    try:
        return variant_axis(label, variants, where, ranged)
    except SweepError as err:
        raise ScenarioError(str(err)) from None


def _path(name: str, where: str, components: dict, whole: bool = False) -> str:
    """An axis's parameter name -> its override key: tip1.k -> components.tip1.k; a section path
    (simulation.stop_time, components.tip1.k) as it is; whole: a component's name alone (tip1 ->
    components.tip1, its whole entry, in a variant)."""
    if whole and isinstance(name, str) and name in components:
        return f"components.{name}"
    if not isinstance(name, str) or "." not in name.strip("."):
        raise ScenarioError(f"{where}: '{name}': expected a parameter name component.parameter (e.g. tip1.k) or "
                            "a scenario path (e.g. simulation.stop_time)")
    head = name.split(".")[0]
    if head in components:
        return f"components.{name}"
    if head in SECTIONS:
        return name
    raise ScenarioError(f"{where}: '{name}': no component '{head}'{suggest(head, list(components) + list(SECTIONS))}"
                        f" in the base scenario (components: {', '.join(components)}; or a section: "
                        f"{', '.join(SECTIONS[:-1])})")


def _fixed(spec, where, components) -> list[str]:
    if spec is None:
        return []
    if not isinstance(spec, dict):
        raise ScenarioError(f"{where('set')}: expected a mapping key.path: value (as --set), got {spec!r}")
    from .axes import format_value
    return [f"{_path(k, where('set', k), components)}={format_value(v)}" for k, v in spec.items()]


def _derived(spec, where, components) -> list:
    """The `derived:` mapping, parsed (blindgrasp/sweep/derived.py)."""
    from .derived import parse
    if spec is None:
        return []
    if not isinstance(spec, dict):
        raise ScenarioError(f"{where('derived')}: expected a mapping parameter: expression, e.g. "
                            f"object.I: \"{{object.M}} * {{object.h}}**2 / 12\", got {spec!r}")
    out = []
    for target, text in spec.items():
        at = where("derived", target)
        try:
            out.append(parse(_path(target, at, components), text, at, lambda n: _path(n, at, components)))
        except ValueError as err:
            raise ScenarioError(str(err)) from None
    return out


def _find(spec, where) -> Find | None:
    if spec is None:
        return None
    if not isinstance(spec, dict):
        raise ScenarioError(f"{where('find')}: expected {{axis: label, holds: converged, tolerance: 1e-4, "
                            f"max_runs: 14}}, got {spec!r}")
    for k in spec:
        if k not in FIND_KEYS:
            raise ScenarioError(f"{where('find', k)}: unknown key '{k}'{suggest(k, FIND_KEYS)}; expected "
                                f"{', '.join(FIND_KEYS)}")
    from blindgrasp.solver.outcome import OUTCOMES
    holds = spec.get("holds", "converged")
    holds = [holds] if isinstance(holds, str) else holds
    if not isinstance(holds, list) or not holds or any(h not in OUTCOMES for h in holds):
        raise ScenarioError(f"{where('find', 'holds')}: expected an outcome or a list of them "
                            f"({', '.join(OUTCOMES)}), got {spec.get('holds')!r}")
    tol, runs = spec.get("tolerance"), spec.get("max_runs", 30)
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not tol > 0:
        raise ScenarioError(f"{where('find', 'tolerance')}: expected a number > 0, got {tol!r}")
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 2:
        raise ScenarioError(f"{where('find', 'max_runs')}: expected an integer >= 2, got {runs!r}")
    if not isinstance(spec.get("axis"), str):
        raise ScenarioError(f"{where('find', 'axis')}: expected the label of one axis, got {spec.get('axis')!r}")
    return Find(spec["axis"], tuple(holds), float(tol), runs)

