"""On-disk compile cache for the DAE: a second run of the same structure loads, never compiles.

IDAS evaluates a few CasADi functions derived from the DAE: the residual `daeF`, its Jacobian
`jacF`, the quadratures `quadF`. We generate their C code ourselves (CodeGenerator), compile it
once into a shared library in the cache directory, under a key that covers that code, the compiler
(path and `--version`), the flags and the CasADi version, and hand the loaded functions to the
integrator through its function cache (option "cache"), so CasADi neither builds nor compiles them.
Parameters are symbols, so other parameter values (a `--set`, a sweep) share one library; the
output grid is not part of the code, so other horizons share it too.

A run finds its entry through an alias: a key over the serialized DAE, the integrator's options,
the compiler file and the flags (`alias_key`, ~2 ms), naming a file that holds the entry key. A
warm build is then a few milliseconds: no code generation, no `cc --version`.

On a miss the run does not wait: it uses the virtual machine, and a detached worker (`_WORKER`, at
idle priority, starting once the run has ended or WORKER_DELAY has passed) generates the code and
compiles it (1-2 s at -O2, ~30 paper_2d runs on the SX VM); the next run loads the library. The
results are the same to the last bit: the generated C performs the VM's operations in the VM's
order, and -ffp-contract=off keeps the compiler from fusing them. `wait=True` compiles before
returning instead (for long runs such as a co-simulation).

Safe under concurrency (files appear by rename; a lock file keeps a second process from starting
the same compile) and against a damaged entry (the library's sha256 is checked before it is
loaded; a mismatch is a miss, and the recompile replaces it).

The directory: $BLINDGRASP_CACHE_DIR, else $XDG_CACHE_HOME/blindgrasp, else ~/.cache/blindgrasp.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
import weakref
from pathlib import Path

import casadi as ca

from ._compile import compile_entry, exclusive, sha256_file, write_atomic

# -O2: 0.026 s per paper_2d run, -O0/-O1 0.04 s. $BLINDGRASP_OPT (-O1, say) sets the level for a cache of
# short runs, where the compile dominates (the test suite's: paper_3d's driver 5.8 s at -O2, 3.8 s at -O1);
# the numbers are the same at any level (no fast-math, no contraction: IEEE arithmetic as written).
FLAGS = (os.environ.get("BLINDGRASP_OPT", "-O2"), "-ffp-contract=off", "-fPIC", "-shared")
# A library with a level of its own (`library(source, flags)`) keeps FLAGS[1:] (solver/ida.py
# DRIVER_FLAGS, cosim/limex.py slave_flags).
LOCK_STALE = 900.0          # [s] a lock older than this belongs to a compile that died
RETRY_FAILED = 3600.0       # [s] a failed compile is not retried before (it would fail again)
FORMAT = 2                  # bump when the entry layout changes
DAE_INPUTS = ("t", "x", "z", "p", "u")
BACKGROUND = True           # on a miss compile in the background; False: always as with wait=True
                            # (benchmarks, and sweeps that want compiled code from their first run)

# What the cache did in this process (tests and benchmarks read it; no timing depends on it).
stats = {"hits": 0, "misses": 0, "generated": 0, "compiles": 0, "background": 0, "failures": 0}


class CompileNotice(UserWarning):
    """A compile the caller waits for (a first run of a structure): said before it starts, so that a
    silent half minute is not mistaken for a hang (the CLI shows it as one `note:` line)."""


def _notice(what: str):
    warnings.warn(f"{what}: generating and compiling C code, once for this structure (cached in "
                  f"{cache_dir()})", CompileNotice, stacklevel=3)
_pending: dict[int, tuple] = {}      # id(VM integrator) -> its background compile (see upgrade);
                                     # the entry goes with the integrator
_children: list[int] = []            # background workers not reaped yet


def cache_dir() -> Path:
    """The cache directory (created on first use)."""
    if os.environ.get("BLINDGRASP_CACHE_DIR"):
        return Path(os.environ["BLINDGRASP_CACHE_DIR"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "blindgrasp"
    try:
        return Path.home() / ".cache" / "blindgrasp"
    except RuntimeError:                    # no home directory
        return Path(tempfile.gettempdir()) / f"blindgrasp-cache-{os.getuid()}"


@functools.cache
def _compiler(cc: str) -> tuple[str, str] | None:
    """(absolute path, `--version` output) of the C compiler `cc`, or None if there is none."""
    path = shutil.which(cc)
    if path is None:
        return None
    try:
        out = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return (path, out.stdout.strip()) if out.returncode == 0 else None


def compiler() -> tuple[str, str] | None:
    """The compiler the cache uses: $CC (as the FMU export), else `cc`."""
    return _compiler(os.environ.get("CC", "cc"))


def _no_compiler() -> str:
    return f"no C compiler found (CC={os.environ.get('CC', 'cc')!r})"


def _required_compiler() -> tuple[str, str]:
    """compiler(), or RuntimeError saying there is none."""
    cc = compiler()
    if cc is None:
        raise RuntimeError(_no_compiler())
    return cc


def generated_code(F: ca.Function) -> tuple[list[str], str]:
    """The functions an integrator evaluates (names) and their C code, generated together."""
    stats["generated"] += 1
    names = list(F.get_function())
    gen = ca.CodeGenerator("blindgrasp_dae.c")
    for n in names:
        gen.add(F.get_function(n))
    code = gen.dump()
    return names, jacobian_at_level(code, "jacF", FLAGS) if "jacF" in names else code


def entry_key(source: str, cc: tuple[str, str], flags=FLAGS) -> str:
    """sha256 over everything the library's bytes depend on."""
    head = json.dumps({"format": FORMAT, "casadi": ca.__version__, "compiler": cc, "flags": list(flags)})
    return hashlib.sha256(head.encode() + b"\0" + source.encode()).hexdigest()[:40]


def dae_function(dae: dict) -> ca.Function:
    """The DAE dictionary as one Function (its inputs t, x, z, p, u; the other entries out)."""
    ins = [k for k in DAE_INPUTS if k in dae]
    outs = sorted(k for k in dae if k not in ins)
    return ca.Function("dae", [dae[k] for k in ins], [dae[k] for k in outs], ins, outs)


def _dae_dict(f: ca.Function) -> dict:
    """The inverse of dae_function."""
    xs = f.sx_in() if f.is_a("SXFunction") else f.mx_in()
    return {**dict(zip(f.name_in(), xs)), **dict(zip(f.name_out(), f.call(xs)))}


def _jsonable(v):
    return v.tolist() if hasattr(v, "tolist") else repr(v)


# Integrator options that only set numbers for IDAS (tolerances, limits, a start): the generated
# code does not depend on them (tests/test_cache.py checks), so the alias leaves them out.
NUMERIC_OPTIONS = frozenset({"abstol", "reltol", "abstolv", "max_num_steps", "init_xdot"})


def alias_key(name: str, serialized_dae: str, opts: dict, flags=FLAGS) -> str | None:
    """A cheap key over what determines the generated code: the serialized DAE, the integrator's
    name and options (but NUMERIC_OPTIONS), the compiler file (path, size, mtime), the flags, the
    levels of the Jacobians (JACOBIAN_LEVEL), the CasADi version."""
    opts = {k: v for k, v in opts.items() if k not in NUMERIC_OPTIONS}
    try:
        cc = os.path.realpath(shutil.which(os.environ.get("CC", "cc")) or "")
        st = os.stat(cc)
        head = json.dumps({"format": FORMAT, "casadi": ca.__version__, "name": name, "opts": opts,
                           "flags": list(flags), "compiler": [cc, st.st_size, st.st_mtime_ns],
                           "jacobian_level": JACOBIAN_LEVEL},
                          sort_keys=True, default=_jsonable)
    except (OSError, TypeError, ValueError):
        return None
    return hashlib.sha256(head.encode() + b"\0" + serialized_dae.encode()).hexdigest()[:40]


def load(directory: Path, key: str, names: list[str] | None = None) -> dict[str, ca.Function] | None:
    """The entry's functions (those named, or all), or None if it is missing, incomplete or damaged."""
    meta = _entry_meta(directory, key)
    try:
        if meta is None or (names is not None and meta["functions"] != names):
            return None
        importer = ca.Importer(str(directory / meta["library"]), "dll")
        return {n: ca.external(n, importer) for n in meta["functions"]}
    except (OSError, ValueError, KeyError, TypeError, RuntimeError):
        return None


def _entry_meta(directory: Path, key: str) -> dict | None:
    """The entry's manifest if its library is there and intact, else None."""
    try:
        meta = json.loads((directory / f"{key}.json").read_text())
        return meta if sha256_file(directory / meta["library"]) == meta["sha256"] else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def is_compiled(F: ca.Function) -> bool:
    """Whether IDAS in F evaluates compiled code (not the SX virtual machine)."""
    return F.get_function("daeF").class_name() == "External"


def build_integrator(name: str, dae: dict, t0: float, grid, opts: dict, jit: bool, *,
                     wait: bool = False) -> ca.Function:
    """`ca.integrator(name, "idas", dae, t0, grid, opts)`, with compiled code when `jit`.

    jit: load the DAE's compiled functions from the cache; on a miss compile them in a detached
    process and return the SX-VM integrator for now (or compile first when `wait`). Without a
    working compiler the integrator runs on the VM, with a warning."""
    if not jit:
        return ca.integrator(name, "idas", dae, t0, grid, opts)
    directory = cache_dir()
    try:
        serialized = dae_function(dae).serialize()
        alias = alias_key(name, serialized, opts)
    except RuntimeError:                    # not serializable: no alias, compile in-process only
        serialized = alias = None
    functions = _load_alias(directory, alias) if alias else None
    if functions is not None:
        stats["hits"] += 1
        return ca.integrator(name, "idas", dae, t0, grid, {**opts, "cache": functions})
    stats["misses"] += 1
    F = ca.integrator(name, "idas", dae, t0, grid, opts)
    if shutil.which(os.environ.get("CC", "cc")) is None:    # (its --version: where it compiles)
        return _vm(F, _no_compiler())
    failed = directory / f"{alias}.failed"
    if alias and _younger(failed, RETRY_FAILED):
        return _vm(F, f"{name}: compiling the DAE failed before (see {failed})")
    if wait or not BACKGROUND or alias is None:
        try:
            functions = produce(directory, F, alias)
        except RuntimeError as err:
            return _vm(F, f"{name}: compiling the DAE failed: {str(err).splitlines()[-1][:300]}")
        return ca.integrator(name, "idas", dae, t0, grid, {**opts, "cache": functions})
    if _start_background(directory, name, alias, serialized, opts):
        _pending[id(F)] = (weakref.ref(F), directory, alias, (name, dae, t0, grid, opts))
        weakref.finalize(F, _pending.pop, id(F), None)
    return F


def upgrade(F: ca.Function) -> ca.Function:
    """F, or the same integrator on compiled code once the background compile started for it has
    finished (cheap: a dictionary look-up, and a file check while the compile runs)."""
    _reap()
    job = _pending.get(id(F))
    if job is None or job[0]() is not F:
        return F
    _, directory, alias, (name, dae, t0, grid, opts) = job
    functions = _load_alias(directory, alias)
    if functions is None:
        if not (directory / f"{alias}.lock").exists():
            del _pending[id(F)]             # the compile failed: stay on the virtual machine
        return F
    del _pending[id(F)]
    stats["hits"] += 1
    return ca.integrator(name, "idas", dae, t0, grid, {**opts, "cache": functions})


def produce(directory: Path, F: ca.Function, alias: str | None) -> dict[str, ca.Function]:
    """Generate the code of integrator F, load its entry or compile it, and point the alias at
    it. RuntimeError (its reason also in `<alias>.failed`) if that fails."""
    try:
        names, source = generated_code(F)
        functions, key = _loaded_or_compiled(directory, names, source, FLAGS)
    except (RuntimeError, OSError) as err:
        stats["failures"] += 1
        if alias:
            _write_quietly(directory / f"{alias}.failed", f"{err}\n")
        raise RuntimeError(str(err).strip() or type(err).__name__) from None
    if alias:
        _write_quietly(directory / f"{alias}.alias", key)     # only an accelerator
    return functions


def compiled(functions: list[ca.Function], what: str, flags=FLAGS) -> list[ca.Function]:
    """The functions (SX or MX) evaluated by their C code, generated together and kept in the cache
    like a DAE entry (a hit loads it; a miss compiles now, at `flags`): helpers evaluated at every
    step, for which CasADi's own JIT would compile again in every process. Without a working compiler,
    or if the compile fails, the functions themselves (the virtual machine), with a warning naming
    `what`."""
    try:
        gen = ca.CodeGenerator("blindgrasp_fn.c")
        for f in functions:
            gen.add(f)
        names = [f.name() for f in functions]
        loaded, _ = _loaded_or_compiled(cache_dir(), names, gen.dump(), flags)
    except (RuntimeError, OSError) as err:
        stats["failures"] += 1
        warnings.warn(f"{what}: compiling failed ({str(err).strip().splitlines()[-1][:300]}): it runs on "
                      "CasADi's virtual machine", RuntimeWarning, stacklevel=2)
        return list(functions)
    return [loaded[n] for n in names]


# A generated Jacobian (most of a library's code, evaluated once per Newton matrix, not per residual)
# compiles one level lower, at most -O1 (`jacobian_at_level`; measured, the same numbers to the bit):
# paper_3d's IDA driver at -O3 in 5.0 s instead of 7.6 s, its integration as fast (10.45 s); the
# co-simulation plant's LIMEX step at -O2 in 13 s instead of 20 s, and faster (4 ms Jacobian coupling
# 2.10x the monolithic run instead of 2.23x, 5 pairs); at -O0 it would compile in 2.5 s but run at
# 3.42x. At the suite's -O1 the driver's Jacobian at -O0: 1.9 s instead of 3.7 s, 7 % slower.
JACOBIAN_LEVEL = {"-O3": "O1", "-O2": "O1", "-O1": "O0"}


def jacobian_at_level(code: str, name: str, flags) -> str:
    """code with its Jacobian function `name` at JACOBIAN_LEVEL[level of flags] (unchanged for a
    level not in it)."""
    return at_level(code, name, JACOBIAN_LEVEL[flags[0]]) if flags[0] in JACOBIAN_LEVEL else code


def at_level(code: str, name: str, level: str) -> str:
    """CasADi-generated `code` with the body of its function `name` compiled at optimisation `level`
    ("O0", "O1": GCC's optimize attribute; other compilers compile it as the rest). IEEE arithmetic
    as written at any level (FLAGS), so only the compile time and the speed change."""
    call = re.search(rf"int {name}\(const casadi_real\*\* arg[^{{]*\{{\s*return (casadi_f\d+)\(", code)
    body = f"static int {call.group(1)}(const casadi_real** arg" if call else None
    if body is None or code.count(body) != 1:
        raise ValueError(f"{name}: no generated function of that name in the code")
    return code.replace(body, f'#if defined(__GNUC__) && !defined(__clang__)\n__attribute__((optimize("{level}")))\n'
                              f"#endif\n{body}", 1)


def library_by_alias(what: str, source, label: str | None = "a compiled library", flags=FLAGS) -> Path:
    """library(source()) through an alias over `what` (a cheap description that determines the
    source, e.g. serialized functions and the template): a warm build skips generating the code
    (for the IDA driver of paper_3d, most of a warm build). source: a callable -> the C source;
    label: what is built, for the CompileNotice on a miss (None: a compile too short to announce)."""
    alias = alias_key("library", what, {}, flags)
    directory = cache_dir()
    if alias is not None:
        try:
            key = (directory / f"{alias}.alias").read_text().strip()
        except OSError:
            key = ""
        meta = _entry_meta(directory, key) if key.isalnum() else None
        if meta is not None:
            stats["hits"] += 1
            return directory / meta["library"]
    if label is not None:
        _notice(label)
    path = library(source(), flags)
    if alias is not None:
        _write_quietly(directory / f"{alias}.alias", path.name.split("-")[0])
    return path


def library(source: str, flags=FLAGS) -> Path:
    """The shared library of the C `source` (a complete translation unit) from the cache, compiled
    now on a miss (`flags`, FLAGS unless given; keyed like the DAE entries: code, compiler, flags,
    CasADi version), for callers that load it themselves (ctypes). RuntimeError if there is no
    compiler or it fails."""
    cc = _required_compiler()
    directory = cache_dir()
    key = entry_key(source, cc, flags)
    try:
        meta = _found_or_compiled(directory, key, source, cc[0], flags, [], lambda: _entry_meta(directory, key))
    except RuntimeError:
        stats["failures"] += 1
        raise
    return directory / meta["library"]


def _loaded_or_compiled(directory: Path, names: list[str], source: str, flags) -> tuple[dict, str]:
    """(the functions `names` of the entry of `source`, loaded or compiled now; its key)."""
    cc = _required_compiler()
    key = entry_key(source, cc, flags)
    return _found_or_compiled(directory, key, source, cc[0], flags, names, lambda: load(directory, key, names)), key


def _found_or_compiled(directory: Path, key: str, source: str, cc: str, flags, names, find):
    """find() -> the entry `key` (its functions, its manifest) or None; on None, compile it and find
    it. One process at a time compiles a key (_compile.exclusive): the others wait, then find it.
    RuntimeError if the compile fails or its library does not load."""
    found = find()
    if found is None:
        with exclusive(directory, key):
            found = find()                          # compiled by another while we waited
            if found is None:
                stats["compiles"] += 1
                error = compile_entry(directory, key, source, cc, flags, names)
                found = None if error else find()
                if found is None:
                    raise RuntimeError(error or f"the library compiled for entry {key} does not load")
    return found


def _write_quietly(path: Path, text: str):
    try:
        write_atomic(path, text.encode())
    except OSError:
        pass


def _vm(F: ca.Function, why: str) -> ca.Function:
    warnings.warn(f"{why}: the DAE runs on CasADi's virtual machine", RuntimeWarning, stacklevel=3)
    return F


def _load_alias(directory: Path, alias: str) -> dict[str, ca.Function] | None:
    try:
        key = (directory / f"{alias}.alias").read_text().strip()
    except OSError:
        return None
    return load(directory, key) if key.isalnum() else None


def _start_background(directory: Path, name: str, alias: str, serialized: str, opts: dict) -> bool:
    """Start the detached worker unless one runs for this alias; whether one now runs for it."""
    delay = _worker_delay()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        lock = _lock(directory / f"{alias}.lock")
        if lock is None:
            return True                     # another process compiles this entry right now
        fd, dae_path = tempfile.mkstemp(prefix=f".{alias}.", suffix=".dae", dir=directory)
        with os.fdopen(fd, "w") as fh:
            fh.write(serialized)
        job = {"directory": str(directory), "name": name, "alias": alias, "dae": dae_path,
               "opts": opts, "lock": str(lock)}
        job_path = directory / f".{alias}.{os.getpid()}.job"
        write_atomic(job_path, json.dumps(job, default=_jsonable).encode())
    except OSError as err:
        warnings.warn(f"cannot write the compile cache {directory} ({err}): the DAE runs on the "
                      "virtual machine", RuntimeWarning, stacklevel=3)
        return False
    stats["background"] += 1
    _spawn([sys.executable, "-I", "-S", "-c", _WORKER, str(job_path), str(os.getpid()), str(delay)])
    return True


def _worker_delay() -> float:
    """WORKER_DELAY, or $BLINDGRASP_COMPILE_DELAY [s] where set."""
    text = os.environ.get(DELAY_ENV)
    try:
        return WORKER_DELAY if text is None else float(text)
    except ValueError:
        raise ValueError(f"${DELAY_ENV} = {text!r}: expected a delay in seconds") from None


def _spawn(argv: list[str]):
    """Start the worker detached: its own process group (a Ctrl-C in the terminal does not reach
    it), at nice 19 from its first instruction (`nice`: its interpreter start does not compete with
    this run; it then drops to idle scheduling), but in this session, hence this scheduler
    autogroup, where its low priority counts (in a session of its own it would get a share equal
    to ours). It outlives this process; a long-lived one reaps it in `upgrade`."""
    nice = shutil.which("nice")
    argv = [nice, "-n", "19", *argv] if nice else argv
    devnull = [(os.POSIX_SPAWN_OPEN, 0, os.devnull, os.O_RDONLY, 0),
               (os.POSIX_SPAWN_OPEN, 1, os.devnull, os.O_WRONLY, 0), (os.POSIX_SPAWN_DUP2, 1, 2)]
    try:
        _children.append(os.posix_spawn(argv[0], argv, os.environ, file_actions=devnull, setpgroup=0))
    except (OSError, AttributeError):       # no posix_spawn: a shell puts it in the background
        subprocess.run(["/bin/sh", "-c", f"{shlex.join(argv)} </dev/null >/dev/null 2>&1 &"],
                       process_group=0, check=False)


def _reap():
    for pid in list(_children):
        try:
            if os.waitpid(pid, os.WNOHANG)[0]:
                _children.remove(pid)
        except ChildProcessError:
            _children.remove(pid)


def _lock(path: Path) -> Path | None:
    """Create the lock file (the path) unless a live one exists (None)."""
    for _ in range(2):
        try:
            os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            return path
        except FileExistsError:
            if _younger(path, LOCK_STALE):
                return None
            try:
                path.unlink()               # its compile died: take over
            except FileNotFoundError:
                pass
    return None


def _younger(path: Path, seconds: float) -> bool:
    try:
        return time.time() - path.stat().st_mtime < seconds
    except OSError:
        return False


# The worker lowers its priority first, then lets the run that started it finish (up to
# WORKER_DELAY: a command line run ends within it; a long-lived process gets its compile soon
# after), and only then imports casadi and this package (~0.3 s CPU) and compiles: on a machine
# with a free core the compile would otherwise still share its caches and memory with the run.
# $BLINDGRASP_COMPILE_DELAY replaces it, read at each start (the test suite sets 0 after importing this).
WORKER_DELAY = 3.0          # [s]
DELAY_ENV = "BLINDGRASP_COMPILE_DELAY"
_WORKER = """import os, sys, time
try:
    os.nice(19)
    os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
except (OSError, AttributeError):
    pass
end = time.monotonic() + float(sys.argv[3])
while os.getppid() == int(sys.argv[2]) and time.monotonic() < end:
    time.sleep(0.02)
import site
site.main()                 # started with -S: site-packages only now (8 ms instead of 23 ms at start)
from blindgrasp.solver.cache import _worker
_worker(sys.argv[1])
"""


def _worker(job_path: str):
    """The detached background compile: rebuild the integrator from the job, produce its entry."""
    job = json.loads(Path(job_path).read_text())
    directory = Path(job["directory"])
    try:
        dae = _dae_dict(ca.Function.deserialize(Path(job["dae"]).read_text()))
        F = ca.integrator(job["name"], "idas", dae, 0.0, [1.0], job["opts"])
    except Exception as err:                # nobody to tell but the next run: leave the reason
        _write_quietly(directory / f"{job['alias']}.failed", f"{type(err).__name__}: {err}\n")
        F = None
    try:
        if F is not None:
            produce(directory, F, job["alias"])
    except RuntimeError:
        pass                                # produce left the reason in <alias>.failed
    finally:
        for path in (job["dae"], job_path, job["lock"]):
            try:
                os.unlink(path)
            except OSError:
                pass

