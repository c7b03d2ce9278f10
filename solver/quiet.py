"""C-level stderr held back around a call into CasADi's IDAS.

CasADi's IDAS prints SUNDIALS' messages and, when a call fails, the function with all its inputs
(hundreds of numbers) straight to file descriptor 2, beside our one-line verdict. The failure itself
arrives as the exception, which the caller turns into a message naming the time and the reason; what
was printed goes to a scratch file (shown as it comes with BLINDGRASP_DEBUG=1). Two dup2 calls per
call held (about 1 us each): cheap beside an IDAS step.
"""
from __future__ import annotations

import contextlib
import os
import sys
import tempfile

_fds: tuple[int, object] | None = None     # (a duplicate of the real fd 2, the scratch file)
KEEP = 1 << 20                             # [bytes] the scratch file is emptied beyond this


@contextlib.contextmanager
def held_stderr():
    """Run the block with fd 2 on the scratch file."""
    global _fds
    if os.environ.get("BLINDGRASP_DEBUG"):
        yield
        return
    try:
        if _fds is None:
            _fds = (os.dup(2), tempfile.TemporaryFile())
        sys.stderr.flush()
    except (OSError, ValueError):          # no fd 2 (an embedding without one): nothing to hold
        yield
        return
    saved, scratch = _fds
    os.dup2(scratch.fileno(), 2)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        if scratch.tell() > KEEP:
            scratch.seek(0)
            scratch.truncate()
