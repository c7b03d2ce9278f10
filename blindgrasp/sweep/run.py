"""Sweep.run: a sweep file's cases on an executor into DIR (the face over the engine: plan,
journal, executor, driver), and what `blindgrasp sweep` prints.

DIR/manifest.json says what was run (the sweep file, its sha256, the resolved base scenario, the
package version, the columns and units); DIR/results.parquet is the table; a threshold search adds
DIR/boundary.json (one entry per bisection: the boundary, the bracket, the runs).
"""
from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

from blindgrasp.errors import ScenarioError

from . import table as tables
from .axes import format_value
from .case import METRICS, run_case
from .driver import Progress, execute
from .executors import PoolExecutor
from .threshold import Bisection, GridPlan, Point, SearchPlan


def version() -> str:
    from importlib.metadata import PackageNotFoundError, version as v
    try:
        return v("blindgrasp")
    except PackageNotFoundError:
        return "unknown"


def plan_of(sweep):
    if sweep.find is None:
        return GridPlan([Point(c.key, c.values) for c in sweep.cases()])
    ax, f = sweep.search_axis(), sweep.find
    return SearchPlan([Bisection(g, ax.label, vals, ax.bounds, f.tolerance, ax.scale == "log", f.holds)
                       for g, vals in enumerate(sweep.groups())], f.steps(ax))


def schema_of(sweep):
    return tables.schema([(a.label, a.numeric) for a in sweep.axes], sweep.metrics, sweep.find is not None)


def manifest_of(sweep, schema, executor_name: str) -> dict:
    units = {**{a.label: sweep.units.get(a.label, "") for a in sweep.axes},
             **{m: METRICS[m] for m in sweep.metrics}}
    return {"sweep": str(sweep.path), "name": sweep.name, "description": sweep.description,
            "sha256": sweep.sha256, "text": sweep.text, "package_version": version(),
            "base": sweep.base_source, "base_resolved": sweep.base, "set": sweep.fixed,
            "axes": [{"label": a.label, "paths": list(a.paths), "scale": a.scale, "unit": sweep.units.get(a.label, ""),
                      "values": list(a.values) if a.values is not None else None,
                      "bounds": list(a.bounds) if a.bounds else None} for a in sweep.axes],
            "sampling": list(sweep.sampling), "metrics": sweep.metrics,
            "find": None if sweep.find is None else {"axis": sweep.find.axis, "holds": list(sweep.find.holds),
                                                      "tolerance": sweep.find.tolerance,
                                                      "max_runs": sweep.find.max_runs},
            "columns": tables.columns(schema), "units": units, "executor": executor_name}


def run(sweep, executor=None, out=None, resume: bool = False, progress: bool = False):
    """Run every case of `sweep` (checked first) on `executor` (default: a pool of 2) into `out`
    (default: a temporary directory); -> (pyarrow Table, summary dict). progress: show a bar, or an
    object like driver.Progress (called with each row; close(); resumed)."""
    sweep.check()
    out = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="blindgrasp-sweep-"))
    out.mkdir(parents=True, exist_ok=True)
    schema = schema_of(sweep)
    executor = executor or PoolExecutor(2)
    if (out / "manifest.json").exists():
        old = tables.read_manifest(out)
        if not resume:
            raise ScenarioError(f"{out}: holds a sweep already ({old.get('sweep')}); pass --resume to continue it, "
                                "or choose another -o")
        if old.get("sha256") != sweep.sha256:
            raise ScenarioError(f"{out}: --resume: the sweep there was run from a file with sha256 "
                                f"{old.get('sha256', '?')[:12]}..., {sweep.path} now has {sweep.sha256[:12]}...: "
                                "the cases would differ; run it into another -o")
    tables.write_manifest(out, manifest_of(sweep, schema, executor.name))
    journal = tables.Journal(out, schema)
    plan = plan_of(sweep)
    numeric = {a.label: a.numeric for a in sweep.axes}

    def row_of(point, m):
        vals = {k: float(v) if numeric[k] else v if isinstance(v, str) else format_value(v)
                for k, v in point.values.items()}
        return {"case": point.key, **vals, **point.extra, **m}

    def make_task(point):
        return sweep.task(sweep.case(point.key, point.values, point.extra))

    bar = progress if callable(progress) else Progress(plan.total, progress, sweep.name)
    t0 = time.perf_counter()
    executor.start()
    interrupted = True
    try:
        rows = execute(plan, executor, journal, make_task, run_case, row_of, bar)
        interrupted = False
    finally:
        bar.close()
        executor.close(kill=interrupted)        # Ctrl-C: the journal has every finished case
    elapsed = time.perf_counter() - t0
    order = [p.key for p in plan.points] if isinstance(plan, GridPlan) else sorted(
        rows, key=lambda k: tuple(int(x[1:]) for x in k.split(".")))
    result = journal.gather(order)
    outcomes = {}
    for r in rows.values():
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
    summary = {"cases": result.num_rows, "failed": outcomes.get("failed", 0), "outcomes": outcomes,
               "resumed": bar.resumed, "elapsed": elapsed, "executor": executor.name, "out": str(out)}
    if isinstance(plan, SearchPlan):
        summary["boundary"] = plan.results()
        tmp = out / ".boundary.json.tmp"
        tmp.write_text(json.dumps(summary["boundary"], indent=1) + "\n")
        tmp.replace(out / "boundary.json")
    return result, summary


def verdict(sweep, summary: dict) -> str:
    s = summary
    lines = [f"{sweep.name}: {s['cases']} cases ({s['failed']} failed"
             + (f", {s['resumed']} from the earlier run" if s["resumed"] else "") + f") in {s['elapsed']:.1f} s on "
             f"{s['executor']}"]
    lines.append("  outcomes  " + ", ".join(f"{o} {n}" for o, n in sorted(s["outcomes"].items(), key=lambda x: -x[1])))
    for b in s.get("boundary", []):
        others = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in b.items()
                           if k not in ("group", "axis", "boundary", "not_holding", "runs", "width", "holds_above",
                                        "note"))
        where = f" at {others}" if others else ""
        if b["boundary"] is None:
            lines.append(f"  boundary{where}: {b['note']} ({b['runs']} runs)")
        else:
            side = "smallest" if b["holds_above"] else "largest"
            lines.append(f"  boundary{where}: {side} {b['axis']} that holds = {b['boundary']:.6g} (fails at "
                         f"{b['not_holding']:.6g}; {b['runs']} runs)")
    lines.append(f"  wrote     {s['out']}/: results.parquet, manifest.json"
                 + (", boundary.json" if s.get("boundary") else ""))
    return "\n".join(lines)
