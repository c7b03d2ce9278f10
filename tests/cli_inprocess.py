"""`blindgrasp ARGS` run in the test's own process: the exit status, stdout and stderr the command
gives, without a new interpreter and its imports for every call (0.3-0.5 s of CPU each; the suite
makes dozens). What only a real process shows (the console script, `python -m`, the background
compile outliving the command, output the C libraries write to file descriptor 2) stays tested
with subprocesses elsewhere (test_cli.py, test_cache.py, test_scenario_files.py's console script).
"""
from __future__ import annotations

import contextlib
import io
import os
import subprocess
import warnings

from blindgrasp.cli import main


def blindgrasp(*args, env: dict[str, str] | None = None, cwd=None) -> subprocess.CompletedProcess:
    """main(ARGS) with stdout and stderr captured; `env` entries set (and restored) around it."""
    argv = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    saved = {k: os.environ.get(k) for k in (env or {})}
    here = os.getcwd()
    try:
        os.environ.update(env or {})
        if cwd is not None:
            os.chdir(cwd)
        # catch_warnings: main() routes warnings to its one-line form (showwarning), restored after
        with warnings.catch_warnings(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as stop:                    # argparse: --help, or bad arguments (2)
                code = stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 2)
    finally:
        os.chdir(here)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return subprocess.CompletedProcess(["blindgrasp", *argv], code, out.getvalue(), err.getvalue())
