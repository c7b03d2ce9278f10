"""blindgrasp.fmu: a CasADi law exported as FMI 2.0 / 3.0 Co-Simulation FMU."""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import subprocess
import zipfile
from dataclasses import replace
from ctypes import POINTER, byref, c_bool, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2CallbackFunctions
from fmpy.validation import validate_fmu

from blindgrasp.fmu import FmuExportError, FmuSpec, FmuVariable, binary_dir, export_feedthrough, export_function
from blindgrasp.fmu import codegen
from fmi_instance import FmiInstance

VERSIONS = [2, 3]
VR_Y, VR_U, VR_P, VR_C = 1, 1001, 2001, 3001


def toy_function() -> ca.Function:
    y, p, c = ca.SX.sym("y", 3), ca.SX.sym("p", 2), ca.SX.sym("c", 1)
    u = ca.vertcat(p[0] * ca.sin(y[0]) + c[0] * y[1], y[0] * y[1] - p[1])
    return ca.Function("toy", [y, p, c], [u], ["y", "p", "c"], ["u"])


def toy_spec(name: str = "ToyLaw") -> FmuSpec:
    return FmuSpec(
        model_name=name,
        description="toy law for the exporter tests",
        inputs=[
            FmuVariable("finger1.q[1]", "joint angle 1", "rad"),
            FmuVariable("finger1.q[2]", "joint angle 2", "rad", 0.5),
            FmuVariable("finger1.f", "unused force", "N"),
        ],
        outputs=[FmuVariable("tau[1]", "torque 1", "N.m"), FmuVariable("tau[2]", "torque 2", "N.m")],
        parameters=[FmuVariable("k", "gain", "N.m", 2.0), FmuVariable("offset", "offset", "N.m", 0.1)],
        captured=[(FmuVariable("q2_0", "q[2] at end of initialisation", "rad"), 1)],
        default_experiment=(0.0, 1.0, 0.01),
    )


@pytest.fixture(scope="module", params=VERSIONS, ids=lambda v: f"fmi{v}")
def built(request, tmp_path_factory):
    """(version, fmu path, extracted dir) of the toy FMU."""
    v = request.param
    tmp = tmp_path_factory.mktemp(f"toy{v}")
    path = export_function(toy_function(), toy_spec(), tmp / "ToyLaw.fmu", v)
    return v, path, Path(extract(str(path), str(tmp / "x")))


@pytest.fixture
def slave(built):
    v, path, unzipdir = built
    s = FmiInstance(v, path, unzipdir)
    yield s
    s.close()


def reference(y, p, c):
    return np.array(toy_function()(y, p, c)).ravel()


# ---------------------------------------------------------------- description


def test_validates_without_problems(built):
    _, path, _ = built
    assert validate_fmu(str(path)) == []


def test_model_description_content(built):
    v, path, _ = built
    md = read_model_description(str(path))
    assert md.fmiVersion == f"{v}.0" and md.coSimulation.modelIdentifier == "ToyLaw"
    assert md.modelExchange is None and md.coSimulation.canHandleVariableCommunicationStepSize
    vrs = {mv.name: (mv.valueReference, mv.causality, mv.variability) for mv in md.modelVariables}
    assert vrs["finger1.q[1]"] == (1, "input", "continuous")
    assert vrs["tau[2]"] == (1002, "output", "continuous")
    assert vrs["offset"] == (2002, "parameter", "tunable")
    assert vrs["q2_0"] == (3001, "local", "fixed")
    assert ("time" in vrs) == (v == 3) and (v == 2 or vrs["time"] == (0, "independent", "continuous"))
    units = {u.name for u in md.unitDefinitions}
    assert {"rad", "N", "N.m"} <= units
    assert all(mv.description for mv in md.modelVariables)
    # exact structure: tau[1] = k sin(q1) + c q2, tau[2] = q1 q2 - offset; q2_0 follows q2 during init
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps == {"tau[1]": ["finger1.q[1]", "finger1.q[2]"], "tau[2]": ["finger1.q[1]", "finger1.q[2]"]}
    init = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.initialUnknowns}
    assert init == {"tau[1]": ["finger1.q[1]", "finger1.q[2]", "k"],
                    "tau[2]": ["finger1.q[1]", "finger1.q[2]", "offset"]}
    ex = md.defaultExperiment
    assert (float(ex.startTime), float(ex.stopTime), float(ex.stepSize)) == (0.0, 1.0, 0.01)


def test_archive_layout(built):
    v, path, _ = built
    names = set(zipfile.ZipFile(path).namelist())
    wrapper = f"sources/fmi{v}_cs.c"
    expected = {"modelDescription.xml", wrapper, "sources/ToyLaw_law.inc", "sources/model_core.inc",
                "sources/model_config.h", f"sources/fmi{v}_host.inc", f"sources/fmi{v}_common.inc", "sources/fmi_common.inc",
                "sources/fmi_access.inc",
                "documentation/index.html",
                f"binaries/{binary_dir(v)}/ToyLaw.so", f"sources/fmi{v}Functions.h"}
    assert expected <= names
    # one translation unit: whoever compiles sources/*.c compiles the wrapper alone
    assert [n for n in names if n.endswith(".c")] == [wrapper]
    assert ("sources/buildDescription.xml" in names) == (v == 3)


def test_export_is_deterministic(built, tmp_path):
    v, path, _ = built
    again = export_function(toy_function(), toy_spec(), tmp_path / "again.fmu", v)
    xml = lambda p: zipfile.ZipFile(p).read("modelDescription.xml")  # noqa: E731
    assert xml(again) == xml(path)
    changed = toy_spec("ToyLaw2")
    other = export_function(toy_function(), changed, tmp_path / "other.fmu", v, compile=False)
    token = lambda p: read_model_description(str(p)).guid  # noqa: E731
    assert token(other) != token(path)


def test_shared_library_is_self_contained(built):
    v, _, unzipdir = built
    so = unzipdir / "binaries" / binary_dir(v) / "ToyLaw.so"
    assert shutil.which("readelf"), "binutils' readelf is needed to inspect the binary"
    dyn = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    needed = set(re.findall(r"\(NEEDED\).*\[(.+?)\]", dyn))
    assert needed <= {"libc.so.6", "libm.so.6"}, needed
    syms = subprocess.run(["readelf", "--dyn-syms", "-W", str(so)], capture_output=True, text=True, check=True).stdout
    exported = {ln.split()[-1] for ln in syms.splitlines()
                if " GLOBAL " in ln and " DEFAULT " in ln and " UND " not in ln}
    assert exported and all(s.startswith(f"fmi{v}") for s in exported), exported - {s for s in exported
                                                                                   if s.startswith("fmi")}


def test_every_standard_function_is_exported(built):
    v, _, unzipdir = built
    header = (codegen.fmi_headers_dir() / f"fmi{v}Functions.h").read_text()
    declared = set(re.findall(rf"FMI{v}_Export\s+fmi{v}\w+TYPE\s+(fmi{v}\w+);", header))
    if v == 2:  # fmi2Functions.h declares ME and CS functions; a CS-only FMU exports the CS set
        declared -= {"fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
                     "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates",
                     "fmi2GetDerivatives", "fmi2GetEventIndicators", "fmi2GetContinuousStates",
                     "fmi2GetNominalsOfContinuousStates"}
    assert len(declared) > 30
    dll = ctypes.CDLL(str(unzipdir / "binaries" / binary_dir(v) / "ToyLaw.so"))
    missing = [f for f in sorted(declared) if not hasattr(dll, f)]
    assert not missing


# ---------------------------------------------------------------- numerics


def test_outputs_match_casadi(slave):
    rng = np.random.default_rng(1)
    y0 = rng.uniform(-2, 2, 3)
    p = np.array([2.0, 0.1])  # start values
    slave.init()
    slave.set([1, 2, 3], list(y0))
    assert slave.get([VR_C]) == [y0[1]]  # follows q[2] until initialisation ends
    slave.fmu.exitInitializationMode()
    c = np.array([y0[1]])
    t, h = 0.0, 0.01
    for k in range(200):
        if k % 50 == 25:  # tunable parameters, changed between steps
            p = rng.uniform(-3, 3, 2)
            slave.set([VR_P, VR_P + 1], list(p))
        y = rng.uniform(-2, 2, 3) * 10.0 ** rng.integers(-3, 4)
        slave.set([1, 2, 3], list(y))
        got_before_step = slave.get([VR_U, VR_U + 1])  # direct feedthrough: valid right after set
        slave.step(t, h)
        t += h
        got = slave.get([VR_U, VR_U + 1])
        want = reference(y, p, c)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(got_before_step, want, rtol=1e-12, atol=1e-13)
        assert slave.get([VR_C]) == [y0[1]]  # captured value frozen at exit of initialisation
    assert slave.get([VR_P, VR_P + 1]) == list(p)


def test_captured_value_is_taken_at_exit_of_initialisation(slave):
    slave.init()
    slave.set([2], [0.25])
    assert slave.get([VR_C]) == [0.25]
    slave.set([2], [0.75])  # last value before exit counts
    slave.fmu.exitInitializationMode()
    slave.set([2], [-4.0])
    slave.step(0.0, 0.1)
    assert slave.get([VR_C]) == [0.75]
    y = [0.0, -4.0, 0.0]
    np.testing.assert_allclose(slave.get([VR_U, VR_U + 1]), reference(y, [2.0, 0.1], [0.75]), rtol=1e-12)


def test_start_values_and_reset(slave):
    slave.init()
    assert slave.get([1, 2, 3, VR_P, VR_P + 1, VR_C]) == [0.0, 0.5, 0.0, 2.0, 0.1, 0.5]
    slave.set([VR_P], [7.0])
    slave.fmu.exitInitializationMode()
    slave.step(0.0, 0.1)
    slave.fmu.reset()
    slave.init()
    assert slave.get([VR_P, 2]) == [2.0, 0.5]


def test_parameters_settable_before_initialisation(slave):
    slave.set([VR_P], [5.0])
    slave.set([1], [math.pi / 2])
    slave.init()
    slave.fmu.exitInitializationMode()
    np.testing.assert_allclose(slave.get([VR_U]), [5.0 + 0.5 * 0.5], rtol=1e-12)


def test_instances_are_independent(built):
    v, path, unzipdir = built
    a, b = FmiInstance(v, path, unzipdir, "a"), FmiInstance(v, path, unzipdir, "b")
    try:
        for s, k in ((a, 1.0), (b, -3.0)):
            s.set([VR_P], [k])
            s.init()
            s.set([1, 2], [0.4, 0.2])
            s.fmu.exitInitializationMode()
        assert a.get([VR_U]) != b.get([VR_U])
        np.testing.assert_allclose(b.get([VR_U]), reference([0.4, 0.2, 0], [-3.0, 0.1], [0.2])[:1], rtol=1e-12)
    finally:
        a.close()
        b.close()


def test_two_different_fmus_in_one_process(built, tmp_path):
    v, path, unzipdir = built
    ft = export_feedthrough(tmp_path / "ft.fmu", 4, v)
    ft_dir = Path(extract(str(ft), str(tmp_path / "ftx")))
    toy, feed = FmiInstance(v, path, unzipdir), FmiInstance(v, ft, ft_dir)
    try:
        for s in (toy, feed):
            s.init()
            s.set([1, 2], [0.6, 0.9])
            s.fmu.exitInitializationMode()
            s.step(0.0, 0.5)
        assert feed.get([VR_U, VR_U + 1, VR_U + 3]) == [0.6, 0.9, 0.0]
        np.testing.assert_allclose(toy.get([VR_U]), reference([0.6, 0.9, 0], [2.0, 0.1], [0.9])[:1], rtol=1e-12)
    finally:
        toy.close()
        feed.close()


def test_fmpy_simulate(built):
    v, path, _ = built
    from fmpy import simulate_fmu

    res = simulate_fmu(str(path), start_values={"finger1.q[1]": 0.3, "k": 3.0}, output=["tau[1]", "q2_0"])
    assert len(res) == 101
    np.testing.assert_allclose(res["tau[1]"], 3.0 * math.sin(0.3) + 0.25, rtol=1e-12)
    assert np.all(res["q2_0"] == 0.5)


# ---------------------------------------------------------------- robustness


@pytest.mark.parametrize("vr", [4, 999, 1000, 1003, 2003, 3002, 4001, 2**32 - 1])
def test_unknown_value_reference(built, vr):
    v, path, unzipdir = built
    s = FmiInstance(v, path, unzipdir)
    try:
        s.init()
        with pytest.raises(FMICallException):
            s.get([1, vr])
        assert any(str(vr) in m and "unknown value reference" in m for m in s.messages), s.messages
        s.messages.clear()
        with pytest.raises(FMICallException):
            s.set([1, vr], [0.5, 1.0])
        assert any(str(vr) in m for m in s.messages)
        assert s.get([1]) == [0.0]  # the rejected call stored nothing, not even the valid part
    finally:
        s.close()


def test_value_reference_zero(slave):
    """FMI 3: the independent variable time (read-only); FMI 2: no such variable."""
    slave.init(start=0.5)
    if slave.v == 2:
        with pytest.raises(FMICallException):
            slave.get([0])
        return
    slave.fmu.exitInitializationMode()
    slave.step(0.5, 0.25)
    assert slave.get([0]) == [0.75]
    with pytest.raises(FMICallException):
        slave.set([0], [1.0])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_rejected(slave, bad):
    slave.init()
    slave.set([1], [0.2])
    for vr in (1, VR_P):
        with pytest.raises(FMICallException):
            slave.set([vr], [bad])
        assert "not finite" in slave.messages[-1] and f"vr {vr}" in slave.messages[-1]
    assert slave.get([1, VR_P]) == [0.2, 2.0]
    slave.fmu.exitInitializationMode()
    slave.step(0.0, 0.1)  # the instance is still usable


def test_call_sequence_is_enforced(slave):
    if slave.v == 2:
        with pytest.raises(FMICallException):
            slave.get([1])  # FMI 2, instantiated: no get at all
    else:  # FMI 3, Instantiated: start values are readable, computed variables are not
        assert slave.get([1, 2, VR_P]) == [0.0, 0.5, 2.0]
        for vr in (VR_U, VR_C, 0):
            with pytest.raises(FMICallException):
                slave.get([vr])
            assert "no start value" in slave.messages[-1]
    with pytest.raises(FMICallException):
        slave.step(0.0, 0.1)
    slave.init()
    with pytest.raises(FMICallException):
        slave.step(0.0, 0.1)  # before exitInitializationMode
    assert "illegal call sequence" in slave.messages[-1]
    with pytest.raises(FMICallException):
        slave.init()  # twice
    for vr in (VR_U, VR_C):  # computed variables are never settable
        with pytest.raises(FMICallException):
            slave.set([vr], [1.0])
        assert "cannot be set" in slave.messages[-1]
    slave.fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        slave.fmu.exitInitializationMode()
    for bad_h in (-0.1, math.nan):
        with pytest.raises(FMICallException):
            slave.step(0.0, bad_h)
    slave.step(0.0, 0.1)
    slave.fmu.terminate()
    with pytest.raises(FMICallException):
        slave.set([1], [1.0])
    with pytest.raises(FMICallException):
        slave.step(0.1, 0.1)
    # FMI 2 and 3 both allow reading final values in Terminated
    assert len(slave.get([VR_U, VR_C])) == 2


def test_other_types_and_unsupported_functions(slave):
    f = slave.fmu
    slave.init()
    if slave.v == 2:
        assert f.getInteger([]) == [] and f.getBoolean([]) == []
        calls = [lambda: f.getInteger([1]), lambda: f.setBoolean([1], [True]), lambda: f.getString([2001]),
                 lambda: f.setString([1], ["x"]), f.getFMUstate, lambda: f.getDirectionalDerivative([1001], [1001], [1.0]),
                 lambda: f.getRealOutputDerivatives([1001], [1]), f.cancelStep, lambda: f.getStatus(0)]
    else:
        assert f.getInt32([]) == [] and f.getBoolean([]) == []
        calls = [lambda: f.getInt32([1]), lambda: f.setUInt8([1], [3]), lambda: f.getFloat32([1]),
                 lambda: f.getBoolean([1]), lambda: f.setString([1], ["x"]), f.getFMUState,
                 lambda: f.getDirectionalDerivative([1001], [1001], [1.0]), f.enterStepMode,
                 lambda: f.getOutputDerivatives([1001], [1]), f.enterEventMode]
    for call in calls:
        with pytest.raises(FMICallException):
            call()
    assert len(slave.messages) >= len(calls)
    slave.fmu.exitInitializationMode()
    slave.step(0.0, 0.1)


@pytest.mark.parametrize("built", [2], indirect=True, ids=["fmi2"])
def test_null_pointers_fmi2(built):
    v, path, unzipdir = built
    s = FmiInstance(v, path, unzipdir)
    try:
        dll, c = s.fmu.dll, s.fmu.component
        vr, val = (c_uint * 1)(1), (c_double * 1)()
        assert dll.fmi2GetReal(None, vr, 1, val) == 3
        assert dll.fmi2SetReal(None, vr, 1, val) == 3
        assert dll.fmi2DoStep(None, 0.0, 0.1, 1) == 3
        for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset",
                     "fmi2CancelStep", "fmi2GetFMUstate"):
            fn = getattr(dll, name)
            assert (fn(None) if name != "fmi2GetFMUstate" else fn(None, None)) == 3
        dll.fmi2FreeInstance(None)  # no-op
        s.init()
        assert dll.fmi2SetReal(c, None, 1, None) == 3
        assert dll.fmi2GetReal(c, vr, 1, None) == 3
        assert dll.fmi2GetReal(c, None, 0, None) == 0  # nothing requested: fine
        assert sum("NULL" in m for m in s.messages) == 2
        assert dll.fmi2GetRealStatus(c, 2, None) == 3
        assert dll.fmi2SetDebugLogging(c, 1, 1, None) == 3
        # instantiate: NULL callbacks, wrong GUID, Model Exchange -> NULL
        inst = dll.fmi2Instantiate
        guid = read_model_description(str(path)).guid.encode()
        cb = s.fmu.callbacks
        assert inst(b"x", 1, guid, b"", None, 0, 0) is None
        assert inst(b"x", 1, b"{wrong}", b"", byref(cb), 0, 0) is None
        assert inst(b"x", 0, guid, b"", byref(cb), 0, 0) is None
        assert inst(None, 1, guid, b"", byref(cb), 0, 0) is None
        assert any("GUID" in m for m in s.messages)
    finally:
        s.close()


@pytest.mark.parametrize("built", [3], indirect=True, ids=["fmi3"])
def test_null_pointers_fmi3(built):
    v, path, unzipdir = built
    s = FmiInstance(v, path, unzipdir)
    try:
        dll, c = s.fmu.dll, s.fmu.component
        vr, val = (c_uint * 1)(1), (c_double * 1)()
        assert dll.fmi3GetFloat64(None, vr, 1, val, 1) == 3
        assert dll.fmi3SetFloat64(None, vr, 1, val, 1) == 3
        assert dll.fmi3Terminate(None) == 3 and dll.fmi3Reset(None) == 3
        dll.fmi3FreeInstance(None)
        s.init()
        assert dll.fmi3SetFloat64(c, None, 1, None, 1) == 3
        assert dll.fmi3GetFloat64(c, vr, 1, None, 1) == 3
        assert dll.fmi3GetFloat64(c, vr, 1, val, 2) == 3  # nValues != nValueReferences
        assert dll.fmi3GetFloat64(c, None, 0, None, 0) == 0
        s.fmu.exitInitializationMode()
        b = c_bool()
        t = c_double()
        assert dll.fmi3DoStep(c, 0.0, 0.1, True, None, byref(b), byref(b), byref(t)) == 3
        assert dll.fmi3DoStep(c, 0.0, 0.1, True, byref(b), byref(b), byref(b), byref(t)) == 0
        assert math.isclose(t.value, 0.1) and b.value is False
        token = read_model_description(str(path)).guid.encode()
        ic = dll.fmi3InstantiateCoSimulation
        log = s.fmu.logMessage
        assert ic(b"x", b"{wrong}", None, False, False, False, False, None, 0, None, log, s.fmu.intermediateUpdate) is None
        assert ic(b"x", token, None, False, False, True, False, None, 0, None, log, s.fmu.intermediateUpdate) is None
        assert dll.fmi3InstantiateModelExchange(b"x", token, None, False, False, None, log) is None
        assert any("instantiationToken" in m for m in s.messages)
    finally:
        s.close()


# ---------------------------------------------------------------- memory


def _raw_cycle_runner(v: int, so: Path, token: bytes, callbacks=None):
    """Instantiate/setup/step/free through ctypes only (no fmpy overhead per cycle).

    The returned function runs one cycle and returns the OR of all status codes;
    ``.out`` holds the outputs of the last cycle (y = [0.3, 0.4], start parameters).
    """
    dll = ctypes.CDLL(str(so))
    libc = ctypes.CDLL(None)
    vr, val, out = (c_uint * 2)(1, 2), (c_double * 2)(0.3, 0.4), (c_double * 2)()
    vr_u = (c_uint * 2)(VR_U, VR_U + 1)
    if v == 2:
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

        cb = callbacks
        if cb is None:  # libc's calloc/free directly: no Python in the allocation path
            cb = fmi2CallbackFunctions()
            cb.allocateMemory = ctypes.cast(libc.calloc, fmi2CallbackAllocateMemoryTYPE)
            cb.freeMemory = ctypes.cast(libc.free, fmi2CallbackFreeMemoryTYPE)
        dll.fmi2Instantiate.restype = c_void_p
        dll.fmi2Instantiate.argtypes = [ctypes.c_char_p, c_int, ctypes.c_char_p, ctypes.c_char_p, c_void_p, c_int,
                                        c_int]
        dll.fmi2SetupExperiment.argtypes = [c_void_p, c_int, c_double, c_double, c_int, c_double]
        dll.fmi2DoStep.argtypes = [c_void_p, c_double, c_double, c_int]
        for name in ("fmi2SetReal", "fmi2GetReal"):
            getattr(dll, name).argtypes = [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]
        for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
                     "fmi2FreeInstance"):
            getattr(dll, name).argtypes = [c_void_p]
        pcb = ctypes.cast(byref(cb), c_void_p)

        def cycle():
            c = dll.fmi2Instantiate(b"cycle", 1, token, b"", pcb, 0, 0)
            assert c
            rc = dll.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
            rc |= dll.fmi2EnterInitializationMode(c)
            rc |= dll.fmi2SetReal(c, vr, 2, val)
            rc |= dll.fmi2ExitInitializationMode(c)
            rc |= dll.fmi2DoStep(c, 0.0, 0.01, 1)
            rc |= dll.fmi2GetReal(c, vr_u, 2, out)
            rc |= dll.fmi2Terminate(c)
            dll.fmi2FreeInstance(c)
            return rc

        cycle.keep, cycle.out = cb, out  # keep the callbacks alive with the closure
        return cycle

    dll.fmi3InstantiateCoSimulation.restype = c_void_p
    dll.fmi3InstantiateCoSimulation.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, c_bool, c_bool,
                                                c_bool, c_bool, c_void_p, c_size_t, c_void_p, c_void_p, c_void_p]
    dll.fmi3EnterInitializationMode.argtypes = [c_void_p, c_bool, c_double, c_double, c_bool, c_double]
    dll.fmi3DoStep.argtypes = [c_void_p, c_double, c_double, c_bool] + [POINTER(c_bool)] * 3 + [POINTER(c_double)]
    for name in ("fmi3SetFloat64", "fmi3GetFloat64"):
        getattr(dll, name).argtypes = [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double), c_size_t]
    for name in ("fmi3ExitInitializationMode", "fmi3Terminate", "fmi3FreeInstance"):
        getattr(dll, name).argtypes = [c_void_p]
    ev, term, early, t = c_bool(), c_bool(), c_bool(), c_double()  # referenced by the closure: stay alive

    def cycle3():
        c = dll.fmi3InstantiateCoSimulation(b"cycle", token, None, False, False, False, False, None, 0, None, None,
                                            None)
        assert c
        rc = dll.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0)
        rc |= dll.fmi3SetFloat64(c, vr, 2, val, 2)
        rc |= dll.fmi3ExitInitializationMode(c)
        rc |= dll.fmi3DoStep(c, 0.0, 0.01, True, byref(ev), byref(term), byref(early), byref(t))
        rc |= dll.fmi3GetFloat64(c, vr_u, 2, out, 2)
        rc |= dll.fmi3Terminate(c)
        dll.fmi3FreeInstance(c)
        return rc

    cycle3.out = out
    return cycle3


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_ten_thousand_cycles_constant_memory(built):
    v, path, unzipdir = built
    so = unzipdir / "binaries" / binary_dir(v) / "ToyLaw.so"
    cycle = _raw_cycle_runner(v, so, read_model_description(str(path)).guid.encode())
    for _ in range(500):  # warm-up: allocator arenas, ctypes caches
        assert cycle() == 0
    before = _rss_bytes()
    for _ in range(10_000):
        assert cycle() == 0
    growth = _rss_bytes() - before
    # leaking only the instance struct (~170 B) per cycle measured +1.3 MB here
    assert growth < 1 << 20, f"RSS grew by {growth / 1024:.0f} kB"
    want = reference([0.3, 0.4, 0.0], [2.0, 0.1], [0.4])
    np.testing.assert_allclose(list(cycle.out), want, rtol=1e-12)


@pytest.mark.parametrize("built", [2], indirect=True, ids=["fmi2"])
def test_fmi2_frees_everything_it_allocates(built):
    """Exact bookkeeping through the importer's memory callbacks."""
    from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

    v, path, unzipdir = built
    libc = ctypes.CDLL(None)
    libc.calloc.restype, libc.calloc.argtypes = c_void_p, [c_size_t, c_size_t]
    libc.free.argtypes = [c_void_p]
    live: set[int] = set()

    def alloc(n, size):
        p = libc.calloc(n, size)
        live.add(p)
        return p

    def release(p):
        live.remove(p)  # raises (and so fails the test) on a double or foreign free
        libc.free(p)

    cb = fmi2CallbackFunctions()
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(alloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(release)
    so = unzipdir / "binaries" / binary_dir(v) / "ToyLaw.so"
    cycle = _raw_cycle_runner(v, so, read_model_description(str(path)).guid.encode(), cb)
    for _ in range(1000):
        assert cycle() == 0
    assert not live


def test_instances_in_parallel_threads(built):
    """ctypes drops the GIL during calls, so these cycles really run concurrently."""
    from concurrent.futures import ThreadPoolExecutor

    v, path, unzipdir = built
    so = unzipdir / "binaries" / binary_dir(v) / "ToyLaw.so"
    token = read_model_description(str(path)).guid.encode()
    want = reference([0.3, 0.4, 0.0], [2.0, 0.1], [0.4])

    def worker(_):
        cycle = _raw_cycle_runner(v, so, token)
        for _ in range(2000):
            if cycle() != 0 or not np.allclose(list(cycle.out), want, rtol=1e-12):
                return False
        return True

    with ThreadPoolExecutor(4) as pool:
        assert all(pool.map(worker, range(4)))


# ---------------------------------------------------------------- rebuild and errors


def test_rebuild_from_sources_with_fmpy(built, tmp_path):
    v, path, _ = built
    assert shutil.which("cmake"), "fmpy compile builds with CMake"
    from fmpy.build import build_platform_binary

    src = Path(extract(str(export_function(toy_function(), toy_spec(), tmp_path / "src.fmu", v, compile=False)),
                       str(tmp_path / "x")))
    assert not (src / "binaries").exists()
    proc_out = tmp_path / "build"
    proc_out.mkdir()
    build_platform_binary(src, build_dir=proc_out)
    assert (src / "binaries" / binary_dir(v) / "ToyLaw.so").is_file()
    assert validate_fmu(str(src)) == []
    s = FmiInstance(v, path, src)
    try:
        s.init()
        s.set([1, 2], [0.3, 0.2])
        s.fmu.exitInitializationMode()
        np.testing.assert_allclose(s.get([VR_U, VR_U + 1]), reference([0.3, 0.2, 0], [2.0, 0.1], [0.2]), rtol=1e-12)
    finally:
        s.close()


def test_spec_errors(tmp_path):
    fn, spec = toy_function(), toy_spec()
    bad_specs = [
        replace(spec, model_name="not an identifier"),
        replace(spec, parameters=[FmuVariable("k"), FmuVariable("offset", start=0.0)]),
        replace(spec, inputs=spec.inputs[:2] + [FmuVariable("k")]),  # duplicate name
        replace(spec, captured=[(FmuVariable("q2_0"), 3)]),  # index out of range
        replace(spec, inputs=spec.inputs[:2]),  # fn expects 3 inputs
        replace(spec, default_experiment=(0.0, 1.0, 0.0)),
    ]
    for bad in bad_specs:
        with pytest.raises(FmuExportError):
            export_function(fn, bad, tmp_path / "bad.fmu")
    two_outputs = ca.Function("f", [ca.SX.sym("y", 3), ca.SX.sym("p", 2), ca.SX.sym("c", 1)],
                              [ca.SX.zeros(2), ca.SX.zeros(1)])
    with pytest.raises(FmuExportError, match="one output"):
        export_function(two_outputs, spec, tmp_path / "bad.fmu")
    with pytest.raises(FmuExportError, match="fmi_version"):
        export_function(fn, spec, tmp_path / "bad.fmu", 1)
    assert not (tmp_path / "bad.fmu").exists()


def test_compiler_errors(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(FmuExportError, match="no C compiler"):
        export_function(toy_function(), toy_spec(), tmp_path / "a.fmu")
    monkeypatch.delenv("CC")
    monkeypatch.setattr(codegen, "CFLAGS", codegen.CFLAGS + ("--no-such-compiler-flag",))
    with pytest.raises(FmuExportError, match="compilation failed") as err:
        export_function(toy_function(), toy_spec(), tmp_path / "b.fmu")
    assert "error" in str(err.value)  # carries the compiler's stderr
    assert not list(tmp_path.glob("*.fmu"))


@pytest.mark.parametrize("v", VERSIONS)
def test_feedthrough(tmp_path, v):
    path = export_feedthrough(tmp_path / "ft.fmu", 6, v)
    assert validate_fmu(str(path)) == []
    s = FmiInstance(v, path, Path(extract(str(path), str(tmp_path / "x"))))
    try:
        s.init()
        s.fmu.exitInitializationMode()
        values = [float(i) - 2.5 for i in range(6)]
        s.set(list(range(1, 7)), values)
        s.step(0.0, 1e-3)
        assert s.get(list(range(VR_U, VR_U + 6))) == values
    finally:
        s.close()


@pytest.mark.parametrize("v", VERSIONS)
def test_mx_function_with_structurally_zero_output(tmp_path, v):
    y, p, c = ca.MX.sym("y", 2), ca.MX.sym("p", 1), ca.MX.sym("c", 0)
    u = ca.vertcat(p * y[0], ca.MX(1, 1))  # second output is a structural zero
    fn = ca.Function("mx_law", [y, p, c], [u])
    spec = FmuSpec("MxLaw", "MX law", [FmuVariable("a"), FmuVariable("b")], [FmuVariable("u1"), FmuVariable("zero")],
                   [FmuVariable("g", start=3.0)], [], (0.0, 1.0, 0.1))
    path = export_function(fn, spec, tmp_path / "mx.fmu", v)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert [len(u.dependencies) for u in md.outputs] == [1, 0]
    s = FmiInstance(v, path, Path(extract(str(path), str(tmp_path / "x"))))
    try:
        s.init()
        s.set([1, 2], [1.5, 7.0])
        s.fmu.exitInitializationMode()
        assert s.get([VR_U, VR_U + 1]) == [4.5, 0.0]
    finally:
        s.close()


def test_the_same_fmu_again_is_copied_from_the_compile_cache(tmp_path, monkeypatch):
    """Exporting an FMU whose sources were built before copies the cached library (no compiler run),
    byte for byte; other sources (another size) compile anew."""
    first = export_feedthrough(tmp_path / "a.fmu", 13)
    calls = []
    real = codegen.subprocess.run
    monkeypatch.setattr(codegen.subprocess, "run", lambda *a, **k: calls.append(a) or real(*a, **k))
    again = export_feedthrough(tmp_path / "b.fmu", 13)
    assert calls == []
    lib = [n for n in zipfile.ZipFile(first).namelist() if n.startswith("binaries/") and n.endswith(".so")]
    assert lib and zipfile.ZipFile(first).read(lib[0]) == zipfile.ZipFile(again).read(lib[0])
    export_feedthrough(tmp_path / "c.fmu", 17)         # no other test builds these sizes
    assert len(calls) == 1
