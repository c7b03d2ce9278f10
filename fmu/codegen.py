"""C sources of the FMU (CasADi law + FMI wrapper + headers) and their compilation.

sources/ holds one translation unit: fmi<v>_cs.c #includes fmi<v>_host.inc, model_core.inc (which
#includes the CasADi-generated law <model>_law.inc with internal linkage, fmi_common.inc and
fmi_access.inc) and fmi<v>_common.inc; all but the core and the law are shared with the plant FMU.
Whoever compiles sources/ (our build, fmpy compile, a plain `cc -shared -fPIC sources/*.c`) gets a
library exporting the FMI API only.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
from importlib import resources
from pathlib import Path
from string import Template

import casadi

from .spec import GROUP_SIZE, VR_BASE, FmuExportError, FmuSpec, Layout, start_of

TEMPLATES = resources.files(__package__) / "templates"
CORE_FILES = ("model_core.inc",)
# #included by both the controller's and the plant's wrapper and core (around what is their own)
SHARED_FILES = {v: (f"fmi{v}_host.inc", "fmi_common.inc", "fmi_access.inc", f"fmi{v}_common.inc") for v in (2, 3)}
FMI_HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}
# Everything but the FMI API has internal linkage in the sources themselves (see model_core.inc);
# -fvisibility=hidden is a second fence for our own build.
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-fvisibility=hidden")
# $BLINDGRASP_FMU_OPT (read at each build) replaces -O2, here and for the plant slave's compiled step
# (cosim/limex_c.py): the test suite builds its slaves at -O0 (tests/conftest.py), where the
# compile, not the few steps they take, is the cost.
OPT_ENV = "BLINDGRASP_FMU_OPT"
# what the sources must compile cleanly with (tests/test_fmu_conformance.py)
STRICT_WARNINGS = ("-Wall", "-Wextra", "-Werror")
LDFLAGS = ("-shared", "-Wl,-z,defs")  # -z,defs: unresolved symbols fail at build time
LIBS = ("-lm",)


def law_name(spec: FmuSpec) -> str:
    """C name of the generated law: unique per model identifier."""
    return f"{spec.model_name}_law"


def wrapper_name(fmi_version: int) -> str:
    return f"fmi{fmi_version}_cs.c"


def prepare_law(fn: casadi.Function, spec: FmuSpec) -> casadi.Function:
    """Check the (y, p, c) -> u signature and return a renamed copy with a dense output."""
    if not isinstance(fn, casadi.Function):
        raise FmuExportError(f"expected a casadi.Function, got {type(fn).__name__}")
    if fn.n_in() != 3 or fn.n_out() != 1:
        raise FmuExportError(f"{fn.name()}: expected inputs (y, p, c) and one output u, got "
                             f"{fn.n_in()} inputs and {fn.n_out()} outputs")
    sizes = {"y": len(spec.inputs), "p": len(spec.parameters), "c": len(spec.captured)}
    for k, (label, n) in enumerate(sizes.items()):
        sp = fn.sparsity_in(k)
        if sp.numel() != n or not sp.is_dense() or (n > 0 and sp.size2() != 1):
            raise FmuExportError(f"{fn.name()}: input {k} ({label}) must be a dense {n}x1 vector, got "
                                 f"{sp.size1()}x{sp.size2()} with {sp.nnz()} nonzeros")
    out = fn.sparsity_out(0)
    if out.numel() != len(spec.outputs) or (out.numel() > 0 and out.size2() != 1):
        raise FmuExportError(f"{fn.name()}: output must be {len(spec.outputs)}x1, got {out.size1()}x{out.size2()}")
    if fn.has_free():
        raise FmuExportError(f"{fn.name()}: has free variables {fn.get_free()}")
    args = fn.sx_in() if fn.is_a("SXFunction") else fn.mx_in()
    u = casadi.densify(fn.call(args)[0])  # the wrapper reads u as a dense array
    return casadi.Function(law_name(spec), args, [u], ["y", "p", "c"], ["u"])


def law_jacobian(law: casadi.Function) -> casadi.Function:
    """<law>_jac(y, p, c) -> du/dy, dense (column-major in C): the FMU's directional derivatives."""
    args = law.sx_in() if law.is_a("SXFunction") else law.mx_in()
    J = casadi.densify(casadi.jacobian(law.call(args)[0], args[0]))
    return casadi.Function(f"{law.name()}_jac", args, [J], ["y", "p", "c"], ["du_dy"])


def generate_law(law: casadi.Function, sources: Path) -> str:
    """Write the CasADi code of ``law`` and of its Jacobian du/dy (law_jacobian) as ``<law>.inc``
    into ``sources``; return that file name (a fragment #included by model_core.inc)."""
    return generate_inc(law.name(), (law, law_jacobian(law)), sources)


# CasADi's helpers (casadi_sq, ...) are defined with external linkage, whatever CASADI_SYMBOL_EXPORT is
_HELPER = re.compile(r"^((?:casadi_real|casadi_int|int|void) casadi_\w+\()", re.M)


def generate_inc(name: str, functions, sources: Path) -> str:
    """Write the CasADi code of ``functions`` as ``<name>.inc`` into ``sources``; return that file name.

    It is a fragment #included by a core (model_core.inc, plant_core.inc), not a translation unit
    of its own: its functions are `CASADI_SYMBOL_EXPORT`, which the core defines as `static` before
    the #include, and its helpers are made `static BG_UNUSED` here, so that a plain rebuild of
    sources/ exports the fmi* functions only."""
    cg = casadi.CodeGenerator(f"{name}.c", {"prefix": f"{name}_"})
    for f in functions:
        cg.add(f)
    try:
        cg.generate(str(sources) + os.sep)
    except RuntimeError as e:  # e.g. a Python callback inside an MX function
        raise FmuExportError(f"CasADi code generation failed for {name}: {e}") from None
    code = (sources / f"{name}.c").read_text()
    (sources / f"{name}.inc").write_text(_HELPER.sub(r"static BG_UNUSED \1", code))
    (sources / f"{name}.c").unlink()
    return f"{name}.inc"


def _c_string(s: str) -> str:
    out = []
    for b in s.encode("utf-8"):
        ch = chr(b)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= b < 127 and ch != "?":  # '?' avoids trigraphs
            out.append(ch)
        else:
            out.append(f"\\{b:03o}")
    return '"' + "".join(out) + '"'


def _c_array(items: list[str], empty: str) -> str:
    return ", ".join(items) if items else empty


def config_header(spec: FmuSpec, layout: Layout, token: str, fmi_version: int) -> str:
    g = {name: layout.group(name) for name in VR_BASE}
    names = {k: _c_array([_c_string(s.var.name) for s in v], '""') for k, v in g.items()}
    return Template((TEMPLATES / "model_config.h").read_text()).substitute(
        model=spec.model_name,
        law=law_name(spec),
        token=token,
        ny=len(g["input"]), nu=len(g["output"]), np=len(g["parameter"]), nc=len(g["captured"]),
        group_size=GROUP_SIZE,
        vr_y=VR_BASE["input"], vr_u=VR_BASE["output"], vr_p=VR_BASE["parameter"], vr_c=VR_BASE["captured"],
        has_time=int(fmi_version == 3),
        y_start=_c_array([repr(start_of(s)) for s in g["input"]], "0.0"),
        p_start=_c_array([repr(start_of(s)) for s in g["parameter"]], "0.0"),
        c_source=_c_array([str(s.source) for s in g["captured"]], "0"),
        y_name=names["input"], u_name=names["output"], p_name=names["parameter"], c_name=names["captured"],
    )


def fmi_headers_dir() -> Path:
    """The standard FMI headers shipped with fmpy."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def copy_static_sources(sources: Path, fmi_version: int, wrapper: str | None = None,
                        core: tuple[str, ...] = CORE_FILES) -> str:
    """Copy wrapper, core, the shared FMI includes and the FMI headers into ``sources``; return the
    wrapper file name (the one translation unit). By default the controller's wrapper and core."""
    wrapper = wrapper or wrapper_name(fmi_version)
    for name in (wrapper, *core, *SHARED_FILES[fmi_version]):
        (sources / name).write_text((TEMPLATES / name).read_text())
    headers = fmi_headers_dir()
    for name in FMI_HEADERS[fmi_version]:
        shutil.copyfile(headers / name, sources / name)
    return wrapper


def compiler() -> str:
    cc = os.environ.get("CC", "cc")
    path = shutil.which(cc)
    if path is None:
        raise FmuExportError(f"no C compiler found (looked for {cc!r}; set CC or install gcc/clang)")
    return path


def compile_shared(sources: Path, files: list[str], output: Path, extra_flags: tuple[str, ...] = (),
                   separate: str | None = None) -> Path:
    """Compile ``files`` (relative to ``sources``) into the shared library ``output``. The library is
    kept in the compile cache (solver/cache.py's directory), keyed by every file of ``sources`` (the
    translation units and what they include), the compiler and the flags: exporting the same FMU
    again (another directory, another cosim run) copies it instead of compiling (1-3 s of gcc).

    separate: a generated fragment of ``sources`` that the translation units #include unless
    BG_SEPARATE is defined (the plant's <model>_ode.inc, nearly all of its code), compiled instead on
    its own into an object kept in the cache and linked in: every FMU of one model (FMI 2 and 3, other
    start values and experiments) compiles it once. Its functions get external linkage there, hidden
    (-fvisibility=hidden): the library still exports the FMI API only."""
    output.parent.mkdir(parents=True, exist_ok=True)
    cc = compiler()
    flags = [os.environ.get(OPT_ENV) or f if f == "-O2" else f for f in CFLAGS]
    directory = _cache_directory()
    if directory is None:
        separate = None                                 # no cache to keep it in: one unit, as the sources say
    define = ["-DBG_SEPARATE"] if separate else []
    cached = None if directory is None else \
        directory / f"fmu-{_build_key([cc, *flags, *extra_flags, *define, *LDFLAGS, *LIBS, *files], _contents(sources))}.so"

    def build(keep: Path | None) -> Path:
        objects, unit = [], define
        if separate:
            try:
                objects = [str(_separate_object(directory, sources, separate, [cc, *flags, *extra_flags]))]
            except OSError:                 # a cache that cannot be written: one unit, the same code
                unit = []
        return _compile([cc, *flags, *extra_flags, *unit, f"-I{sources}", *LDFLAGS, "-o", str(output),
                         *(str(sources / f) for f in files), *objects, *LIBS], output, keep)
    if cached is None:
        return build(None)
    from blindgrasp.solver._compile import exclusive
    with exclusive(cached.parent, cached.stem):         # the same FMU built at once: one compile
        if cached.is_file():
            shutil.copyfile(cached, output)
            return output
        return build(cached)


# The translation unit of a separately compiled fragment: its CASADI_SYMBOL_EXPORT functions with
# external linkage (hidden by -fvisibility=hidden), its helpers static as in the one-unit build.
_SEPARATE_UNIT = """#if defined(__GNUC__)
#define BG_UNUSED __attribute__((unused))
#pragma GCC diagnostic ignored "-Wunused-parameter"
#else
#define BG_UNUSED
#endif
#define CASADI_SYMBOL_EXPORT
#include "{name}"
"""


def _separate_object(directory: Path, sources: Path, name: str, cmd: list[str]) -> Path:
    """The object file of the fragment ``sources/name`` compiled by ``cmd`` (compiler and flags), from
    the compile cache ``directory`` or compiled into it now."""
    from blindgrasp.solver._compile import exclusive
    unit = _SEPARATE_UNIT.format(name=name)
    obj = directory / f"fmu-{_build_key([*cmd, unit], [(name, (sources / name).read_bytes())])}.o"
    with exclusive(directory, obj.stem):                # the same model exported at once: one compile
        if obj.is_file():
            return obj
        stub = directory / f".{obj.stem}.{os.getpid()}.c"
        tmp = obj.with_name(f"{obj.name}.{os.getpid()}.tmp")
        try:
            stub.write_text(unit)
            proc = subprocess.run([*cmd, f"-I{sources}", "-c", "-o", str(tmp), str(stub)],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                raise FmuExportError(f"C compilation of {name} failed ({' '.join(proc.args)}):\n{proc.stderr}")
            os.replace(tmp, obj)                        # complete or absent for the next export
        finally:
            stub.unlink(missing_ok=True)
            tmp.unlink(missing_ok=True)
    return obj


def _compile(cmd: list[str], output: Path, cached: Path | None) -> Path:
    """Run the compile `cmd` (which writes `output`); keep a copy at `cached` for the next export."""
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FmuExportError(f"C compilation failed ({' '.join(cmd)}):\n{proc.stderr}")
    if cached is not None:
        try:                                 # another process may write the same entry: rename is atomic
            tmp = cached.with_name(f"{cached.name}.{os.getpid()}.tmp")
            shutil.copyfile(output, tmp)
            os.replace(tmp, cached)
        except OSError:
            pass                             # an unwritable cache only costs the next compile
    return output


def _contents(sources: Path) -> list[tuple[str, bytes]]:
    """(name, bytes) of every file of ``sources`` (the translation units and what they include)."""
    return [(p.name, p.read_bytes()) for p in sorted(sources.iterdir()) if p.is_file()]


def _build_key(cmd: list[str], contents: list[tuple[str, bytes]]) -> str:
    """The cache key of a build: the command (compiler path first, flags, files), the compiler file
    itself (size, mtime) and the contents it compiles."""
    h = hashlib.sha256("\0".join(cmd).encode())
    st = os.stat(cmd[0])
    h.update(f"\0{st.st_size}\0{st.st_mtime_ns}".encode())
    for name, data in contents:
        h.update(b"\0" + name.encode() + b"\0" + data)
    return h.hexdigest()[:40]


def _cache_directory() -> Path | None:
    """solver/cache.py's directory (created), or None if it cannot be made."""
    from blindgrasp.solver.cache import cache_dir
    try:
        directory = cache_dir()
        directory.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return directory
