"""Publish one compile-cache entry: C source -> shared library + manifest, atomically.

An entry `<key>` is two files: the library `<key>-<sha16>.so` (named by its own content, so two
writers never publish different bytes under one name) and the manifest `<key>.json` (library file
name, its sha256, the function names). The manifest is written last: a reader that finds it finds a
complete library. Standard library only (the policy around it is solver/cache.py).
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

COMPILE_TIMEOUT = 600.0    # [s] a compile that hangs longer is a failure


@contextlib.contextmanager
def exclusive(directory: Path, key: str):
    """One process at a time compiles entry `key`: the others wait here, then find it (a sweep's
    workers, pytest-xdist's, that miss the same structure at once pay one compile, not one each).
    An flock: released when its holder ends, however it ends, so a dead compile blocks nobody. The
    holder removes the file before it lets go: whoever locked it meanwhile finds the entry, whoever
    comes later locks a new file and finds it too. Where the lock file cannot be written (a
    read-only cache) there is no lock: it only saves duplicate compiles."""
    path = directory / f".{key}.compiling"
    try:
        directory.mkdir(parents=True, exist_ok=True)
        lock = open(path, "w")
    except OSError:
        yield
        return
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            with contextlib.suppress(OSError):
                path.unlink()


def sha256_file(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def write_atomic(path: Path, data: bytes):
    """Write to a temporary file in the same directory, then rename: complete or absent."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def compile_entry(directory, key: str, source: str, cc: str, flags, functions) -> str | None:
    """Compile the C `source` into the entry `key` of `directory`; None on success, else the
    reason (the command and the compiler's message).

    The compile runs in a private directory on a fixed file name, so that the library's bytes
    depend on the code, the compiler and the flags only (the source's name is in its symbols)."""
    directory = Path(directory)
    work = Path(tempfile.mkdtemp(prefix=f".{key}.", dir=directory))
    try:
        (work / "entry.c").write_text(source)
        cmd = [cc, *flags, "entry.c", "-o", "entry.so", "-lm"]
        try:
            proc = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=COMPILE_TIMEOUT)
            error = None if proc.returncode == 0 else (proc.stderr.strip() or f"exit status {proc.returncode}")
            if error is None and not (work / "entry.so").is_file():
                error = "the compiler reported success but wrote no library"
        except (OSError, subprocess.TimeoutExpired) as err:
            error = str(err)
        if error is not None:
            return f"{' '.join(cmd)}: {error}"
        sha = sha256_file(work / "entry.so")
        library = f"{key}-{sha[:16]}.so"
        os.replace(work / "entry.so", directory / library)
        manifest = {"library": library, "sha256": sha, "functions": list(functions), "compiler": cc,
                    "flags": list(flags)}
        write_atomic(directory / f"{key}.json", json.dumps(manifest, indent=1).encode())
        return None
    except OSError as err:              # the cache directory vanished or is not writable
        return str(err)
    finally:
        shutil.rmtree(work, ignore_errors=True)
