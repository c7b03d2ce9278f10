"""A system file's commands: `blindgrasp cosim SYSTEM.yaml -o DIR` runs it, `validate` checks it and
`show` describes it (blindgrasp/system_file.py reads it; cosim/system.py is the system).

An output directory holds
  results.csv         "time" first, then one column per recorded output named "slave.variable", the
                      header quoted, each value the shortest text that reads back bit for bit: the FMI
                      cross-check CSV layout
  results.units.json  the unit of every column, from the FMUs' modelDescription (null: none given)
  summary.json        status (completed | failed | terminated), message, the time reached, the
                      communication steps, per slave its doStep calls and the wall time spent in
                      them; no grasp verdict (a system of FMUs has no contact to judge)
  system.yaml         the system as run: every default filled in, FMU paths absolute
  recorded.png        with --plots: the recorded outputs, one panel per unit
Every file is written to a temporary name and renamed (complete or absent). A failed run keeps its
samples up to the failure.
"""
from __future__ import annotations

import json
import sys
import time as _time
from pathlib import Path

from blindgrasp.cosim import CosimError
from blindgrasp.solver.files import atomic_path, write_text
from blindgrasp.solver.table import units_path, write_csv

from . import yamlfile
from .report import output_dir, written_lines
from .system_file import SystemFile, load

# Exit status per status (2 is bad input or usage, as for every command; 4 as `run`'s failed).
EXIT_CODES = {"completed": 0, "terminated": 0, "failed": 4}


def status_of(result) -> str:
    """completed (the stop time reached), terminated (a slave asked to end the run), or failed."""
    if result.status == "ok":
        return "completed"
    return "terminated" if result.status == "terminated" else "failed"     # cosim.Terminated's status


def prepare(sf: SystemFile, step=None, algorithm=None, progress=None):
    """(system with the CLI's values, slaves, master) of a system file; ScenarioError at the entry
    that is wrong."""
    import dataclasses

    system = sf.system
    try:
        system = dataclasses.replace(system, **{k: v for k, v in (("step", step), ("algorithm", algorithm))
                                                if v is not None})
    except CosimError as err:
        raise sf.located(err) from None
    slaves = sf.slaves()
    try:
        return system, slaves, system.master(progress, slaves)
    except CosimError as err:
        raise sf.located(err) from None


def formats(slaves: dict, columns) -> list[str]:
    """The CSV format of each column "slave.variable": %r for a real (the shortest text that reads
    back every bit), %d for an Integer, Enumeration or Boolean (false 0, true 1)."""
    out = []
    for c in columns:
        s, _, v = c.partition(".")
        out.append("%r" if slaves[s].model_variable(v).type in ("Real", "Float64", "Float32") else "%d")
    return out


def units(slaves: dict, columns) -> dict[str, str | None]:
    """column "slave.variable" -> the variable's unit in its FMU's modelDescription."""
    out = {}
    for c in columns:
        s, _, v = c.partition(".")
        out[c] = slaves[s].unit(v)
    return out


def resolved_document(sf: SystemFile, system) -> dict:
    """The system as run, as a system file: every default filled in, FMU paths absolute."""
    slaves = {}
    for spec in system.slaves:
        entry = {"fmu": str(spec.fmu)}
        entry.update({k: v for k, v in (("interface", spec.interface), ("parameters", dict(spec.parameters)),
                                        ("start", dict(spec.start))) if v})
        slaves[spec.name] = entry
    sec = {"slaves": slaves, "connections": [list(c) for c in system.connections], "step": system.step,
           "start_time": system.start_time, "stop_time": system.stop_time, "algorithm": system.algorithm,
           "coupling": system.coupling, "order": list(system.order), "record": list(system.record)}
    doc = {"name": sf.name}
    if sf.description:
        doc["description"] = sf.description
    doc["cosimulation"] = sec
    return doc


def run(path, overrides, out, step=None, algorithm=None, plots=False, progress=False):
    """Co-simulate a system file; write results.csv, results.units.json, system.yaml, (plots)
    recorded.png and summary.json into `out`. Returns (summary, written)."""
    out = output_dir(out)
    t0 = _time.perf_counter()
    sf = load(path, overrides)
    system, slaves, master = prepare(sf, step, algorithm, progress or None)
    load_time = _time.perf_counter() - t0
    try:
        result = master.run(system.stop_time)
    except CosimError as err:
        raise sf.located(err) from None
    ran = system.resolved(master)
    status = status_of(result)
    unit = units(slaves, master.columns)
    written = []
    names = ["time", *master.columns]
    with atomic_path(out / "results.csv") as tmp:
        write_csv(result, tmp, [], names, number=["%r", *formats(slaves, master.columns)])
    written.append(out / "results.csv")
    sidecar = {"file": "results.csv", "units": {"time": "s", **unit},
               "note": "units as the FMUs' modelDescription gives them (null: none given)"}
    written.append(write_text(units_path(out / "results.csv"), json.dumps(sidecar, indent=1) + "\n"))
    header = f"# The system as run: {sf.source}" + (f" with --set {' '.join(sf.overrides)}" if sf.overrides else "")
    written.append(write_text(out / "system.yaml", header + "\n" + yamlfile.dump(resolved_document(sf, ran))))
    figures_error = None
    if plots and len(result.time):
        try:
            from .plots import recorded_figure, save
            title = f"{sf.name} — {status} at t = {result.time[-1]:.6g} s" + (
                f"\n{sf.description}" if sf.description else "")
            written.append(save(recorded_figure(result, unit, title), out / "recorded.png"))
        except Exception as err:          # a figure must not cost the results and the summary
            figures_error = f"{type(err).__name__}: {err}"
    summary = summary_of(sf, ran, slaves, result, status)
    summary["timing"] = {"load": load_time, "run": result.stats.get("wall_time")}
    summary["files"] = [Path(p).name for p in written] + ["summary.json"]
    if figures_error:
        summary["figures_error"] = figures_error
    written.append(write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n"))
    return summary, written


def summary_of(sf: SystemFile, system, slaves: dict, result, status: str) -> dict:
    """What summary.json says of a system's run (no grasp verdict: see the module docstring)."""
    st = result.stats
    reached = float(result.time[-1]) if len(result.time) else None
    per_slave = {}
    for spec in system.slaves:
        sl = slaves[spec.name]
        per_slave[spec.name] = {"fmu": str(spec.fmu), "fmi_version": f"{sl.fmi_version}.0",
                                "interface": "cs" if sl.interface == "CoSimulation" else "me",
                                "do_step_calls": st.get("slave_steps", {}).get(spec.name),
                                "do_step_time": st.get("slave_time", {}).get(spec.name)}
    out = {"system": {"name": sf.name, "file": sf.source, "overrides": list(sf.overrides)},
           "status": status, "message": result.message,
           "time": {"start": system.start_time, "stop": system.stop_time, "reached": reached},
           "step": system.step, "steps": st.get("steps"), "algorithm": system.algorithm, "coupling": system.coupling,
           "slaves": per_slave, "recorded": list(system.record)}
    if st.get("failure"):
        out["failure"] = st["failure"]
    return out


def verdict(summary: dict, written) -> str:
    """A few lines for the console: status, horizon and steps, each slave's calls, the files."""
    s = summary
    t = s["time"]
    reached = "no sample" if t["reached"] is None else f"t = {t['reached']:.6g} s"
    lines = [f"{s['system']['name']}: {s['status'].upper()} at {reached} (from {t['start']:g} s to {t['stop']:g} s)"
             + (f" - {s['message']}" if s["message"] else "")]
    lines.append(f"  cosim     h = {s['step']:g} s, {s['algorithm']}, {s['coupling']}: {s['steps']} steps in "
                 f"{s['timing']['run']:.3g} s")
    for name, d in s["slaves"].items():
        lines.append(f"  slave     {name} (FMI {d['fmi_version']} {d['interface'].upper()}): {d['do_step_calls']} "
                     f"doStep calls, {d['do_step_time']:.3g} s")
    return "\n".join(lines + written_lines(s, written))


# -- validate and show ------------------------------------------------------------------------
def check(path, overrides=()):
    """(system file, slaves, loop or None): every check short of running; ScenarioError if wrong."""
    sf = load(path, overrides)
    slaves = sf.slaves()
    try:
        loop = sf.system.algebraic_loop(slaves)
    except CosimError as err:
        raise sf.located(err) from None
    return sf, slaves, loop


def loop_text(loop: list[str]) -> str:
    return " -> ".join(loop)


def validate(path, overrides=()) -> int:
    """Every check `cosim` makes before running (the master built: connections, records, order,
    step, loops); one line OK, else the ScenarioError."""
    sf = load(path, overrides)
    system, slaves, master = prepare(sf)
    print(f"OK {sf.source} ({sf.name}): {len(slaves)} FMU slaves, {len(master.connections)} connections, "
          f"{len(master.columns)} recorded outputs; h = {master.h:g} s from t = {master.t0:g} s; no algebraic loop")
    return 0


def show(path, overrides=()) -> int:
    sf, slaves, loop = check(path, overrides)
    print("\n".join(describe(sf, slaves, loop)))
    if loop:
        print(f"error: {sf.where('connections')}: algebraic loop {loop_text(loop)}; the master refuses to run it",
              file=sys.stderr)
        return 2
    return 0


def describe(sf: SystemFile, slaves: dict, loop) -> list[str]:
    """The system: each slave's FMU, FMI version, interface and variables (causality, type, unit),
    the connections, the settings and the algebraic loop, if any."""
    s = sf.system
    out = [f"system {sf.name}" + (f": {sf.description}" if sf.description else ""), f"  file: {sf.source}"]
    out += [f"  --set {item}" for item in sf.overrides]
    out += ["", "slaves"]
    for spec in s.slaves:
        sl = slaves[spec.name]
        kind = "Co-Simulation" if sl.interface == "CoSimulation" else "Model Exchange"
        out.append(f"  {spec.name}: {spec.fmu} (FMI {sl.fmi_version}.0, {kind}, model {sl.model_identifier})")
        given = {**{k: ("parameter", v) for k, v in spec.parameters.items()},
                 **{k: ("start", v) for k, v in spec.start.items()}}
        rows = []
        for v in sl.model_description.modelVariables:
            if v.causality not in ("input", "output", "parameter", "structuralParameter", "calculatedParameter") \
                    and v.name not in spec.start:
                continue
            extra = f"given {given[v.name][1]!r} ({given[v.name][0]})" if v.name in given else \
                (f"start {v.start}" if v.start is not None else "")
            if v.name in sl.unsupported:
                extra = (extra + "; " if extra else "") + "not exchanged (the master exchanges numbers and Booleans)"
            unit = v.unit or getattr(v.declaredType, "unit", None) or ""
            shape = f"[{','.join(str(n) for n in v.shape)}]" if getattr(v, "shape", None) else ""
            rows.append((v.name + shape, v.causality, v.type, unit, extra))
        w = [max((len(r[i]) for r in rows), default=0) for i in range(4)]
        out.append("    variables")
        for r in rows:
            out.append("      " + "  ".join(f"{r[i]:<{w[i]}}" for i in range(4)) + ("  " + r[4] if r[4] else ""))
    out += ["", "connections"]
    out += [f"  {a} -> {b}" for a, b in s.connections] or ["  (none)"]
    out += ["", "co-simulation"]
    h = "the FMUs' DefaultExperiment stepSize" if s.step is None else f"{s.step:g} s"
    t0 = "DefaultExperiment startTime (else 0)" if s.start_time is None else f"{s.start_time:g} s"
    t1 = "DefaultExperiment stopTime" if s.stop_time is None else f"{s.stop_time:g} s"
    out.append(f"  step {h}; start {t0}; stop {t1}")
    out.append(f"  {s.algorithm}, {s.coupling}; order: {', '.join(s.order or [p.name for p in s.slaves])}")
    out.append("  record: " + (", ".join(s.record) if s.record is not None else "every output of every slave"))
    out.append("  algebraic loop: " + (loop_text(loop) if loop else "none"))
    return out
