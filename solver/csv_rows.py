"""The result table's numbers as "%.15g" text in C (templates/csv_rows.c): the same bytes as Python's
`"%.15g" % v`, ~10x faster (paper_3d's 400 s table: 1.5e6 numbers, 0.85 s in Python).

The library is compiled once into the compile cache (solver/cache.py, `library_by_alias`); where
there is no C compiler, `formatter()` is None and the table is formatted in Python as before.
"""
from __future__ import annotations

import ctypes
import functools
from importlib import resources

import numpy as np

from . import cache

TEMPLATE = "csv_rows.c"


class Formatter:
    """bg_csv_rows over a block of rows: `rows(block)` -> the block's CSV lines as bytes."""

    def __init__(self, lib: ctypes.CDLL):
        self._lib = lib
        self._rows = lib.bg_csv_rows
        self._rows.restype = ctypes.c_long
        self._rows.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_long, ctypes.c_void_p]
        self.number_max = lib.bg_csv_number_max()
        self._buf = ctypes.create_string_buffer(1)

    def rows(self, block: np.ndarray) -> bytes:
        block = np.ascontiguousarray(block, dtype=np.float64)
        rows, cols = block.shape
        need = rows * (cols * self.number_max + 2)
        if len(self._buf) < need:
            self._buf = ctypes.create_string_buffer(need)
        n = self._rows(block.ctypes.data, rows, cols, self._buf)
        return ctypes.string_at(self._buf, n)


@functools.cache
def formatter() -> Formatter | None:
    """The compiled formatter (cached on disk), or None where it cannot be built (no compiler)."""
    source = (resources.files(__package__) / "templates" / TEMPLATE).read_text()
    try:
        path = cache.library_by_alias(source, lambda: source, None)      # ~0.2 s of gcc, once: not announced
        return Formatter(ctypes.CDLL(str(path)))
    except (RuntimeError, OSError):
        return None
