"""The sweep's table: one row per finished case, appended as cases finish, never lost.

    DIR/manifest.json       the sweep file (text and sha256), the resolved base scenario, the
                            package version, the columns and their units
    DIR/parts/*.parquet     the journal: one small Parquet file per finished case, written to a
                            temporary name and renamed (complete or absent, whatever kills the driver)
    DIR/results.parquet     the table: the journal gathered in case order once the sweep ends

`--resume` reads results.parquet and the journal: a case in either is finished and not run again.
Engine layer: pyarrow and files only.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

TABLE = "results.parquet"


def schema(axes: list[tuple[str, bool]], metrics: list[str], search: bool) -> pa.Schema:
    """case (text key), the axes (float64 if numeric, else the value as YAML text), group and step of
    a threshold search, outcome and reason, then the metrics (float64)."""
    fields = [pa.field("case", pa.string())]
    fields += [pa.field(label, pa.float64() if numeric else pa.string()) for label, numeric in axes]
    if search:
        fields += [pa.field("group", pa.int64()), pa.field("step", pa.int64())]
    fields += [pa.field("outcome", pa.string()), pa.field("reason", pa.string())]
    fields += [pa.field(m, pa.float64()) for m in metrics if m != "outcome"]
    return pa.schema(fields)


class Journal:
    """Append rows (one Parquet file each, atomically); read back what is finished; gather."""

    def __init__(self, out: Path, schema: pa.Schema, create: bool = True):
        self.out, self.schema = Path(out), schema
        self.parts = self.out / "parts"
        if create:
            self.parts.mkdir(parents=True, exist_ok=True)
        self._seq = len(list(self.parts.glob("*.parquet")))

    def finished(self) -> dict[str, dict]:
        """case key -> row of every case already in the table or the journal."""
        rows = {}
        for table in self._tables():
            for row in table.to_pylist():
                rows.setdefault(row["case"], row)
        return rows

    def _tables(self):
        if (self.out / TABLE).exists():
            yield pq.read_table(self.out / TABLE, schema=self.schema)
        for part in sorted(self.parts.glob("*.parquet")):
            yield pq.read_table(part, schema=self.schema)

    def append(self, row: dict):
        table = pa.Table.from_pylist([{k: row.get(k) for k in self.schema.names}], schema=self.schema)
        name = f"{self._seq:07d}-{os.getpid()}"
        self._seq += 1
        tmp = self.parts / f".{name}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, self.parts / f"{name}.parquet")

    def gather(self, order: list[str]) -> pa.Table:
        """results.parquet: every finished row once, in `order` (then any others), journal removed."""
        rows = self.finished()
        keys = [k for k in order if k in rows] + sorted(k for k in rows if k not in set(order))
        table = pa.Table.from_pylist([rows[k] for k in keys], schema=self.schema)
        tmp = self.out / f".{TABLE}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, self.out / TABLE)
        for part in self.parts.glob("*.parquet"):
            part.unlink()
        return table


def read(out) -> pa.Table:
    """The table of a sweep directory (results.parquet and any journal not yet gathered)."""
    out = Path(out)
    journal = Journal(out, _schema_of(read_manifest(out)), create=False)
    tables = list(journal._tables())
    if not tables:
        raise FileNotFoundError(f"{out}: no {TABLE} and no parts/*.parquet: nothing finished yet")
    return pa.concat_tables(tables)


def _schema_of(manifest: dict) -> pa.Schema:
    return pa.schema([pa.field(n, pa.string() if t == "string" else pa.int64() if t == "int64" else pa.float64())
                      for n, t in manifest["columns"]])


def write_manifest(out: Path, manifest: dict):
    tmp = Path(out) / ".manifest.json.tmp"
    tmp.write_text(json.dumps(manifest, indent=1, default=str) + "\n")
    os.replace(tmp, Path(out) / "manifest.json")


def read_manifest(out) -> dict:
    path = Path(out) / "manifest.json"
    if not path.exists():
        raise FileNotFoundError(f"{out}: no manifest.json: not a sweep directory")
    return json.loads(path.read_text())


def columns(schema: pa.Schema) -> list[tuple[str, str]]:
    return [(f.name, str(f.type).replace("double", "float64")) for f in schema]
