"""The result table. CSV follows the FMI cross-check convention: time first, quoted headers; the
unit of every column goes into a JSON sidecar beside it (results.csv -> results.units.json).
Parquet holds the same columns and values (float64, the units in each field's metadata).

Which columns (COLUMN_SETS): `paper` (the default) the states, the paper's quantities and the
balances of eq. (17); `states` the states; `variables` every variable, each connected variable
once (FlatSystem.aliases: the side whose component defines it; the sidecar lists the others as
`aliases`); `all` every variable, both sides of every connection."""
from __future__ import annotations

import csv
import json
import time as _time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import csv_rows, events
from .diagnostics3d import PANELS_3D, UNITS_3D, has_3d_diagnostics
from .files import atomic_path, write_text

# The paper's analysis quantities, in this order after the states (names fixed by the issue).
DIAGNOSTICS = ["theta", "dY", "delta_f1", "delta_f2", "delta_lambda1", "delta_lambda2", "delta_M",
               "delta_N1", "delta_N2", "S", "f1", "f2", "lambda1", "lambda2", "W",
               "passivity_residual", "friction_ratio1", "friction_ratio2"]
# A 3-D run's (solver/diagnostics3d.py): as its Fig. 6/7 panels list them, then the others.
DIAGNOSTICS_3D = list(dict.fromkeys([c for _, cols, _ in PANELS_3D for c in cols] + list(UNITS_3D)
                                    + ["passivity_residual"]))


# The integrated balances of eq. (17) beside the paper's quantities (passivity_residual is one).
BALANCES = ["E", "work_in", "dissipated", "damping_work"]
COLUMN_SETS = {
    "paper": "time, the states, the paper's quantities, the balances (E, work_in, dissipated, damping_work), "
             "event, each tip's contact mode",
    "states": "time, the states, event",
    "variables": "every variable, each connected variable once (the others: `aliases`)",
    "all": "every variable, both sides of every connection",
}
FORMATS = {"csv": ".csv", "parquet": ".parquet"}

CSV_BLOCK = 2000    # rows formatted at once (bounded memory for long runs)


def column_order(result, state_names: list[str]) -> list[str]:
    """time, the states, the paper's quantities, `event` (a run with switches), the rest by name."""
    cols = result.columns
    diagnostics = DIAGNOSTICS_3D if has_3d_diagnostics(cols) else DIAGNOSTICS
    first = ["time"] + [n for n in state_names if n in cols] + [n for n in diagnostics if n in cols]
    first += ["event"] if events.has_rows(result) else []
    return first + sorted(n for n in cols if n not in first)


def check_choice(value: str, choices, what: str) -> str:
    """value, if it is one of choices; else a ValueError naming what and the choices."""
    if value not in choices:
        raise ValueError(f"{what} {value!r}: expected one of {', '.join(choices)}")
    return value


def select_columns(result, columns: str = "paper") -> list[str]:
    """The names COLUMN_SETS[columns] writes, in column_order. A result that records outputs only
    (a co-simulation without every plant state: info["outputs"]) keeps them in `paper`."""
    check_choice(columns, COLUMN_SETS, "columns")
    names = column_order(result, result.info.get("states", []))
    if columns == "all":
        return names
    if columns == "variables":
        have = set(names)
        aliases = {a for a, o in result.info.get("aliases", {}).items() if o.lstrip("-") in have}
        return [n for n in names if n not in aliases]
    keep = {"time", "event", *result.info.get("states", [])}
    if columns == "paper":
        keep |= {*DIAGNOSTICS, *DIAGNOSTICS_3D, *BALANCES, *result.info.get("outputs", [])}
        keep |= {f"{tip}.mode" for tip in result.info.get("tips", [])}
    return [n for n in names if n in keep]


def dropped_aliases(result, names) -> dict[str, str]:
    """Connected variables not among `names` whose owner is: alias -> owner ('-owner': negated)."""
    written = set(names)
    return {a: o for a, o in result.info.get("aliases", {}).items() if a not in written and o.lstrip("-") in written}


def table_data(result, names) -> np.ndarray:
    """The rows (samples and event rows, solver/events.py) of the columns `names`, as float64."""
    cols = events.table(result)
    return np.column_stack([np.asarray(cols[n], float) for n in names]) if len(result.time) \
        else np.zeros((0, len(names)))


def write_csv(result, path: str | Path, state_names: list[str], names: list[str] | None = None,
              number: str | Sequence[str] = "%.15g"):
    """Write the columns `names` (default: every column, column_order): a quoted header line, then
    one line of values per sample (`number`: %.15g; %r, the shortest text that reads back every bit;
    or one format per column, e.g. %d for an FMU's integers), and, for a run with modes, two per
    switch (just before and after it, solver/events.py) in time order."""
    names = column_order(result, state_names) if names is None else names
    data = table_data(result, names)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = ",".join('"' + n.replace('"', '""') + '"' for n in names)
    # One %-format over a block of rows: C-level formatting, 3-4x faster than csv.writer row by
    # row; same text as before up to the float spelling ("6" for "6.0"), the same numbers read back.
    # The default %.15g in C where a compiler is (solver/csv_rows.py: the same bytes, ~10x faster).
    line = ",".join([number] * len(names) if isinstance(number, str) else list(number)) + "\r\n"
    fast = csv_rows.formatter() if number == "%.15g" and names else None
    with path.open("w", newline="") as fh:
        fh.write(header + "\r\n")
        fh.flush()
        for k in range(0, data.shape[0], CSV_BLOCK):
            block = data[k:k + CSV_BLOCK]
            if fast is not None:
                fh.buffer.write(fast.rows(block))
            else:
                fh.write((line * block.shape[0]) % tuple(block.ravel().tolist()))
    return path


def write_parquet(result, path: str | Path, names: list[str], units: dict[str, str | None]):
    """The columns `names` as a Parquet file: float64 columns (the values bit for bit), each field's
    metadata {unit}; zstd with byte-stream-split floats (a run's smooth columns compress well)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = table_data(result, names)
    fields = [pa.field(n, pa.float64(), metadata={"unit": units.get(n) or ""}) for n in names]
    table = pa.table([pa.array(data[:, k]) for k in range(len(names))], schema=pa.schema(fields))
    pq.write_table(table, path, compression="zstd", use_dictionary=False, use_byte_stream_split=True)
    return Path(path)


def read_table(path) -> dict[str, np.ndarray]:
    """results.csv or results.parquet (by the suffix) -> name -> column, in the file's order."""
    if Path(path).suffix == ".parquet":
        import pyarrow.parquet as pq
        table = pq.read_table(path)
        return {n: table.column(n).to_numpy() for n in table.column_names}
    return read_csv(path)


def read_units(path) -> dict[str, str | None]:
    """name -> unit of a results file, from its sidecar (results.units.json)."""
    return json.loads(units_path(path).read_text())["units"]


def read_csv(path) -> dict[str, np.ndarray]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh, quoting=csv.QUOTE_NONNUMERIC))
    names = rows[0]
    data = np.array(rows[1:], float).reshape(-1, len(names))
    return {n: data[:, k] for k, n in enumerate(names)}


def units_path(csv_path: str | Path) -> Path:
    """results.csv (or results.parquet) -> results.units.json"""
    p = Path(csv_path)
    return p.with_name(p.stem + ".units.json")


def write_table(result, path: str | Path, columns: str = "paper", format: str = "csv") -> Path:
    """The result table (csv | parquet) with the columns COLUMN_SETS[columns] and its units sidecar,
    each written atomically; records stats["write_time"]."""
    check_choice(columns, COLUMN_SETS, "columns")
    check_choice(format, FORMATS, "format")
    t0 = _time.perf_counter()
    path = Path(path)
    states = result.info.get("states", [])
    units = result.info.get("units", {})
    names = select_columns(result, columns)
    with atomic_path(path) as tmp:
        if format == "csv":
            write_csv(result, tmp, states, names)
        else:
            write_parquet(result, tmp, names, units)
    described = {"event": events.EVENT_DESCRIPTION, **result.info.get("conventions", {})}
    sidecar = {"file": path.name, "columns": columns, "units": {n: units.get(n) for n in names},
               "note": "SI units; '1' marks a dimensionless quantity",
               "descriptions": {n: text for n, text in described.items() if n in names}}
    aliases = dropped_aliases(result, names)
    if aliases:
        sidecar["aliases"] = aliases
        sidecar["aliases_note"] = ("a connected variable not written -> the one holding its value (the side "
                                   "whose component defines it); '-name': the negated flow of the other side")
    write_text(units_path(path), json.dumps(sidecar, indent=1) + "\n")
    result.stats["write_time"] = result.stats.get("write_time", 0.0) + _time.perf_counter() - t0
    return path
