"""The result table. CSV follows the FMI cross-check convention: time first, quoted headers; the
unit of every column goes into a JSON sidecar beside it (results.csv -> results.units.json)."""
from __future__ import annotations

import csv
import json
import time as _time
from pathlib import Path

import numpy as np

from . import events
from .diagnostics3d import PANELS_3D, UNITS_3D, has_3d_diagnostics
from .files import atomic_path, write_text
from .simulate import Result

# The paper's analysis quantities, in this order after the states (names fixed by the issue).
DIAGNOSTICS = ["theta", "dY", "delta_f1", "delta_f2", "delta_lambda1", "delta_lambda2", "delta_M",
               "delta_N1", "delta_N2", "S", "f1", "f2", "lambda1", "lambda2", "W",
               "passivity_residual", "friction_ratio1", "friction_ratio2"]
# A 3-D run's (solver/diagnostics3d.py): as its Fig. 6/7 panels list them, then the others.
DIAGNOSTICS_3D = list(dict.fromkeys([c for _, cols, _ in PANELS_3D for c in cols] + list(UNITS_3D)
                                    + ["passivity_residual"]))


CSV_BLOCK = 2000    # rows formatted at once (bounded memory for long runs)


def column_order(result: Result, state_names: list[str]) -> list[str]:
    """time, the states, the paper's quantities, `event` (a run with switches), the rest by name."""
    cols = result.columns
    diagnostics = DIAGNOSTICS_3D if has_3d_diagnostics(cols) else DIAGNOSTICS
    first = ["time"] + [n for n in state_names if n in cols] + [n for n in diagnostics if n in cols]
    first += ["event"] if events.has_rows(result) else []
    return first + sorted(n for n in cols if n not in first)


def write_csv(result: Result, path: str | Path, state_names: list[str]):
    """Write every column: a quoted header line, then one line of %.15g values per sample, and, for
    a run with modes, two per switch (just before and after it, solver/events.py) in time order."""
    names = column_order(result, state_names)
    cols = events.table(result)
    data = np.column_stack([np.asarray(cols[n], float) for n in names]) if len(result.time) \
        else np.zeros((0, len(names)))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = ",".join('"' + n.replace('"', '""') + '"' for n in names)
    # One %-format over a block of rows: C-level formatting, 3-4x faster than csv.writer row by
    # row; same text as before up to the float spelling ("6" for "6.0"), the same numbers read back.
    line = ",".join(["%.15g"] * len(names)) + "\r\n"
    with path.open("w", newline="") as fh:
        fh.write(header + "\r\n")
        for k in range(0, data.shape[0], CSV_BLOCK):
            block = data[k:k + CSV_BLOCK]
            fh.write((line * block.shape[0]) % tuple(block.ravel().tolist()))
    return path


def read_csv(path) -> dict[str, np.ndarray]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh, quoting=csv.QUOTE_NONNUMERIC))
    names = rows[0]
    data = np.array(rows[1:], float).reshape(-1, len(names))
    return {n: data[:, k] for k, n in enumerate(names)}


def units_path(csv_path: str | Path) -> Path:
    """results.csv -> results.units.json"""
    p = Path(csv_path)
    return p.with_name(p.stem + ".units.json")


def write_table(result: Result, path: str | Path) -> Path:
    """results.csv and its units sidecar, each written atomically; records stats["write_time"]."""
    t0 = _time.perf_counter()
    path = Path(path)
    states = result.info.get("states", [])
    units = result.info.get("units", {})
    names = column_order(result, states)
    with atomic_path(path) as tmp:
        write_csv(result, tmp, states)
    described = {"event": events.EVENT_DESCRIPTION, **result.info.get("conventions", {})}
    sidecar = {"file": path.name, "units": {n: units.get(n) for n in names},
               "note": "SI units; '1' marks a dimensionless quantity",
               "descriptions": {n: text for n, text in described.items() if n in names}}
    write_text(units_path(path), json.dumps(sidecar, indent=1) + "\n")
    result.stats["write_time"] = result.stats.get("write_time", 0.0) + _time.perf_counter() - t0
    return path
