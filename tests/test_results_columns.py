"""Results a user can open: which columns the table holds (--columns paper | states | variables |
all), each connected variable once with its aliases in the units file, and the same table as
Parquet (--format parquet) reading back equal to the CSV to the last digit printed."""
import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from blindgrasp import cli
from blindgrasp.report import write_outputs
from blindgrasp.results import (BALANCES, COLUMN_SETS, DIAGNOSTICS, FORMATS, read_csv, read_table, read_units,
                                select_columns)
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from cli_inprocess import blindgrasp

SETS = ["simulation.stop_time=0.2", "solver.jit=false"]
printed = np.vectorize(lambda v: float(format(v, ".15g")))        # a value as results.csv spells it


@pytest.fixture(scope="module")
def run(scenario_dir):
    scenario = Scenario.load(scenario_dir / "paper_2d.yaml", SETS)
    prepared = prepare(scenario)
    return scenario, prepared, prepared.simulate()


def owner_value(result, owner: str) -> np.ndarray:
    """The value an alias holds: its owner's column, negated for a flow ('-name')."""
    return -result[owner[1:]] if owner.startswith("-") else result[owner]


def test_the_choices_are_the_tables(run):
    assert cli.COLUMNS == tuple(COLUMN_SETS) and cli.FORMATS == tuple(FORMATS)
    _, _, result = run
    with pytest.raises(ValueError, match="columns 'every': expected one of paper, states, variables, all"):
        select_columns(result, "every")


def test_default_columns_are_the_states_and_the_papers_quantities(run, tmp_path):
    _, prepared, result = run
    flat = prepared.flat
    names = list(read_csv(result.to_csv(tmp_path / "results.csv")))
    assert names == select_columns(result, "paper")
    assert names[:1 + len(flat.x_names)] == ["time", *flat.x_names]          # time, then every state
    assert set(DIAGNOSTICS) | set(BALANCES) <= set(names)                     # the paper's quantities, eq. 17
    assert {"tip1.mode", "tip2.mode"} <= set(names)                           # the contacts' modes
    ports = {n for c in flat.components.values() for port in c.ports.values() for n in result.columns
             if n.startswith(port.path + ".")}
    assert ports and not ports & set(names)                                   # no port variable, no side twice
    assert read_units(tmp_path / "results.csv") == {n: prepared.units[n] for n in names}
    states = list(read_csv(result.to_csv(tmp_path / "states.csv", columns="states")))
    assert states == ["time", *flat.x_names]


def test_variables_write_each_connected_variable_once_and_name_the_others(run, tmp_path):
    _, prepared, result = run
    aliases = prepared.flat.aliases
    path = result.to_csv(tmp_path / "results.csv", columns="variables")
    cols, sidecar = read_csv(path), json.loads((tmp_path / "results.units.json").read_text())
    assert sidecar["columns"] == "variables" and sidecar["aliases"] == aliases     # every one named
    assert sidecar["aliases"]["tip1.frame_a.r[1]"] == "finger1.tip.r[1]"           # the finger defines its tip
    assert sidecar["aliases"]["finger1.tip.f[1]"] == "-tip1.frame_a.f[1]"          # the tip's force, negated
    assert not set(aliases) & set(cols) and {o.lstrip("-") for o in aliases.values()} <= set(cols)
    for alias, owner in aliases.items():             # the value dropped is the one written, bit for bit
        assert np.array_equal(result[alias], owner_value(result, owner)), alias
    everything = [n for n in result.columns if n not in aliases]
    assert sorted(cols) == sorted(everything)        # nothing else dropped: every variable once


def test_all_holds_both_sides_of_every_connection(run, tmp_path):
    _, prepared, result = run
    sets = {c: select_columns(result, c) for c in COLUMN_SETS}
    assert set(sets["states"]) <= set(sets["paper"]) <= set(sets["variables"]) <= set(sets["all"])
    cols = read_csv(result.to_csv(tmp_path / "results.csv", columns="all"))
    assert sorted(cols) == sorted(result.columns) and list(cols) == sets["all"]
    assert "aliases" not in json.loads((tmp_path / "results.units.json").read_text())
    for alias, owner in prepared.flat.aliases.items():
        assert alias in cols and owner.lstrip("-") in cols
        sign = -1.0 if owner.startswith("-") else 1.0
        assert np.array_equal(cols[alias], sign * cols[owner.lstrip("-")]), alias


@pytest.mark.parametrize("columns", ["paper", "all"])
def test_parquet_reads_back_as_the_csv_to_the_printed_digit(run, tmp_path, columns):
    _, _, result = run
    csv_path = result.to_csv(tmp_path / "c" / "results.csv", columns=columns)
    pq_path = result.to_parquet(tmp_path / "p" / "results.parquet", columns=columns)
    a, b = read_table(csv_path), read_table(pq_path)
    assert list(a) == list(b) and len(a["time"]) == len(result.time)
    for name in a:
        assert np.array_equal(printed(b[name]), a[name], equal_nan=True), name
        assert np.array_equal(b[name], np.asarray(result[name], float), equal_nan=True), name   # unrounded
    units = read_units(csv_path)
    assert read_units(pq_path) == units
    schema = pq.read_schema(pq_path)
    assert {f.name: f.metadata[b"unit"].decode() for f in schema} == {n: u or "" for n, u in units.items()}


def test_parquet_holds_the_event_rows(scenario_dir, tmp_path):
    """A run that switches: the switch rows (event 1, 2) are in the Parquet table as in the CSV."""
    scenario = Scenario.load(scenario_dir / "paper_2d.yaml", ["components.object.M=1", "simulation.stop_time=0.5",
                                                             "solver.jit=false"])
    prepared = prepare(scenario)
    result = prepared.simulate()
    a = read_table(result.to_csv(tmp_path / "results.csv"))
    b = read_table(result.to_parquet(tmp_path / "results.parquet"))
    assert list(b["event"][-2:]) == [1, 2] and np.array_equal(printed(b["time"]), a["time"])
    assert np.array_equal(printed(b["tip2.separated"]), a["tip2.separated"])


def test_scenario_output_section_and_the_command_line(run, tmp_path):
    scenario, prepared, result = run
    staged = Scenario.load(scenario.source, [*SETS, "output.columns=states", "output.format=parquet"])
    summary, written = write_outputs(prepared, staged, result, tmp_path)
    assert [p.name for p in written[:2]] == ["results.parquet", "results.units.json"]
    assert list(read_table(tmp_path / "results.parquet")) == ["time", *prepared.flat.x_names]
    summary, written = write_outputs(prepared, staged, result, tmp_path, columns="paper", fmt="csv")   # flags win
    assert written[0].name == "results.csv" and summary["removed"] == ["results.parquet"]
    assert not (tmp_path / "results.parquet").exists()


def cli_run(scenario_dir, out, *args):
    return blindgrasp("run", scenario_dir / "paper_2d.yaml", "-o", out, *args)


@pytest.mark.parametrize("option, value, choices", [
    ("--columns", "every", "'paper', 'states', 'variables', 'all'"),
    ("--format", "xlsx", "'csv', 'parquet'")])
def test_a_bad_table_option_is_refused(scenario_dir, tmp_path, option, value, choices):
    p = cli_run(scenario_dir, tmp_path / "out", option, value)
    assert p.returncode == 2 and not (tmp_path / "out").exists()
    assert f"argument {option}: invalid choice: '{value}' (choose from {choices})" in p.stderr
    p = cli_run(scenario_dir, tmp_path / "out", "--set", f"output.{option[2:]}={value}")
    assert p.returncode == 2 and f"output.{option[2:]} (from --set output.{option[2:]}={value})" in p.stderr
    assert "Traceback" not in p.stderr


def test_run_writes_parquet(scenario_dir, tmp_path):
    p = cli_run(scenario_dir, tmp_path, "--format", "parquet", "--columns", "variables", *[
        a for s in SETS for a in ("--set", s)])
    assert p.returncode == 1, p.stdout + p.stderr                            # 0.2 s: not settled
    files = {f.name for f in tmp_path.iterdir()}
    assert files == {"results.parquet", "results.units.json", "summary.json", "scenario.yaml"}
    assert json.loads((tmp_path / "summary.json").read_text())["files"][0] == "results.parquet"
    cols = read_table(tmp_path / "results.parquet")
    assert "finger1.tip.r[1]" in cols and "tip1.frame_a.r[1]" not in cols and cols["time"][-1] == 0.2


def test_the_aliases_of_a_3d_grasp_hold_the_same_value(scenario_dir):
    """paper_3d's connections (Frame3D: r, R's 9 entries, v, w, a, dw as potentials, f and t as
    flows; the joint signals): each alias evaluates to its owner (negated for a flow) at any point
    (x, z, p), bit for bit, because flattening gives both the one expression."""
    flat = Scenario.load(scenario_dir / "paper_3d.yaml").problem().build().flatten()
    aliases = flat.aliases
    assert aliases["tip1.frame_a.R[9]"] == "finger1.tip.R[9]" and aliases["tip2.frame_b.r[3]"] == "object.surface2.r[3]"
    assert aliases["object.surface1.f[2]"] == "-tip1.frame_b.f[2]" and len(aliases) == 135
    rng = np.random.default_rng(3)
    point = [rng.normal(size=v.numel()) for v in (flat.x, flat.z, flat.p)]
    value = np.array(flat.function("aliases", [flat.expr(a) for a in aliases])(*point)).ravel()
    owner = np.array(flat.function("owners", [(-1 if o[0] == "-" else 1) * flat.expr(o.lstrip("-"))
                                              for o in aliases.values()])(*point)).ravel()
    assert np.array_equal(value, owner)
