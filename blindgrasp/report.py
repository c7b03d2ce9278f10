"""The `run` command's work: load, simulate, judge, write the outputs, print the verdict.

An output directory holds
  results.csv           the states, the paper's quantities and balances (FMI cross-check style);
                        --columns states | variables | all, --format parquet (results.parquet)
  results.units.json    the unit of every column (and the aliases of connected variables not written)
  summary.json          the judged outcome (blindgrasp.solver.outcome) and the figures behind it
  scenario.yaml         the resolved scenario actually run (after --set): `blindgrasp run` it again
  fig4.png, joints.png  with --plots (fig6.png, the Fig. 6/7 panels, for a 3-D scenario;
                        contact.png, modes and slip of Coulomb tips: blindgrasp/contact_plot.py);
                        pinch.gif (or .mp4) with --animate, on 3-D axes for a 3-D scenario
Every file is written to a temporary name in the same directory and renamed: complete or absent.
"""
from __future__ import annotations

import json
import sys
import time as _time
from pathlib import Path

from blindgrasp.components import InitializationError
from blindgrasp.solver.files import write_text

from .contact_plot import contact_plot, coulomb_tips
from .discover import check_writable
from .plots import plot
from .runner import prepare
from .scenario import Scenario, ScenarioError

# Exit status of `blindgrasp run` per outcome (2 is bad input or usage, as for every command).
EXIT_CODES = {"converged": 0, "not_settled": 1, "friction_exceeded": 1, "contact_lost": 3, "failed": 4}


def output_dir(path: str | Path) -> Path:
    """The output directory, created if needed; a clear error (discover.check_writable's) if it cannot be."""
    check_writable(path)
    out = Path(path)
    out.mkdir(parents=True, exist_ok=True)
    return out


def spatial(prepared) -> bool:
    """A 3-D run: some component has a Frame3D port (SpatialFinger, SoftTip3D, RigidObject3D)."""
    return any(port.type_name == "Frame3D" for comp in prepared.flat.components.values()
               for port in comp.ports.values())


def figure_title(scenario: Scenario) -> str:
    """The scenario's description (or name) and, on a second line, the overrides it was run with."""
    m = scenario.model
    title = m.description or m.name
    if scenario.overrides:
        title += "\n--set " + ", ".join(scenario.overrides)
    return title


def progress_bar(show: bool):
    """(callback(t_done, t_end), close) for a tqdm bar that appears only after 1 s; no-ops if not shown."""
    if not show:
        return None, lambda: None
    from tqdm import tqdm
    bar = tqdm(total=1.0, delay=1.0, unit="s", unit_scale=False, file=sys.stderr, leave=False,
               bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s simulated [{elapsed}<{remaining}]")

    def update(t_done, t_end):
        bar.total = t_end
        bar.update(t_done - bar.n)

    return update, bar.close


def run(path, overrides, out, plots=False, animate=False, progress=False, columns=None, fmt=None):
    """Run a scenario file and write its outputs into `out`; returns (summary, written paths).
    columns, fmt: the table's (solver/table.py COLUMN_SETS, FORMATS); None: the scenario's
    `output:` section's."""
    out = output_dir(out)
    t0 = _time.perf_counter()
    scenario = Scenario.load(path, overrides)
    load_time = _time.perf_counter() - t0
    prepared = prepare(scenario)
    update, close = progress_bar(progress)
    try:
        result = prepared.simulate(progress=update)
    except InitializationError as err:
        raise ScenarioError(scenario.initial_where(err)) from None
    finally:
        close()
    result.stats["load_time"] = load_time
    result.info.update(title=figure_title(scenario), overrides=list(scenario.overrides))
    return write_outputs(prepared, scenario, result, out, plots, animate, columns, fmt)


def write_outputs(prepared, scenario, result, out: Path, plots=False, animate=False, columns=None, fmt=None):
    """results.csv or .parquet (+ units), scenario.yaml, figures as asked, then summary.json (last,
    so that it records what was written and how long it took). The files an earlier run listed in
    its summary that this one does not write (its figures, say) are removed: the folder holds one run."""
    from blindgrasp.solver.table import FORMATS, units_path, write_table

    earlier = _earlier_files(out)
    columns, fmt = table_options(scenario, columns, fmt)
    written = [write_table(result, out / f"results{FORMATS[fmt]}", columns, fmt)]
    written.append(units_path(written[0]))
    t0 = _time.perf_counter()
    header = f"# The scenario as run: {scenario.source}" + \
             (f" with --set {' '.join(scenario.overrides)}" if scenario.overrides else "") + "\n"
    written.append(write_text(out / "scenario.yaml", header + scenario.to_yaml()))
    figures_error = None
    if (plots or animate) and len(result.time):
        in_3d = spatial(prepared)
        try:
            judged = result.summary()             # the outcome each figure's title states
            if plots and prepared.roles is not None:
                kind = "fig6" if in_3d else "fig4"
                written.append(plot(result, out / f"{kind}.png", kind=kind, summary=judged))
            if plots:
                written.append(plot(result, out / "joints.png", kind="joints", summary=judged))
            if plots and coulomb_tips(result):
                written.append(contact_plot(prepared, result, out / "contact.png", result.info.get("title", ""),
                                            judged))
            if animate:
                if in_3d:
                    from .animation3d import animate3d as draw
                else:
                    from .animation import animate as draw
                written.append(draw(prepared, result, out / "pinch.mp4" if animate == "mp4" else out / "pinch.gif",
                                    title=scenario.model.name))
        except Exception as err:            # a figure must not cost the results and the summary
            figures_error = f"{type(err).__name__}: {err}"
    result.stats["write_time"] = result.stats.get("write_time", 0.0) + _time.perf_counter() - t0
    summary = result.summary()
    summary["files"] = [p.name for p in written] + ["summary.json"]
    stale = [n for n in earlier if n not in summary["files"] and (out / n).is_file()]
    for name in stale:
        (out / name).unlink()
    if stale:
        summary["removed"] = stale                # the earlier run's, not this one's
    if figures_error:
        summary["figures_error"] = figures_error
    written.append(write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n"))
    return summary, written


def table_options(scenario, columns=None, fmt=None) -> tuple[str, str]:
    """(columns, format) of the result table: the command line's, else the scenario's `output:`."""
    out = scenario.model.output
    return columns or out.columns, fmt or out.format


def _earlier_files(out: Path) -> list[str]:
    """The plain file names the summary.json already in `out` lists (none if it is absent or unreadable)."""
    try:
        files = json.loads((out / "summary.json").read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        return []
    return [n for n in files if isinstance(n, str) and n == Path(n).name and n not in ("", ".", "..")]


def _steps(s: dict) -> str:
    """'4919 IDA steps, 6 events located on every step' (the engine: solver/ida.py) or 'N IDAS steps'."""
    steps = s["solver"].get("steps")
    if s["solver"].get("engine") != "ida":
        return f"{steps} IDAS steps"
    n = len(s.get("events") or [])
    return f"{steps} IDA steps, {n} event{'s' * (n != 1)} (indicators checked on every step)"


def verdict(summary: dict, written) -> str:
    """A few lines for the console: outcome and reason, contact, friction, settling, times, files."""
    s = summary
    lines = [f"{s['scenario']['name']}: {s['outcome'].upper().replace('_', ' ')} - {s['reason']}"]
    if s["min_normal_force"] is not None:
        kept = "kept" if s["contact_kept"] else f"lost at t = {s['contact_lost_at']:.4g} s ({s['contact_lost_tip']})"
        lines.append(f"  contact   min f = {s['min_normal_force']:.3g} N ({s['min_normal_force_tip']}, t > {s.get('contact_from', 0):.3g}"
                     + (" s, both tips first touching" if s.get("contact_from") else "") + f"); {kept}")
    if s["max_friction_ratio"] is not None:
        d = s["friction"][s["max_friction_ratio_tip"]]
        mu = "no limit (not judged)" if d["limit"] is None else f"mu = {d['limit']:g}"
        over = f", above for {d['time_over_limit']:.3g} s" if d["time_over_limit"] else ""
        lines.append(f"  friction  max |lambda|/f = {s['max_friction_ratio']:.3g} ({s['max_friction_ratio_tip']}, "
                     f"t = {d['at']:.3g} s) vs {mu}{over}")
    times = {k: v for k, v in s["settling_time"].items()}
    if times:
        unsettled = [k for k, ok in s["settled"].items() if not ok]
        done = {k: v for k, v in times.items() if v is not None and k not in unsettled}
        last = max(done, key=done.get) if done else None
        text = f"last {last} at {done[last]:.3g} s" if last else "none"
        if len(unsettled) == len(times):
            text = f"none of the {len(times)} quantities settled"
        elif unsettled:
            text += f"; not settled: {', '.join(unsettled)}"
        lines.append(f"  settling  {text} (horizon {s['horizon']['stop_time']:g} s)")
    tm = s["timing"]
    lines.append(f"  time      setup {tm['setup']:.2f} s, compile {tm['compile']:.2f} s, "
                 f"integrate {tm['integrate']:.2f} s, write {tm['write'] or 0:.2f} s; {_steps(s)}")
    return "\n".join(lines + written_lines(s, written))


def written_lines(summary: dict, written) -> list[str]:
    """The console's last lines: the files written and, if the figures failed, why."""
    out = Path(written[0]).parent if written else Path(".")
    lines = [f"  wrote     {out}/: {', '.join(Path(p).name for p in written)}"]
    if summary.get("figures_error"):
        lines.append(f"  figures   not written: {summary['figures_error']}")
    return lines
