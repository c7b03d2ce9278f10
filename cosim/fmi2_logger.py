"""FMI 2 callback functions whose logger belongs to one instance (cosim/templates/fmi2_logger.c).

An FMI 2 FMU logs through fmi2CallbackLogger, a variadic C function that ctypes cannot receive.
fmpy's proxy formats the message in C but keeps one Python callback for the whole process (the last
one registered), so messages of one FMU reached another's log, and after that owner was freed the
next message crashed the process. Here the formatting function is compiled once into the compile
cache and each instance's Python callback rides in its componentEnvironment.
"""
from __future__ import annotations

import ctypes
import functools
from importlib import resources

from fmpy import calloc, free
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)

from blindgrasp.solver import cache


@functools.lru_cache(maxsize=1)
def _formatter():
    """(library, bg_fmi2_log as an fmi2CallbackLogger) of the compiled template, the library held
    with its function; None without a compiler."""
    try:
        lib = ctypes.CDLL(str(cache.library((resources.files(__package__) / "templates" / "fmi2_logger.c")
                                            .read_text())))
    except (RuntimeError, OSError):
        return None
    return lib, ctypes.cast(lib.bg_fmi2_log, fmi2CallbackLoggerTYPE)


def callbacks(log) -> tuple[fmi2CallbackFunctions, tuple]:
    """fmi2CallbackFunctions whose logger calls log(env, instance, status, category, message) with
    the formatted message (bytes) for this instance only, and the objects to keep alive as long as
    the instance lives. Without a C compiler: fmpy's process-wide proxy (the old behaviour)."""
    text_logger = fmi2CallbackLoggerTYPE(log)
    cb = fmi2CallbackFunctions()
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    formatter = _formatter()
    if formatter is not None:
        cb.logger = formatter[1]
        cb.componentEnvironment = ctypes.cast(text_logger, ctypes.c_void_p)
    else:
        from fmpy.logging import addLoggerProxy

        cb.logger = text_logger
        addLoggerProxy(ctypes.byref(cb))
    return cb, (text_logger, formatter)
