"""The `cosim` command's work: the co-simulation a scenario's `cosimulation:` section describes,
run, turned into the same outputs as `blindgrasp run`, and (--compare) set against the monolithic run.

Slaves (blindgrasp/scenario.py, CosimulationModel):
  {from: components}            the plant (everything but the controller), IDAS (cosim.PlantSlave)
  {from: controller, fmi: 2|3}  the controller exported as an FMU, cached by the hash of its law,
                                parameters, interface and the export sources (controller_fmu)
  {fmu: path, interface: cs|me} any FMU, the path relative to the scenario file
Connections: as given ([slave.output, slave.input], whole FMI 3 arrays allowed), or by default (two
slaves: the plant and a controller, exported or an FMU with the exported controller's variable names)
the scenario's own plant <-> controller connections (cosim.controller_connections).

results.csv has the monolithic columns: the paper's diagnostics (solver/diagnostics.py, or
solver/diagnostics3d.py for the 3-D grasp: solver.prepared.run_outputs picks them) are evaluated on
the co-simulated states x(t_k) and the controller's captured q_i(0); the algebraic
variables z (accelerations, rolling multipliers) are solved from 0 = g(x, z, p) at each sample
with the law evaluated at x(t_k) (what a Gauss-Seidel controller outputs at t_k); the integrals
work_in, dissipated and damping_work are trapezoidal sums over every communication point (IDAS
integrates them in the monolithic run). Samples are kept on the scenario's output grid when the
step divides the output interval, else at every communication point. A co-simulation that does not
record every plant state (a plant FMU by path) writes its recorded outputs instead, judged on what
they hold; summary.json says so ("diagnostics").

Coupling: zoh holds the controller's torques over the step; before such a run the sampled loop's
stability is checked (cosim.stability.check: critical step, limiting mode), a warning in the
summary and on the console, a refusal with --strict. jacobian attaches cosim.coupling.
JacobianCoupling to the plant slave: it integrates with u(t) = u_k + du/dy (y(t) - y_k), du/dy
from the controller FMU's directional derivatives.

Coulomb tips: the plant slave switches their modes inside its steps (cosim/plant_modes.py; on IDA,
also with the Jacobian coupling); the switches are the result's events (summary.json `events`),
not extra rows of results.csv.
"""
from __future__ import annotations

import atexit
import hashlib
import json
import os
import shutil
import tempfile
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from blindgrasp.solver.cache import cache_dir
from blindgrasp.solver.files import write_text

from .plots import decorate, figure, horizon_of, outcome_phrase, pairs, save, transient_span, unit_of, unit_text
from .report import figure_title, output_dir, write_outputs
from .scenario import Scenario, ScenarioError

COMPARED = ("theta", "f1", "f2", "lambda1", "lambda2", "delta_f1", "delta_f2", "delta_lambda1", "delta_lambda2",
            "delta_M", "S", "dY",
            # 3-D (solver/diagnostics3d.py): the object's other angles, both tangential forces, S_Y, S_Z
            "psi", "phi", "lambdaY1", "lambdaY2", "lambdaZ1", "lambdaZ2", "delta_lambdaY1", "delta_lambdaY2",
            "delta_lambdaZ1", "delta_lambdaZ2", "delta_N0", "S_Y", "S_Z", "dZ")


def controller_fmu(problem, fmi_version: int) -> Path:
    """The problem's controller as an FMU, exported once per law, parameters, horizon and export code."""
    from blindgrasp.fmu import export_function
    from blindgrasp.fmu.controller import controller_of, controller_spec

    ctrl = controller_of(problem.build())
    spec = controller_spec(ctrl, (0.0, problem.stop_time, problem.output_interval))
    key = hashlib.sha256()
    key.update(ctrl.law.serialize().encode())
    key.update(repr(spec).encode())
    key.update(np.asarray(ctrl.parameter_vector(), float).tobytes())
    key.update(str(fmi_version).encode())
    import blindgrasp.fmu as fmu_pkg
    for src in sorted(Path(fmu_pkg.__file__).parent.rglob("*")):
        if src.suffix in (".py", ".c", ".h", ".inc"):
            key.update(src.read_bytes())
    folder = cache_dir() / "fmu" / key.hexdigest()[:20]       # the compile cache's directory
    path = folder / f"BlindGraspController_fmi{fmi_version}.fmu"
    if not path.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{os.getpid()}_{path.name}"
        export_function(ctrl.law, spec, tmp, fmi_version)
        os.replace(tmp, path)                 # complete or absent, whoever writes it
    return path


def plant_fmu(problem, fmi_version: int) -> Path:
    """The problem's plant as the Co-Simulation FMU `export-plant` and `export-ssp` write (default
    inner step), in a directory that lives as long as the process (its C comes from the compile
    cache: fmu/codegen.py)."""
    from blindgrasp.fmu.plant_export import export_plant

    folder = tempfile.mkdtemp(prefix="blindgrasp_plant_")
    atexit.register(shutil.rmtree, folder, True)
    return export_plant(problem, Path(folder) / "plant.fmu", fmi_version, "cs")


@dataclass
class CosimSetup:
    """What a co-simulation of a scenario consists of (built by `setup`)."""

    master: object                 # a cosim.Master (Jacobi or GaussSeidel)
    plant: str | None              # the slave {from: components}, if any
    controller: str | None         # the slave {from: controller}, if any
    step: float
    algorithm: str
    coupling: str
    fmi: int
    jacobian: object = None        # the cosim.coupling.JacobianCoupling attached to the plant slave, if any
    engine: str = "idas"           # the {from: components} plant: "idas" (cosim.PlantSlave), "fmu" or "mujoco"


def setup(scenario: Scenario, step=None, algorithm=None, coupling=None, fmi=None, progress=None,
          engine: str = "idas") -> CosimSetup:
    """The master and slaves of the scenario's `cosimulation:` section; CLI values override it.
    engine: what simulates the {from: components} plant, "idas" (ours), "fmu" (its Co-Simulation FMU, the
    one export-plant and export-ssp write: plant_fmu) or "mujoco" (cosim/mujoco_plant.py)."""
    from blindgrasp.cosim import ALGORITHMS, CosimError, FmuSlave, PlantSlave, controller_connections, fmu_slave
    from blindgrasp.fmu.controller import controller_of

    sec = scenario.model.cosimulation
    step = sec.step if step is None else step
    algorithm = algorithm or sec.algorithm
    coupling = coupling or sec.coupling
    problem = scenario.problem()
    if not (step > 0 and step <= problem.stop_time):
        raise ScenarioError(f"{scenario.where('cosimulation', 'step')}: communication step h = {step:g} s: "
                            f"expected 0 < h <= the horizon (simulation.stop_time = {problem.stop_time:g} s)")
    if engine not in ("idas", "fmu", "mujoco"):
        raise ScenarioError(f"plant engine {engine!r}: expected 'idas', 'fmu' or 'mujoco'")
    if engine != "idas" and coupling == "jacobian":
        which = "MuJoCo plant" if engine == "mujoco" else "plant FMU"
        raise ScenarioError(f"{scenario.where('cosimulation', 'coupling')}: the {which} takes held torques "
                            "(coupling: zoh); the Jacobian coupling needs our plant's DAE (--plant idas)")
    slaves, plant, ctrl = [], None, None
    # the LIMEX step locates no events: a plant whose contact modes switch (coulomb tips) steps on IDA
    switching = any(c.frequent_events for c in problem.build().components.values())
    for name, spec in sec.slaves.items():
        try:
            if spec.source == "components" and engine == "mujoco":
                from blindgrasp.cosim.mujoco_plant import MujocoSlave
                slaves.append(MujocoSlave(problem, step, name))
                plant = name
            elif spec.source == "components" and engine == "fmu":
                slaves.append(FmuSlave(plant_fmu(problem, fmi or 2), name))
                plant = name
            elif spec.source == "components":
                # with the Jacobian coupling the plant steps in generated C (cosim/limex_c.py, issue 7.5)
                method = "limex" if coupling == "jacobian" and not switching else "idas"
                slaves.append(PlantSlave(problem, name, method=method))
                plant = name
            elif spec.source == "controller":
                version = fmi or spec.fmi or 2
                fmi = version
                slaves.append(FmuSlave(controller_fmu(problem, version), name))
                ctrl = name
            else:
                path = Path(spec.fmu)
                if not path.is_absolute():
                    path = Path(scenario.source).parent / path
                if not path.is_file():
                    raise ScenarioError(f"{scenario.where('cosimulation', 'slaves', name, 'fmu')}: no FMU at {path}")
                slaves.append(fmu_slave(path, name, spec.interface, parameters=spec.parameters, start=spec.start))
        except CosimError as err:
            raise ScenarioError(f"{scenario.where('cosimulation', 'slaves', name)}: {err}") from None
    if sec.connections is not None:
        connections = [tuple(c) for c in sec.connections]
    elif plant and len(slaves) == 2:
        # the scenario's own plant <-> controller connections, under the exported FMU's names
        other = ctrl or next(sl.name for sl in slaves if sl.name != plant)
        system = problem.build()
        cname = controller_of(system).name
        connections = [tuple(e.replace(f"{cname}.", f"{other}.", 1) if e.startswith(f"{cname}.") else e for e in c)
                       for c in controller_connections(system, plant, cname)]
    else:
        raise ScenarioError(f"{scenario.where('cosimulation')}: no connections given; they can be derived only "
                            "for two slaves, a {from: components} plant and a controller")
    try:
        master = ALGORITHMS[algorithm](slaves, connections, step, order=sec.order, progress=progress)
        jacobian = None
        if coupling == "jacobian":
            from blindgrasp.cosim.coupling import JacobianCoupling
            others = [sl for sl in slaves if sl.name != plant]
            if plant is None or len(others) != 1:
                raise CosimError("the Jacobian coupling needs two slaves: a {from: components} plant and the "
                                 "controller")
            jacobian = JacobianCoupling(master.slaves[plant], others[0], master.connections, algorithm)
    except CosimError as err:
        raise ScenarioError(f"{scenario.where('cosimulation')}: {err}") from None
    return CosimSetup(master, plant, ctrl, float(step), algorithm, coupling, fmi or 0, jacobian, engine)


def stability(scenario: Scenario, cs: CosimSetup, monolithic=None):
    """cosim.stability.check of the sampled loop (zero-order hold, plant + controller), or None
    when it does not apply (the Jacobian coupling, or no plant-controller loop); linearised at the
    end of `monolithic` (the scenario's finished monolithic run) if given, else of a run made now. The MuJoCo plant: the
    stricter of its initial state (the tips not yet touching: the free distal links limit the step) and
    its rest state (cosim/mujoco_stability.py)."""
    if cs.coupling != "zoh" or cs.plant is None or len(cs.master.slaves) != 2:
        return None
    from blindgrasp.cosim import CosimError
    from blindgrasp.cosim.stability import LoopModel, check
    try:
        if cs.engine == "mujoco":       # the stricter of the approach (tips apart, t = 0) and the grasp (rest)
            from blindgrasp.cosim.mujoco_stability import MujocoLoopModel
            problem = scenario.problem()
            reports = [check(problem, cs.step, cs.algorithm, MujocoLoopModel(problem, at=at, monolithic=monolithic))
                       for at in ("initial", "rest")]
            return min(reports, key=lambda r: r.critical_step)
        problem = scenario.problem()
        return check(problem, cs.step, cs.algorithm, LoopModel(problem, monolithic=monolithic))
    except CosimError as err:
        raise ScenarioError(f"{scenario.where('cosimulation')}: stability check: {err}") from None


def _output_rows(times: np.ndarray, interval: float) -> np.ndarray:
    """Indices of the samples on the output grid (k * interval), or all of them."""
    m = interval / (times[1] - times[0]) if len(times) > 1 else 1.0
    if len(times) < 2 or abs(m - round(m)) > 1e-6 or round(m) < 1:
        return np.arange(len(times))
    rows = np.arange(0, len(times), int(round(m)))
    return rows


def recorded_columns(prepared, cosim, p, missing) -> "object":
    """The co-simulation's recorded outputs on the output grid, when the diagnostics cannot be
    evaluated (a plant FMU that does not output every state): judged on what is there."""
    from blindgrasp.solver import Result

    t = np.asarray(cosim.time)
    rows = _output_rows(t, prepared.problem.output_interval)
    cols = {"time": t[rows], **{n: np.asarray(v)[rows] for n, v in cosim.columns.items() if n != "time"}}
    result = Result(cols["time"], cols, cosim.status, cosim.message, dict(cosim.stats), np.asarray(p))
    result.info.update(prepared.run_info(p))
    result.info["states"] = [n for n in prepared.flat.x_names if n in cols]
    result.info["outputs"] = [n for n in cols if n != "time"]     # what is there: every table keeps it
    result.info["diagnostics"] = ("not evaluated: the co-simulation records no " + ", ".join(missing[:4])
                                  + (", ..." if len(missing) > 4 else "") + " (every plant state is needed)")
    return result


def monolithic_columns(prepared, cosim, p) -> "object":
    """The co-simulated states with every column `blindgrasp run` writes (see the module docstring)."""
    from blindgrasp.solver import Result
    from blindgrasp.solver.initialize import algebraic_states
    from blindgrasp.solver.prepared import add_balances

    flat, sim = prepared.flat, prepared.simulator
    missing = [n for n in flat.x_names if n not in cosim.columns]
    if missing:
        raise ScenarioError(f"the co-simulation records no {', '.join(missing[:3])}: the diagnostics need every "
                            "state of the plant (a {from: components} slave)")
    X = np.array([cosim[n] for n in flat.x_names])                 # nx x N, every communication point
    N = X.shape[1]
    Z = algebraic_states(flat, X, p)
    # the columns `blindgrasp run` writes (2-D or 3-D) and the integrands of its quadratures, from its simulator
    V = sim.outputs_at(X.T, Z.T, p) if N else np.zeros((len(sim.output_names), 0))
    Q = sim.integrands_at(X.T, Z.T, p) if N else np.zeros((len(sim.quad_names), 0))
    t = np.asarray(cosim.time)
    rows = _output_rows(t, prepared.problem.output_interval)
    cols = {"time": t[rows]}
    for k, n in enumerate(flat.x_names):
        cols[n] = X[k, rows]
    for k, n in enumerate(flat.z_names):
        cols[n] = Z[k, rows]
    for n, q in zip(sim.quad_names, Q):                 # trapezoidal sums over every step
        cols[n] = np.concatenate([[0.0], np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(t))])[rows] if N else q
    for n, v in zip(sim.output_names, V):
        cols[n] = v[rows]
    result = Result(cols["time"], cols, cosim.status, cosim.message, dict(cosim.stats), np.asarray(p))
    result.mismatches = flat.mismatches(p)
    add_balances(result)
    result.info.update(prepared.run_info(p))
    return result


def run(path, overrides, out, step=None, algorithm=None, coupling=None, fmi=None, compare=False,
        plots=False, progress=False, strict=False, columns=None, fmt=None, engine="idas"):
    """Co-simulate a scenario file and write its outputs (and with compare, compare.csv and
    compare.png); returns (summary, written, setup, comparison rows or None). A zero-order-hold
    step beyond the critical one (cosim.stability.check) is noted in the summary ("stability")
    and, with strict, refused before the run. engine "mujoco": the plant is MuJoCo's
    (cosim/mujoco_plant.py; its forces in the result: blindgrasp/mujoco_report.py), and compare also
    writes plants.png (IDAS plant against MuJoCo's)."""
    from blindgrasp.solver import prepare
    from blindgrasp.solver.initialize import consistent_state

    out = output_dir(out)
    t0 = _time.perf_counter()
    scenario = Scenario.load(path, overrides)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=1.0, delay=1.0, unit="s", leave=False, bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s")

        def progress(p):
            bar.total = p.t_end
            bar.update(p.t - bar.n)
    cs = setup(scenario, step, algorithm, coupling, fmi, progress=progress or None, engine=engine)
    prepared = prepare(scenario.problem())
    mono = prepared.simulate() if compare else None      # once: the comparison's and the stability check's
    report = stability(scenario, cs, mono)
    if report is not None and not report.stable and strict:
        raise ScenarioError(f"{scenario.source}: --strict: {report.message}")
    load_time = _time.perf_counter() - t0
    from blindgrasp.cosim import CosimError
    try:
        cosim = cs.master.run(prepared.problem.stop_time)
    except CosimError as err:
        raise ScenarioError(f"{scenario.where('cosimulation')}: {err}") from None
    finally:
        if bar is not None:
            bar.close()
        if cs.jacobian is not None:
            cs.jacobian.detach()
    p = consistent_state(prepared.flat, prepared.flat.p_vector(None), prepared.problem.initial)[2]
    missing = [n for n in prepared.flat.x_names if n not in cosim.columns]
    result = (recorded_columns(prepared, cosim, p, missing) if missing else monolithic_columns(prepared, cosim, p))
    if cs.engine == "mujoco" and not missing:
        from .mujoco_report import measured_forces
        measured_forces(prepared, cosim, result)
    result.events = list(cosim.events)       # contact mode switches located in the plant slave's steps
    result.stats.update(load_time=load_time, prepare_time=prepared.prepare_time,
                        solver={"kind": "co-simulation", "plant": cs.engine, "algorithm": cs.algorithm,
                                "coupling": cs.coupling,
                                "step": cs.step, "steps": cosim.stats.get("steps"), "fmi": cs.fmi or None,
                                "slave_time": cosim.stats.get("slave_time")})
    if report is not None:
        result.stats["stability"] = {"stable": report.stable, "critical_step": report.critical_step,
                                     "spectral_radius": report.spectral_radius, "message": report.message}
    result.info.update(title=figure_title(scenario) + f"\nco-simulation: h = {cs.step:g} s, {cs.algorithm}",
                       overrides=list(scenario.overrides))
    summary, written = write_outputs(prepared, scenario, result, out, plots and not missing, columns=columns, fmt=fmt)
    if missing:
        summary["diagnostics"] = result.info["diagnostics"]
    if report is not None:
        summary["stability"] = result.stats["stability"]
    if missing or report is not None:
        write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    rows = None
    if compare:
        rows, files = write_comparison(mono, result, out, result.info["title"], plots=True)
        if cs.engine == "mujoco":
            from .mujoco_report import plant_figure
            M = float(prepared.flat.p_values[prepared.flat.p_index(f"{prepared.roles.object}.M")])
            files.append(plant_figure(mono, result, out / "plants.png", figure_title(scenario), M))
        written[-1:-1] = files
        summary["files"] = [Path(p).name for p in written]
        summary["compare"] = {r["quantity"]: r["max_abs_error"] for r in rows}
        write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return summary, written, cs, rows


def _common_samples(mono_t, co_t):
    """(rows of mono, rows of co) at the times both have (within 1e-9 s); None if fewer than 3."""
    k = np.searchsorted(co_t, mono_t)
    k = np.clip(k, 0, max(len(co_t) - 1, 0))
    near = np.abs(co_t[k] - mono_t) <= 1e-9 if len(co_t) else np.zeros(len(mono_t), bool)
    return (np.flatnonzero(near), k[near]) if near.sum() >= 3 else None


def comparison(mono, co) -> list[dict]:
    """Per quantity: the largest |co-simulation - monolithic| at the times both runs sampled (the
    monolithic run linearly interpolated onto the co-simulation's samples if they share fewer than 3)."""
    common = _common_samples(np.asarray(mono.time), np.asarray(co.time))
    t = co.time if common is None else np.asarray(co.time)[common[1]]
    names = [n for n in COMPARED if n in co.columns and n in mono.columns]
    names += [n for n in mono.info.get("states", []) if n in co.columns]
    names += [n for n in co.columns if n.endswith((".f", ".lambda")) and n in mono.columns and n not in names]
    rows = []
    units = mono.info.get("units", {})
    for n in names:
        if common is None:
            ref, mine = np.interp(t, mono.time, mono[n]), np.asarray(co[n])
        else:
            ref, mine = np.asarray(mono[n])[common[0]], np.asarray(co[n])[common[1]]
        d = mine - ref
        k = int(np.argmax(np.abs(d))) if len(d) else 0
        rows.append({"quantity": n, "unit": units.get(n) or "", "max_abs_error": float(abs(d[k])) if len(d) else None,
                     "at": float(t[k]) if len(d) else None, "final_error": float(d[-1]) if len(d) else None,
                     "max_abs_monolithic": float(np.abs(ref).max()) if len(d) else None})
    return rows


def write_comparison(mono, co, out: Path, title: str, plots: bool = True):
    """compare.csv (one row per quantity) and compare.png (the differences of theta, f1, f2 in time)."""
    rows = comparison(mono, co)
    lines = ["quantity,unit,max_abs_error,at,final_error,max_abs_monolithic"]
    lines += [f"{r['quantity']},{r['unit']},{r['max_abs_error']!r},{r['at']!r},{r['final_error']!r},"
              f"{r['max_abs_monolithic']!r}" for r in rows]
    files = [write_text(out / "compare.csv", "\n".join(lines) + "\n")]
    if plots and len(co.time):
        shown = [n for n in ("theta", "f1", "f2") if n in co.columns and n in mono.columns] or \
            [r["quantity"] for r in rows[:3]]
        save(comparison_figure(mono, co, shown, title), out / "compare.png")
        files.append(out / "compare.png")
    return rows, files


def comparison_figure(mono, co, shown, title: str = ""):
    """co-simulation - monolithic of the quantities `shown` in time, one panel each (the first 0.2 s
    beside the horizon, blindgrasp/plots.py), the unit on each y axis; the title says both runs'
    judged outcomes (the co-simulation's first)."""
    fig = figure((10, 2.3 * len(shown) + 1.3))
    span, horizon = transient_span(co), horizon_of(co)
    for pair, n in zip(pairs(fig, len(shown), 1), shown):
        pair.plot(co.time, np.asarray(co[n]) - np.interp(co.time, mono.time, mono[n]), lw=1)
        unit = unit_of(mono, n) or unit_of(co, n)
        pair.caption(f"{n}: co-simulation − monolithic", f"Δ{n} [{unit_text(unit)}]" if unit else f"Δ{n}")
        pair.finish(span, horizon)
    head = f"monolithic run: {outcome_phrase(mono.summary())}" + (f"\n{title}" if title else "")
    return decorate(fig, co, head, None, len(shown))


def comparison_table(rows, limit: int = 8) -> str:
    """The first rows of the comparison as aligned text for the console."""
    lines = [f"  {'quantity':<14} {'max |cosim - mono|':>20} {'at [s]':>9} {'final':>12}"]
    for r in rows[:limit]:
        lines.append(f"  {r['quantity']:<14} {r['max_abs_error']:>16.3e} {r['unit']:<3} {r['at']:>9.4g} "
                     f"{r['final_error']:>12.3e}")
    return "\n".join(lines)
