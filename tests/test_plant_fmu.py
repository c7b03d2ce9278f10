"""The plant (fingers + tips + object) as an FMU: Model Exchange (the ODE form of the DAE) and
Co-Simulation (SDIRK2 in the generated C), FMI 2.0 and 3.0.

Physics asserted, not "it runs":
- the ODE form is the DAE: its x' equals the DAE's x' with the algebraic variables from LAPACK;
- alone, driven by the monolithic run's torques, the FMUs follow the monolithic trajectory (the
  open-loop plant is unstable, |Re lambda| up to ~90 1/s, so the horizon is short: 0.05 s);
- the CS FMU's own integrator converges at second order in its inner step, against IDAS given the
  very same held torques;
- closed with the controller FMU, in our master and in an fmpy FMU container, the loop matches the
  monolithic run within the zero-order-hold bound, and both importers give the same numbers.
"""
import subprocess
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import attrs
import casadi as ca
import fmpy
import fmpy.validation
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.container_fmu.config import Component, Configuration, Connection
from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable, Unknown

from blindgrasp.cosim import FmuSlave, GaussSeidel, PlantSlave, controller_connections
from blindgrasp.fmu import FmuExportError
from blindgrasp.fmu.controller import export_controller
from blindgrasp.fmu.plant import plant_ode
from blindgrasp.fmu.plant_export import export_plant
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver.initialize import consistent_state
from cli_inprocess import blindgrasp
from test_fmu_conformance import _exported        # nm -D: the library's exported symbols

T_LOOP, GRID = 0.5, 5e-4          # closed loop: the horizon of tests/test_cosim.py
T_ALONE, FINE = 0.05, 1e-5        # open loop: short (unstable plant), torques recorded finely
U = ["finger1.u[1]", "finger1.u[2]", "finger1.u[3]", "finger2.u[1]", "finger2.u[2]"]
TORQUE = ["finger1.torque.u[1]", "finger1.torque.u[2]", "finger1.torque.u[3]", "finger2.torque.u[1]",
          "finger2.torque.u[2]"]
COMPARED = ["finger1.q[1]", "finger1.q[2]", "finger1.q[3]", "finger2.q[1]", "finger2.q[2]", "object.theta"]


# The warnings the sources must compile cleanly with; the module's FMUs are built with them, so that
# test_sources_compile_strictly's exports find the same libraries in the compile cache.
STRICT = ("-O0", "-Wall", "-Wextra", "-Wpedantic", "-Werror")


def _load(scenario_dir, t_end, grid):
    return Scenario.load(scenario_dir / "paper_2d.yaml", [f"simulation.stop_time={t_end}",
                                                          f"simulation.output_interval={grid}", "solver.jit=false"])


@pytest.fixture(scope="module")
def problem(scenario_dir):
    return _load(scenario_dir, T_LOOP, GRID).problem()


@pytest.fixture(scope="module")
def monolithic(scenario_dir):
    r = prepare(_load(scenario_dir, T_LOOP, GRID)).simulate()
    assert r.ok, r.message
    return r


@pytest.fixture(scope="module")
def recorded(scenario_dir):
    """The monolithic run over the open-loop horizon, sampled finely (its torques drive the FMUs)."""
    r = prepare(_load(scenario_dir, T_ALONE, FINE)).simulate()
    assert r.ok, r.message
    return r


@pytest.fixture(scope="module")
def fmus(problem, tmp_path_factory):
    """plant FMUs by (version, kind) and controller FMUs by version, built once."""
    d = tmp_path_factory.mktemp("plant_fmus")
    out = {(v, k): export_plant(problem, d / f"plant{v}{k}.fmu", v, k, cflags=STRICT) for v in (2, 3) for k in ("me", "cs")}
    out.update({v: export_controller(problem, d / f"controller{v}.fmu", v) for v in (2, 3)})
    return out


def torque_table(r, shift=0.0):
    """The recorded torques as an fmpy input table; `shift` > 0 samples u(t + shift) at t."""
    a = np.zeros(len(r.time), np.dtype([("time", float)] + [(n, float) for n in U]))
    a["time"] = r.time - shift
    for n, c in zip(U, TORQUE):
        a[n] = r[c]
    return a


def max_error(result, reference, grid):
    """max |result - reference| over COMPARED at the result's sample times (on the reference's grid,
    or event instants between: the reference interpolated there, at most (grid/2)^2 x' / 2 off)."""
    t = result["time"]
    on_grid = np.abs(t / grid - np.round(t / grid)) < 1e-6
    return max(np.max(np.abs(result[n][on_grid] - np.interp(t[on_grid], reference.time, reference[n])))
               for n in COMPARED)


# ------------------------------------------------------------------------------ the ODE form


def test_ode_form_is_the_dae(problem, monolithic):
    """x' = F(x, u, p) of the FMU equals the DAE's f(x, z, p) with 0 = g(x, z, p) solved by LAPACK's
    pivoted LU, along the monolithic trajectory and at perturbed states."""
    m = plant_ode(problem)
    flat = m.flat
    p_in = [flat.p_index(f"{n.split('.')[0]}_torque.u[{n.split('[')[1]}") for n in U]
    p_rest = [k for k in range(len(flat.p_names)) if k not in p_in]
    A = ca.Function("A", [flat.x, flat.p], [ca.jacobian(flat.alg, flat.z),
                                            ca.substitute(flat.alg, flat.z, ca.DM.zeros(flat.z.numel()))])
    cont = [flat.x_names.index(v.name) for v in m.states]     # the discrete states d (held: rolling tips)
    disc = [flat.x_names.index(v.name) for v in m.discretes]
    assert len(cont) == 16 and sorted(cont + disc) == list(range(flat.x.numel()))
    rng = np.random.default_rng(7)
    worst = 0.0
    for k in range(0, len(monolithic.time), 50):
        x = np.array([monolithic[n][k] for n in flat.x_names])
        assert not any(x[j] for j in range(len(x)) if j not in cont)
        for xs in (x, x + 0.02 * rng.standard_normal(x.size) * np.isin(np.arange(x.size), cont)):
            u = np.array([monolithic[c][k] for c in TORQUE])
            p = np.zeros(len(flat.p_names))
            p[p_in], p[p_rest] = u, m.p0
            a, b = (np.array(v) for v in A(xs, p))
            z = np.linalg.solve(a, -b.ravel())
            f = np.array(flat.consistency(xs, z, p)[2]).ravel()
            f = f[cont]
            F = np.array(m.rhs(xs[cont], u, m.p0, xs[disc])).ravel()
            worst = max(worst, np.max(np.abs(F - f)) / np.max(np.abs(f)))
    assert worst < 1.5e-9, worst        # measured 3.5e-10 (cond(dg/dz) ~ 4e5; 7e-9 unequilibrated)


def test_start_values_are_the_consistent_state(problem, fmus):
    m = plant_ode(problem)
    x0, _, _ = consistent_state(m.flat, np.array(m.flat.p_values), problem.initial)
    for key in [(2, "me"), (3, "cs")]:
        md = read_model_description(str(fmus[key]))
        start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
        assert [start[v.name] for v in m.states] == [x0[m.flat.x_names.index(v.name)] for v in m.states]
        assert start["finger1.u[1]"] == 0.0 and start["tip1.k"] == 3.0e5


# ----------------------------------------------------------------------------- conformance


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["me", "cs"])
def test_passes_fmpy_validation(fmus, version, kind):
    path = fmus[(version, kind)]
    assert fmpy.validation.validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert (md.modelExchange is not None, md.coSimulation is not None) == (kind == "me", kind == "cs")
    v = {x.name: x for x in md.modelVariables}
    assert len(md.derivatives) == 16
    for n in COMPARED + ["finger1.qd[3]", "object.x[1]", "tip1.f", "tip2.lambda", "tip1.dx"]:
        assert v[n].causality == "output", n
    assert v["object.w"].causality == "local" and v["finger1.u[2]"].causality == "input"
    # a discrete state, held at its start (rolling tips: the plant of the modes of t = 0)
    assert (v["tip1.separated"].causality, v["tip1.separated"].variability) == ("local", "discrete")
    assert v["tip1.k"].causality == "parameter" and v["tip1.k"].variability == "tunable"
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    # the controller's inputs (joint angles/velocities) do not depend directly on the torques: no
    # algebraic loop with the (feedthrough) controller; the rolling force does (through z)
    assert not any(d in U for n in COMPARED for d in deps[n])
    assert set(U) <= set(deps["tip1.lambda"]) and not set(U) & set(deps["tip1.f"])
    if kind == "me":
        n_ind = len(md.eventIndicators) if version == 3 else md.numberOfEventIndicators
        assert n_ind == 2
        if version == 3:
            assert [e.variable.name for e in md.eventIndicators] == ["tip1.contact_indicator",
                                                                     "tip2.contact_indicator"]
    else:
        assert v["inner_step"].variability == "fixed" and float(v["inner_step"].start) == 1e-4
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    assert f"sources/fmi{version}_plant.c" in names and "sources/BlindGraspPlant_ode.inc" in names
    # the FMI entry points the plant shares with the controller FMU ship with it
    assert {f"sources/fmi{version}_host.inc", f"sources/fmi{version}_common.inc",
            "sources/fmi_common.inc", "sources/fmi_access.inc"} <= set(names)


def test_sources_compile_strictly(problem, tmp_path):
    """-Wall -Wextra -Werror, as the controller's sources (ME: no Jacobian in the code)."""
    for v in (2, 3):
        export_plant(problem, tmp_path / f"p{v}.fmu", v, "me", cflags=STRICT)


def _binary(fmu, tmp_path) -> Path:
    root = tmp_path / fmu.stem
    with zipfile.ZipFile(fmu) as z:
        z.extractall(root)
    return next((root / "binaries").rglob("*.so"))


def test_fmus_of_one_model_compile_its_ode_once(scenario_dir, tmp_path, monkeypatch):
    """FMI 2 and 3 exports of one plant, with other start values and another experiment, compile its
    generated ODE (nearly all of the code) once, into the compile cache (fmu/codegen.py
    compile_shared); without a cache it is one translation unit, as the sources say. Every binary
    exports the same FMI functions, and both builds compute the same numbers."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("BLINDGRASP_CACHE_DIR", str(cache))
    a = _load(scenario_dir, T_LOOP, GRID).problem()
    b = Scenario.load(scenario_dir / "paper_2d.yaml", ["simulation.stop_time=2", "components.tip1.k=2e5"]).problem()
    built = [export_plant(pr, tmp_path / f"p{v}{n}.fmu", v, "me", cflags=STRICT)
             for v in (2, 3) for n, pr in (("a", a), ("b", b))]
    assert len(list(cache.glob("fmu-*.o"))) == 1 and len(list(cache.glob("fmu-*.so"))) == 4
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("BLINDGRASP_CACHE_DIR", str(blocker / "cache"))     # no cache: one unit
    alone = export_plant(a, tmp_path / "alone2.fmu", 2, "me", cflags=STRICT)
    assert _exported(_binary(alone, tmp_path)) == _exported(_binary(built[0], tmp_path))
    assert _exported(_binary(built[2], tmp_path)) == _exported(_binary(built[3], tmp_path))
    runs = [fmpy.simulate_fmu(str(f), stop_time=2e-3, output_interval=1e-4, output=COMPARED, validate=False)
            for f in (alone, built[0])]
    assert len(runs[0]) == len(runs[1]) >= 21 and all(np.array_equal(runs[0][n], runs[1][n]) for n in COMPARED)


@pytest.mark.parametrize("version", [2, 3])
def test_plain_rebuild_of_sources_exports_only_fmi_functions(fmus, tmp_path, version):
    """cc -shared -fPIC sources/*.c, as another tool would: one translation unit, only fmi* symbols,
    the same set as our binary (every function of the standard's header)."""
    root = tmp_path / "x"
    with zipfile.ZipFile(fmus[(version, "me")]) as z:
        z.extractall(root)
    src = root / "sources"
    assert [f.name for f in src.glob("*.c")] == [f"fmi{version}_plant.c"]
    so = tmp_path / "plain.so"
    cmd = ["cc", "-std=c99", "-shared", "-fPIC", "-O0", f"-I{src}", "-o", str(so), str(src / f"fmi{version}_plant.c"),
           "-lm"]
    assert subprocess.run(cmd, capture_output=True, text=True).returncode == 0

    names = _exported(so)
    assert names and all(n.startswith(f"fmi{version}") for n in names), sorted(names)
    ours = next((root / "binaries").rglob("*.so"))
    assert names == _exported(ours)
    assert {f"fmi{version}GetContinuousStates", f"fmi{version}GetEventIndicators", f"fmi{version}DoStep"} <= names


@pytest.mark.parametrize("kind", ["me", "cs"])
def test_fmi2_plant_refuses_the_interface_it_was_not_built_for(fmus, tmp_path, kind):
    """fmi2Instantiate as the other interface, or with a wrong GUID: NULL, and the importer's logger says why."""
    import ctypes

    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)

    from blindgrasp.fmu.export import binary_dir

    path = fmus[(2, kind)]
    md = read_model_description(str(path))
    name = (md.modelExchange or md.coSimulation).modelIdentifier
    unzipdir = Path(fmpy.extract(str(path), str(tmp_path / "x")))
    dll = ctypes.CDLL(str(unzipdir / "binaries" / binary_dir(2) / f"{name}.so"))
    dll.fmi2Instantiate.restype = ctypes.c_void_p
    dll.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_void_p,
                                    ctypes.c_int, ctypes.c_int]
    dll.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    messages: list[str] = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: messages.append(msg.decode()))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    built, other = (0, 1) if kind == "me" else (1, 0)  # fmi2ModelExchange, fmi2CoSimulation
    guid = md.guid.encode()
    assert dll.fmi2Instantiate(b"p", other, guid, b"", ctypes.byref(cb), 0, 0) is None
    interface = "Model Exchange" if kind == "me" else "Co-Simulation"
    assert messages == [f"fmi2Instantiate: this {name} FMU was built for {interface} only"]
    assert dll.fmi2Instantiate(b"p", built, b"{wrong}", b"", ctypes.byref(cb), 0, 0) is None
    assert messages[-1].startswith("fmi2Instantiate: GUID does not match")
    c = dll.fmi2Instantiate(b"p", built, guid, b"", ctypes.byref(cb), 0, 0)
    assert c is not None and len(messages) == 2
    dll.fmi2FreeInstance(c)


def test_bad_export_arguments(problem, tmp_path):
    with pytest.raises(FmuExportError, match="kind must be 'me'"):
        export_plant(problem, tmp_path / "x.fmu", 2, "both")
    with pytest.raises(FmuExportError, match="inner_step must be a finite number > 0"):
        export_plant(problem, tmp_path / "x.fmu", 2, "cs", inner_step=0.0)
    with pytest.raises(FmuExportError, match="fmi_version must be 2 or 3"):
        export_plant(problem, tmp_path / "x.fmu", 1)
    assert not (tmp_path / "x.fmu").exists()


def test_cs_fmu_refuses_bad_steps_and_settings(fmus):
    # every slave terminated here: one left to the garbage collector may outlive fmpy's callbacks
    s = FmuSlave(fmus[(2, "cs")], "plant")
    try:
        s.setup(0.0)
        s.exit_initialization()
        with pytest.raises(Exception, match="plant"):
            s.do_step(0.0, -1e-3)
        s.do_step(0.0, 1e-4)       # the refused call left the instance usable
        assert np.isfinite(s.get(["finger1.q[1]"])[0])
    finally:
        s.terminate()
    bad = FmuSlave(fmus[(2, "cs")], "plant", parameters={"inner_step": -1.0})
    try:
        with pytest.raises(Exception, match="inner_step|value"):
            bad.setup(0.0)
    finally:
        bad.terminate()


# --------------------------------------------------------------- alone, with recorded torques


@pytest.mark.parametrize("version", [2, 3])
def test_me_alone_follows_the_monolithic_run(fmus, recorded, version):
    """Through fmpy's CVode (rtol 1e-8). fmpy holds inputs over each of its steps, so the table is
    sampled at mid-step (shift FINE/2) and fmpy steps at FINE. Measured 1.0e-4 rad at 0.05 s: the
    torque sampling, amplified by the open-loop instability, not the FMU (see the test above)."""
    res = fmpy.simulate_fmu(str(fmus[(version, "me")]), fmi_type="ModelExchange", stop_time=T_ALONE,
                            output_interval=FINE, relative_tolerance=1e-8, input=torque_table(recorded, FINE / 2),
                            output=COMPARED + ["tip1.f"], validate=False)    # (test_passes_fmpy_validation)
    assert res["time"][-1] == pytest.approx(T_ALONE)
    assert max_error(res, recorded, FINE) < 4e-4
    assert np.all(res["tip1.f"][100:] > 0)          # in contact throughout, as in the monolithic run


@pytest.mark.parametrize("version", [2, 3])
def test_cs_alone_follows_the_monolithic_run(fmus, recorded, version):
    """fmpy's CS loop holds each input over the communication step h: sampled at mid-step, the
    error is second order in h (measured 8.9e-4 at h = 2.5e-4, 1.5e-4 at 1e-4 rad)."""
    errs = []
    for h in (2.5e-4, 1e-4):
        res = fmpy.simulate_fmu(str(fmus[(version, "cs")]), stop_time=T_ALONE, output_interval=h,
                                input=torque_table(recorded, h / 2), output=COMPARED, validate=False)
        errs.append(max_error(res, recorded, FINE))
    assert errs[1] < 4e-4, errs
    assert errs[0] / errs[1] > 0.6 * (2.5 ** 2), errs       # second order: 6.25 per factor 2.5


def test_cs_inner_integrator_converges_at_second_order(fmus, problem, recorded):
    """Against IDAS (the PlantSlave, reltol 1e-10) given the very same held torques, the CS FMU's
    error is its integrator's: SDIRK2, order 2 in the inner step (measured 2.5e-5, 6.2e-6, 1.6e-6
    rad for inner steps 2e-4, 1e-4, 5e-5 at h = 2e-4)."""
    h, n = 2e-4, int(round(T_ALONE / 2e-4))

    def drive(slave):
        slave.setup(0.0)
        slave.exit_initialization()
        out = [slave.get(COMPARED)]
        for k in range(n):
            t = k * h
            slave.set({u: float(np.interp(t + h / 2, recorded.time, recorded[c])) for u, c in zip(U, TORQUE)})
            slave.do_step(t, h)
            out.append(np.array(slave.get(COMPARED)))
        slave.terminate()
        return np.array(out)

    reference = drive(PlantSlave(problem))
    errs = [np.max(np.abs(drive(FmuSlave(fmus[(3, "cs")], "plant", parameters={"inner_step": inner})) - reference))
            for inner in (2e-4, 1e-4, 5e-5)]
    assert errs[2] < 5e-6, errs
    for coarse, fine in zip(errs, errs[1:]):
        assert 3.2 < coarse / fine < 5.0, errs


# --------------------------------------------------------- closed with the controller FMU


@pytest.fixture(scope="module")
def connections(problem):
    return controller_connections(problem.build())


@pytest.fixture(scope="module")
def loops(fmus, connections):
    """Gauss-Seidel (plant, then controller) in our master, by (version, h), each run once."""
    cache = {}

    def run(version, h):
        if (version, h) not in cache:
            slaves = [FmuSlave(fmus[(version, "cs")], "plant"), FmuSlave(fmus[version], "controller")]
            cache[(version, h)] = GaussSeidel(slaves, connections, h).run(T_LOOP)
        return cache[(version, h)]
    return run


@pytest.mark.parametrize("version", [2, 3])
def test_closed_loop_in_our_master(loops, monolithic, version):
    """The zero-order hold's first-order error, as with the IDAS plant slave (tests/test_cosim.py):
    measured 1.7e-3 at h = 5e-4 and 7.9e-4 rad at h = 2.5e-4."""
    errs = []
    for h in (5e-4, 2.5e-4):
        r = loops(version, h)
        assert r.ok, r.message
        assert r.time[-1] == pytest.approx(T_LOOP) and len(r.time) == round(T_LOOP / h) + 1
        stride = int(round(GRID / h))
        errs.append(max(np.max(np.abs(r[n][::stride] - monolithic[n])) for n in COMPARED))
    assert 1.6 < errs[0] / errs[1] < 3.0, errs
    assert errs[1] < 1.2e-3, errs


def test_fmi3_loop_equals_fmi2_loop(loops):
    r2, r3 = loops(2, 2.5e-4), loops(3, 2.5e-4)
    assert max(np.max(np.abs(r2[n] - r3[n])) for n in COMPARED) < 1e-12


def me_plant_loop(plant: Path, controller: Path, connections, h: float, t_end: float) -> dict:
    """The ME plant FMU closed with the controller FMU, Gauss-Seidel as our master does it (the
    torques u_k = law(y_k) held over [t_k, t_k + h]), the plant integrated by scipy's DOP853
    (rtol 1e-10) through fmpy's FMI 2 Model Exchange API: a loop independent of cosim's slaves."""
    from ctypes import POINTER, c_double

    from fmpy import extract
    from fmpy.fmi2 import FMU2Model
    from scipy.integrate import solve_ivp

    md = read_model_description(str(plant))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(str(plant)),
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="plant")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    nx = md.numberOfContinuousStates
    x, dx = np.zeros(nx), np.zeros(nx)
    px, pdx = x.ctypes.data_as(POINTER(c_double)), dx.ctypes.data_as(POINTER(c_double))
    fmu.getContinuousStates(px, nx)
    ctrl = FmuSlave(controller, "controller")
    ctrl.setup(0.0)
    to_ctrl = [(a.split(".", 1)[1], b.split(".", 1)[1]) for a, b in connections if a.startswith("plant.")]
    to_plant = [(a.split(".", 1)[1], b.split(".", 1)[1]) for a, b in connections if a.startswith("controller.")]

    def f(t, xs):
        x[:] = xs
        fmu.setTime(t)
        fmu.setContinuousStates(px, nx)
        fmu.getDerivatives(pdx, nx)
        return dx.copy()

    out = {n: [] for n in COMPARED}
    n_steps = int(round(t_end / h))
    for k in range(n_steps + 1):
        t = k * h
        y = dict(zip([a for a, _ in to_ctrl], fmu.getReal([vr[a] for a, _ in to_ctrl])))
        for n in COMPARED:
            out[n].append(y[n] if n in y else fmu.getReal([vr[n]])[0])
        if k == n_steps:
            break
        ctrl.set({b: y[a] for a, b in to_ctrl})
        if k == 0:
            ctrl.exit_initialization()
        u = ctrl.get([a for a, _ in to_plant])
        fmu.setReal([vr[b] for _, b in to_plant], list(u))
        sol = solve_ivp(f, (t, t + h), x.copy(), method="DOP853", rtol=1e-10, atol=1e-12)
        assert sol.success, sol.message
        x[:] = sol.y[:, -1]
        fmu.setTime(t + h)
        fmu.setContinuousStates(px, nx)
        ctrl.do_step(t, h)
    fmu.terminate()
    fmu.freeInstance()
    ctrl.terminate()
    return {n: np.array(v) for n, v in out.items()}


def test_me_plant_closed_loop(fmus, connections, loops, monolithic):
    """ME plant + controller FMU: the CS plant's loop to its inner-step error (measured 9.6e-7 rad),
    so the monolithic run to the same zero-order-hold bound (1.7e-3 rad at h = 5e-4); our master's
    ME slave: test_me_plant_in_our_master."""
    h = 5e-4
    me = me_plant_loop(fmus[(2, "me")], fmus[2], connections, h, T_LOOP)
    cs = loops(2, h)
    assert max(np.max(np.abs(me[n] - cs[n])) for n in COMPARED) < 2e-5
    assert max(np.max(np.abs(me[n] - monolithic[n])) for n in COMPARED) < 2.5e-3


def grasp_container(plant: Path, controller: Path, connections, h: float, path: Path) -> Path:
    """plant + controller as one FMI 3 container FMU, built by fmpy (fmpy.container_fmu)."""
    comps, var = {}, {}
    for name, p in (("plant", plant), ("controller", controller)):
        md = read_model_description(str(p))
        comps[name] = Component(name=name, filename=Path(p), modelDescription=md)
        var[name] = {v.name: v for v in md.modelVariables}

    def float64(v):      # the container runner knows FMI 3 type names only
        return attrs.evolve(v, type="Float64") if v.type == "Real" else v

    links = []
    for a, b in connections:
        (sa, va), (sb, vb) = a.split(".", 1), b.split(".", 1)
        links.append(Connection(comps[sa], [float64(var[sa][va])], comps[sb], [float64(var[sb][vb])]))
    outs = {ModelVariable(type="Float64", variability="continuous", causality="output", initial="calculated",
                          name=n): [(comps["plant"], var["plant"][n])] for n in COMPARED}
    md = ModelDescription(fmiVersion="3.0", modelName="GraspLoop", instantiationToken="",
                          defaultExperiment=DefaultExperiment(startTime="0", stopTime=str(T_LOOP), stepSize=str(h)),
                          coSimulation=CoSimulation(fixedInternalStepSize=h),
                          modelVariables=[ModelVariable(type="Float64", variability="continuous",
                                                        causality="independent", name="time"), *outs])
    md.outputs = [Unknown(variable=v) for v in outs]
    md.initialUnknowns = [Unknown(variable=v) for v in outs]
    with tempfile.TemporaryDirectory() as tmp:
        create_container_fmu(Configuration(parallelDoStep=False, modelDescription=md,
                                           components=[comps["plant"], comps["controller"]], connections=links,
                                           variableMappings=outs), Path(tmp), path)
    return path


@pytest.mark.parametrize("version", [2, 3])
def test_closed_loop_in_an_fmpy_container(fmus, connections, loops, monolithic, tmp_path, version):
    """An independent importer: fmpy's container FMU, simulated by fmpy, gives our master's
    Gauss-Seidel trajectory (to roundoff) and so the same 7.9e-4 rad from the monolithic run."""
    h = 2.5e-4
    c = grasp_container(fmus[(version, "cs")], fmus[version], connections, h, tmp_path / "loop.fmu")
    assert fmpy.validation.validate_fmu(str(c)) == []
    res = fmpy.simulate_fmu(str(c), stop_time=T_LOOP, output_interval=GRID, output=COMPARED, validate=False)
    assert res["time"][-1] == pytest.approx(T_LOOP)
    assert max_error(res, monolithic, GRID) < 1.2e-3
    ours = loops(version, h)
    assert max(np.max(np.abs(res[n] - ours[n][::2])) for n in COMPARED) < 1e-9


# ------------------------------------------------------------------------------------ CLI


def test_cli_export_plant(scenario_dir, tmp_path):
    out = tmp_path / "plant.fmu"
    p = blindgrasp("export-plant", scenario_dir / "paper_2d.yaml", "-o", out, "--fmi", "3", "--kind", "me")
    assert p.returncode == 0, p.stderr
    assert f"wrote {out}" in p.stdout
    md = read_model_description(str(out))
    assert md.fmiVersion == "3.0" and md.modelExchange is not None and md.coSimulation is None
    pr = Scenario.load(scenario_dir / "paper_2d.yaml").problem()
    exp = ET.fromstring(zipfile.ZipFile(out).read("modelDescription.xml")).find("DefaultExperiment")
    assert (float(exp.get("stopTime")), float(exp.get("stepSize"))) == (pr.stop_time, pr.output_interval)
    bad = blindgrasp("export-plant", scenario_dir / "paper_2d.yaml", "-o", tmp_path / "x.fmu", "--inner-step", "-1")
    assert bad.returncode == 2 and "inner_step must be a finite number > 0" in bad.stderr
    assert not (tmp_path / "x.fmu").exists()


@pytest.mark.parametrize("version", [2, 3])
def test_me_plant_in_our_master(fmus, connections, loops, monolithic, version):
    """The ME plant FMU through our master's ME slave (CVode around the FMU, cosim/me_slave.py),
    closed with the controller FMU: the CS plant's loop to the inner-step error, hence the
    monolithic run to the zero-order-hold bound."""
    from blindgrasp.cosim import MeSlave

    h = 5e-4
    plant = MeSlave(fmus[(version, "me")], "plant")
    ctrl = FmuSlave(fmus[version], "controller")
    r = GaussSeidel([plant, ctrl], connections, h).run(T_LOOP)
    assert r.ok, r.message
    cs = loops(version, h)
    assert max(np.max(np.abs(r[n] - cs[n])) for n in COMPARED) < 2e-5
    stride = int(round(GRID / h))
    assert max(np.max(np.abs(r[n][::stride] - monolithic[n])) for n in COMPARED) < 2.5e-3
