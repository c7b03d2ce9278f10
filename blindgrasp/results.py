"""Result files: the table's writers and readers live in the solver layer (solver/table.py) so
that Result.to_csv / to_parquet can write them; these are the names the tests, benches and
examples read a results file by. read_table(path) reads results.csv or results.parquet alike."""
from blindgrasp.solver.table import (BALANCES, COLUMN_SETS, CSV_BLOCK, DIAGNOSTICS, DIAGNOSTICS_3D, FORMATS, column_order,
                                     read_csv, read_table, read_units, select_columns, units_path, write_csv)

__all__ = ["BALANCES", "COLUMN_SETS", "CSV_BLOCK", "DIAGNOSTICS", "DIAGNOSTICS_3D", "FORMATS", "column_order",
           "read_csv", "read_table", "read_units", "select_columns", "units_path", "write_csv"]
