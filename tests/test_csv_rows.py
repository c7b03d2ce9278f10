"""The result table's C number formatter (solver/csv_rows.py): the same bytes as Python's "%.15g"."""
from pathlib import Path

import numpy as np
import pytest

from blindgrasp.solver import cache, csv_rows, table
from blindgrasp.solver.result import Result


@pytest.fixture(scope="module")
def fast():
    csv_rows.formatter.cache_clear()          # built for this session's cache directory
    f = csv_rows.formatter()
    assert f is not None, "no C compiler: the formatter cannot be built"
    return f


def python_lines(block: np.ndarray) -> str:
    line = ",".join(["%.15g"] * block.shape[1]) + "\r\n"
    return (line * block.shape[0]) % tuple(block.ravel().tolist())


def test_every_kind_of_double_is_spelled_as_python_spells_it(fast):
    """Random bit patterns (subnormals, NaNs with either sign, every exponent), a run's kind of numbers
    (1e-10 .. 1e3), decimal grids, powers of ten and their neighbours (where the exponent estimate is
    off by one), ties at the 16th digit (decided exactly), signed zeros and infinities."""
    rng = np.random.default_rng(11)
    powers = 10.0 ** np.arange(-323, 309).astype(float)
    values = np.concatenate([
        rng.integers(0, 2**64, 100_000, dtype=np.uint64).view(np.float64),
        rng.standard_normal(100_000) * 10.0 ** rng.integers(-12, 4, 100_000),
        np.arange(-20_000, 20_001) * 0.02, np.arange(0, 1e5, 7.0),
        powers, np.nextafter(powers, 0), np.nextafter(powers, np.inf),
        [0.0, -0.0, np.inf, -np.inf, np.nan, -np.nan, 5e-324, 1.7976931348623157e308, 0.1, 1 / 3,
         1234567890123455.0, 1234567890123445.0, 999999999999999.5, 99999999999999.95, 1e-5, 1e-4, 1e15, 1e16]])
    block = values.reshape(1, -1)
    assert fast.rows(block).decode() == python_lines(block)
    for v in (0.0, -0.0, np.nan, -1.5e-7, 123456.789, 1e100):
        assert fast.rows(np.array([[v]])).decode() == "%.15g\r\n" % v


def test_a_table_written_in_c_equals_the_python_one(fast, tmp_path, monkeypatch):
    """write_csv's bytes with the C formatter and without it (no compiler), over several blocks."""
    rng = np.random.default_rng(5)
    n = table.CSV_BLOCK * 2 + 17
    t = np.linspace(0, 400, n)
    cols = {"time": t, "object.theta": 0.04 * np.sin(t), "f1": rng.standard_normal(n) * 1e-3,
            "tip1.mode": np.ones(n), "odd": np.where(rng.random(n) < 0.01, np.nan, rng.standard_normal(n))}
    result = Result(t, cols, "ok", "", {}, np.zeros(0))
    fast_path = table.write_csv(result, tmp_path / "c.csv", ["object.theta"])
    monkeypatch.setattr(csv_rows, "formatter", lambda: None)
    slow_path = table.write_csv(result, tmp_path / "py.csv", ["object.theta"])
    assert fast_path.read_bytes() == slow_path.read_bytes()


def test_the_formatter_is_compiled_into_the_cache(fast):
    """No helper is compiled outside the compile cache: the formatter's library is one of its entries."""
    assert Path(fast._lib._name).parent == cache.cache_dir()
