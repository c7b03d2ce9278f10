"""Conformance of the exported FMU beyond what fmpy validates (issue 7, item 6).

* FMI 3: start values are readable in Instantiated (FMI 3.0, 2.3.2), computed variables are not;
* doStep: a step size <= 0, or a communication point that is not the FMU's time, is an error;
* a second fmiXFreeInstance and calls on a freed instance read no freed memory (valgrind);
* however sources/ is compiled, the library exports the FMI functions and nothing else;
* FMI2_FUNCTION_PREFIX / FMI3_FUNCTION_PREFIX give prefixed names;
* the sources compile with -Wall -Wextra -Wpedantic -Werror (toy law and the paper's controller).
"""

from __future__ import annotations

import ctypes
import math
import re
import shutil
import subprocess
import zipfile
from ctypes import byref, c_bool, c_double, c_uint
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract
from fmpy.fmi1 import FMICallException

from blindgrasp.bench import asan
from blindgrasp.fmu import binary_dir, codegen, export_function
from fmi_instance import FmiInstance
import test_fmu_export
from test_fmu_export import VR_C, VR_P, VR_U, reference, toy_function, toy_spec

built, slave = test_fmu_export.built, test_fmu_export.slave  # the toy FMU's fixtures (fmi2, fmi3)

VERSIONS = [2, 3]
SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "paper_2d.yaml"


def _sources(tmp: Path, v: int, fn=None, spec=None) -> Path:
    """sources/ of a source-only FMU (toy law unless fn, spec are given)."""
    fmu = export_function(fn or toy_function(), spec or toy_spec(), tmp / f"src{v}.fmu", v, compile=False)
    zipfile.ZipFile(fmu).extractall(tmp / f"src{v}")
    return tmp / f"src{v}" / "sources"


def _cc(sources: Path, out: Path, *flags: str) -> Path:
    """What a third party does: every .c file of sources/ into a shared library, no visibility flags."""
    files = sorted(str(f) for f in sources.glob("*.c"))
    cmd = [codegen.compiler(), "-std=c99", "-shared", "-fPIC", *flags, f"-I{sources}", "-o", str(out), *files, "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    return out


def _exported(so: Path) -> set[str]:
    assert shutil.which("nm"), "binutils' nm is needed to list the exported symbols"
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    return {ln.split()[-1] for ln in out.splitlines() if ln.strip()}


# ---------------------------------------------------------------- FMI 3 start values


@pytest.mark.parametrize("built", [3], indirect=True, ids=["fmi3"])
def test_fmi3_start_values_in_instantiated(built):
    s = FmiInstance(*built)
    try:
        assert s.get([1, 2, 3, VR_P, VR_P + 1]) == [0.0, 0.5, 0.0, 2.0, 0.1]  # the XML's start values
        s.set([2, VR_P], [0.25, 4.0])  # a new start value is what is read back
        assert s.get([2, VR_P]) == [0.25, 4.0]
        for vr, name in ((VR_U, "tau[1]"), (VR_C, "q2_0"), (0, "time")):
            with pytest.raises(FMICallException):
                s.get([vr])
            assert f"'{name}'" in s.messages[-1] and "no start value" in s.messages[-1]
        s.init()
        s.fmu.exitInitializationMode()
        np.testing.assert_allclose(s.get([VR_U]), reference([0, 0.25, 0], [4.0, 0.1], [0.25])[:1], rtol=1e-12)
    finally:
        s.close()


@pytest.mark.parametrize("built", [2], indirect=True, ids=["fmi2"])
def test_fmi2_has_no_get_in_instantiated(built):
    s = FmiInstance(*built)
    try:
        with pytest.raises(FMICallException):
            s.get([1])
        assert "illegal call sequence" in s.messages[-1]
    finally:
        s.close()


# ---------------------------------------------------------------- doStep


def _stepping(slave, t0=0.0):
    slave.init(start=t0)
    slave.fmu.exitInitializationMode()


@pytest.mark.parametrize("h", [0.0, -0.1, -0.0])
def test_do_step_needs_a_positive_step(slave, h):
    _stepping(slave)
    with pytest.raises(FMICallException) as err:
        slave.step(0.0, h)
    assert err.value.status == 3  # fmi2Error / fmi3Error
    assert "must be > 0" in slave.messages[-1]
    slave.step(0.0, 0.1)  # refused, not broken: the instance goes on from t = 0
    if slave.v == 3:
        assert slave.get([0]) == [0.1]


def test_communication_points_follow_the_fmu_time(slave):
    _stepping(slave, t0=0.5)
    with pytest.raises(FMICallException):
        slave.step(0.0, 0.1)  # the first step starts at startTime
    assert "0.5" in slave.messages[-1] and "not the FMU's time" in slave.messages[-1]
    slave.step(0.5, 0.25)
    for t in (0.5, 0.5 + 0.25 / 2, 1.0):  # back to the last point, back inside the step, skipping ahead
        n = len(slave.messages)
        with pytest.raises(FMICallException) as err:
            slave.step(t, 0.25)
        assert err.value.status == 3
        assert len(slave.messages) == n + 1 and "without going back or skipping" in slave.messages[-1]
    # rounding is not a jump: t0 + k h computed otherwise than by the FMU's t + h is accepted
    slave.step(math.nextafter(0.75, 0.0), 0.25)
    slave.step(1.0 + 4e-16, 0.25)


def test_a_rejected_step_changes_nothing(slave):
    _stepping(slave)
    slave.set([1, 2], [0.3, 0.2])
    slave.step(0.0, 0.1)
    before = slave.get([VR_U, VR_U + 1])
    with pytest.raises(FMICallException):
        slave.step(0.0, 0.1)
    assert slave.get([VR_U, VR_U + 1]) == before
    slave.step(0.1, 0.1)


# ---------------------------------------------------------------- freeing


def test_second_free_and_use_after_free_read_no_freed_memory(tmp_path):
    """The harness ends with instantiate, free, free, get/doStep/terminate on the freed instance.
    Before the registry of live instances valgrind saw one invalid read per double free."""
    assert shutil.which("valgrind"), "valgrind is needed for this test (apt-get install valgrind)"
    for v in VERSIONS:
        exe = asan.build_driver(tmp_path, v, asan.PLAIN, tmp_path / f"plain{v}")
        proc = subprocess.run(["valgrind", "--error-exitcode=99", "--leak-check=full", str(exe), "20"],
                              capture_output=True, text=True)
        assert "Invalid read" not in proc.stderr and "Invalid free" not in proc.stderr, proc.stderr[-3000:]
        assert re.search(r"ERROR SUMMARY: 0 errors", proc.stderr), proc.stderr[-3000:]
        assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]  # 0 failed harness checks too
        assert "0 failed" in proc.stdout


def test_second_free_is_ignored_and_freed_instance_refused(built):
    v, path, unzipdir = built
    s = FmiInstance(v, path, unzipdir)
    dll, c = s.fmu.dll, s.fmu.component
    vr, val = (c_uint * 1)(1), (c_double * 1)()
    free = getattr(dll, f"fmi{v}FreeInstance")
    free.argtypes = [ctypes.c_void_p]
    free(c)
    free(c)  # undefined by the standard; here a no-op
    if v == 2:
        assert dll.fmi2GetReal(ctypes.c_void_p(c), vr, 1, val) == 3
        assert dll.fmi2DoStep(ctypes.c_void_p(c), c_double(0.0), c_double(0.1), 1) == 3
    else:
        b, t = c_bool(), c_double()
        assert dll.fmi3GetFloat64(ctypes.c_void_p(c), vr, 1, val, 1) == 3
        assert dll.fmi3DoStep(ctypes.c_void_p(c), c_double(0.0), c_double(0.1), True, byref(b), byref(b), byref(b),
                              byref(t)) == 3
    # a new instance after all that works
    s2 = FmiInstance(v, path, unzipdir, "again")
    try:
        s2.init()
        s2.fmu.exitInitializationMode()
        s2.step(0.0, 0.1)
    finally:
        s2.close()


# ---------------------------------------------------------------- sources/ rebuilt by others


@pytest.mark.parametrize("v", VERSIONS)
def test_plain_rebuild_exports_only_fmi_functions(tmp_path, v):
    """cc -shared -fPIC sources/*.c, as another tool would: 17 CasADi symbols leaked before."""
    src = _sources(tmp_path, v)
    assert [f.name for f in src.glob("*.c")] == [f"fmi{v}_cs.c"]
    names = _exported(_cc(src, tmp_path / "plain.so"))
    assert names and all(n.startswith(f"fmi{v}") for n in names), sorted(n for n in names if not n.startswith("fmi"))
    ours = _exported(Path(extract(str(export_function(toy_function(), toy_spec(), tmp_path / "b.fmu", v)),
                                  str(tmp_path / "b"))) / "binaries" / binary_dir(v) / "ToyLaw.so")
    assert names == ours


def _official_fmi2_header(src: Path):
    """fmpy's fmi2Functions.h has fmi2FullName changed to add no prefix; the standard's pastes it."""
    h = src / "fmi2Functions.h"
    text = h.read_text()
    patched, n = re.subn(r"#define fmi2FullName\(name\) name\n",
                         "#if defined(FMI2_FUNCTION_PREFIX)\n#define fmi2Paste(a,b) a ## b\n"
                         "#define fmi2PasteB(a,b) fmi2Paste(a,b)\n"
                         "#define fmi2FullName(name) fmi2PasteB(FMI2_FUNCTION_PREFIX, name)\n"
                         "#else\n#define fmi2FullName(name) name\n#endif\n", text)
    assert n == 1, "fmpy's fmi2Functions.h changed: revisit this test"
    h.write_text(patched)


@pytest.mark.parametrize("v, header", [(2, "shipped"), (2, "standard"), (3, "shipped")])
def test_function_prefix(tmp_path, v, header):
    src = _sources(tmp_path, v)
    if header == "standard":
        _official_fmi2_header(src)
    so = _cc(src, tmp_path / "prefixed.so", f"-DFMI{v}_FUNCTION_PREFIX=MyModel_")
    names = _exported(so)
    assert names and all(n.startswith(f"MyModel_fmi{v}") for n in names), sorted(names)[:5]
    plain = _exported(_cc(src, tmp_path / "plain.so"))
    assert names == {f"MyModel_{n}" for n in plain}
    dll = ctypes.CDLL(str(so))
    get_version = getattr(dll, f"MyModel_fmi{v}GetVersion")
    get_version.restype = ctypes.c_char_p
    version = get_version()
    assert version == b"2.0" if v == 2 else version.startswith(b"3.")


# ---------------------------------------------------------------- warnings


def _strict(src: Path, tmp: Path):
    """A full optimised build (some warnings need the optimiser's data flow) with warnings as errors."""
    flags = (*codegen.STRICT_WARNINGS, "-Wpedantic", "-O2")
    cmd = [codegen.compiler(), "-std=c99", "-shared", "-fPIC", *flags, f"-I{src}", "-o", str(tmp / "strict.so"),
           *map(str, src.glob("*.c")), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0 and not proc.stderr, proc.stderr


@pytest.mark.parametrize("v", VERSIONS)
def test_sources_compile_without_warnings(tmp_path, v):
    _strict(_sources(tmp_path, v), tmp_path)


def test_controller_sources_compile_without_warnings(tmp_path):
    fn, spec = asan.controller(str(SCENARIO))
    for v in VERSIONS:
        (tmp_path / f"c{v}").mkdir()
        _strict(_sources(tmp_path / f"c{v}", v, fn, spec), tmp_path)
