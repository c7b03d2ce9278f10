"""System files (issue 17, item 1): a YAML file whose only section is `cosimulation:` runs any FMUs
from the command line, `validate` and `show` describe it, and bad input is one clear line.

The FMUs are the tests' own (tests/tiny_fmus.py): the two-mass oscillator split into `mass` (x, v;
input F; parameters m, k) and `coupler` (x2; input x1; output F = kc (x2 - x1), direct
feedthrough), and the Model Exchange bouncing ball (DefaultExperiment stopTime 3 s, stepSize 0.01 s).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from blindgrasp.cli import main
from blindgrasp.cosim import GaussSeidel, SlaveSpec, System, fmu_slave
from blindgrasp.solver.table import read_csv
from blindgrasp.system_file import system_from_mapping
from tiny_fmus import build

REPO = Path(__file__).resolve().parent.parent
K1, KC = 2.0, 0.25           # mass 1's spring (a parameter given) and the coupling spring
X0 = 0.5                     # mass 1's start position (a start value given)
H, T_END = 1e-3, 1.0

OSCILLATOR = f"""\
# two FMUs of the tests: mass 1 and mass 2 with the coupling spring
cosimulation:
  slaves:
    m1: {{fmu: mass.fmu, parameters: {{k: {K1}}}, start: {{x: {X0}}}}}
    m2: {{fmu: coupler.fmu, parameters: {{kc: {KC}}}}}
  connections: [[m1.x, m2.x1], [m2.F, m1.F]]
  step: {H}
  stop_time: {T_END}
  algorithm: gauss-seidel
  order: [m1, m2]
"""


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("system_fmus")
    return {m: build(d, m, 2) for m in ("mass", "coupler", "ball")}


def system_dir(tmp_path, fmus, text=OSCILLATOR, name="system.yaml"):
    """A folder with the FMUs as mass.fmu, coupler.fmu, ball.fmu and the system file."""
    for m, p in fmus.items():
        target = tmp_path / f"{m}.fmu"
        if not target.exists():
            target.symlink_to(p)
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def api_run(fmus, h=H, t_end=T_END, k1=K1):
    """The same system through the Python API (fmu_slave and GaussSeidel), columns named slave.variable."""
    m1 = fmu_slave(fmus["mass"], "m1", parameters={"k": k1}, start={"x": X0})
    m2 = fmu_slave(fmus["coupler"], "m2", parameters={"kc": KC})
    record = {p: p for p in ("m1.x", "m1.v", "m2.x2", "m2.F")}
    r = GaussSeidel([m1, m2], [("m1.x", "m2.x1"), ("m2.F", "m1.F")], h, record=record).run(t_end)
    assert r.ok, r.message
    return r


def exact(t, k1=K1):
    """x1, x2 of m x1'' = -k1 x1 + kc (x2 - x1), m x2'' = -k2 x2 - kc (x2 - x1) (m = k2 = 1) from
    x1 = X0, at rest: the matrix exponential of the linear ODE."""
    A = np.array([[0, 1, 0, 0], [-k1 - KC, 0, KC, 0], [0, 0, 0, 1], [KC, 0, -1 - KC, 0]], float)
    y = np.array([expm(A * tk) @ [X0, 0, 0, 0] for tk in t])
    return y[:, 0], y[:, 2]


def run_cli(*argv):
    return main([str(a) for a in argv])


# -- running -----------------------------------------------------------------------------------
def test_system_file_runs_from_the_cli_as_the_python_api(tmp_path, fmus, capsys):
    """results.csv of `blindgrasp cosim SYSTEM.yaml` is the Python API's run of the same system to
    the last bit (each value as the shortest text that reads back), in the FMI cross-check layout: "time" first, quoted names."""
    path = system_dir(tmp_path, fmus)
    assert run_cli("cosim", path, "-o", tmp_path / "out", "-q") == 0
    assert "COMPLETED" in capsys.readouterr().out
    header = (tmp_path / "out" / "results.csv").read_text().splitlines()[0]
    assert header == '"time","m1.x","m1.v","m2.x2","m2.F"'
    cols = read_csv(tmp_path / "out" / "results.csv")
    ref = api_run(fmus)
    assert list(cols) == ["time", "m1.x", "m1.v", "m2.x2", "m2.F"] == list(ref.columns)
    for name, values in ref.columns.items():
        assert np.array_equal(cols[name], values), name
    units = json.loads((tmp_path / "out" / "results.units.json").read_text())["units"]
    assert units == {"time": "s", "m1.x": "m", "m1.v": "m/s", "m2.x2": "m", "m2.F": "N"}


def test_parameters_and_start_values_arrive(fmus):
    """The run follows the oscillator with k1 = 2 and x1(0) = 0.5 (not the FMU's k = 1, x = 1). The
    coupling force held over a step is off by about kc |dx1/dt| h / 2 = 0.25 * 0.74 * 5e-4 = 9e-5 N;
    a force error of that size moves the unit masses by about 9e-5 t^2 / 2 = 5e-5 m in 1 s (measured
    2.1e-5 m); the bound 1e-4 is twice the estimate and a thousandth of what k1 = 1 changes (0.18 m).
    The error is first order in h (the ratio at 2h is 2.0, measured)."""
    r = api_run(fmus)
    x1, x2 = exact(r.time)
    assert r["m1.x"][0] == X0 and r["m2.F"][0] == KC * (0.0 - X0)
    err = max(np.abs(r["m1.x"] - x1).max(), np.abs(r["m2.x2"] - x2).max())
    assert err < 1e-4
    assert np.abs(exact(r.time, k1=1.0)[0] - x1).max() > 0.1
    r2 = api_run(fmus, h=2 * H)
    x1, x2 = exact(r2.time)
    assert 1.8 < max(np.abs(r2["m1.x"] - x1).max(), np.abs(r2["m2.x2"] - x2).max()) / err < 2.2


def test_cli_subprocess_equals_the_in_process_run(tmp_path, fmus):
    """`python -m blindgrasp cosim` (a fresh interpreter) writes the same results.csv, byte for byte."""
    path = system_dir(tmp_path, fmus)
    assert run_cli("cosim", path, "-o", tmp_path / "a", "-q") == 0
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    p = subprocess.run([sys.executable, "-m", "blindgrasp", "cosim", str(path), "-o", str(tmp_path / "b"), "-q"],
                       capture_output=True, text=True, env=env, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "m1 (FMI 2.0 CS): 1000 doStep calls" in p.stdout
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()


def test_summary_has_status_steps_and_slave_counts_and_no_grasp_verdict(tmp_path, fmus):
    path = system_dir(tmp_path, fmus)
    assert run_cli("cosim", path, "-o", tmp_path / "out", "-q") == 0
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["status"] == "completed" and s["message"] == ""
    assert s["time"] == {"start": 0.0, "stop": T_END, "reached": T_END}
    assert s["steps"] == 1000 and s["step"] == H
    for name in ("m1", "m2"):
        d = s["slaves"][name]
        assert d["do_step_calls"] == 1000 and d["do_step_time"] > 0
        assert d["fmi_version"] == "2.0" and d["interface"] == "cs"
    grasp = {"outcome", "reason", "contact_kept", "min_normal_force", "settled", "settling_time", "friction",
             "max_friction_ratio", "verdict"}
    assert not grasp & set(s), grasp & set(s)
    assert set(s["files"]) == {"results.csv", "results.units.json", "system.yaml", "summary.json"}


def test_the_resolved_system_file_runs_again_to_the_same_results(tmp_path, fmus):
    """DIR/system.yaml has every default filled in and absolute FMU paths: run from elsewhere, it
    gives the same results.csv."""
    text = OSCILLATOR.replace("  order: [m1, m2]\n", "").replace("  algorithm: gauss-seidel\n", "")
    path = system_dir(tmp_path, fmus, text)
    assert run_cli("cosim", path, "-o", tmp_path / "a", "-q") == 0
    resolved = (tmp_path / "a" / "system.yaml").read_text()
    for entry in ("order: [m1, m2]", "algorithm: gauss-seidel", "start_time: 0.0", "record: [m1.x, m1.v, m2.x2, m2.F]"):
        assert entry in resolved
    again = tmp_path / "elsewhere" / "system.yaml"
    again.parent.mkdir()
    again.write_text(resolved)
    assert run_cli("cosim", again, "-o", tmp_path / "b", "-q") == 0
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()


def test_defaults_from_the_default_experiment_and_a_model_exchange_fmu(tmp_path, fmus):
    """No step, no stop time: the ball's DefaultExperiment (0.01 s, 3 s); it has Model Exchange
    only, so it runs through CVode; record names one output. Restitution e = 0.9 puts the bounces'
    accumulation point (Zeno: sqrt(2 h0 / g) (1 + e) / (1 - e) = 8.6 s) beyond the horizon (the
    FMU's e = 0.7 puts it at 2.56 s, where the events chatter)."""
    path = system_dir(tmp_path, fmus, "cosimulation:\n  slaves: {ball: {fmu: ball.fmu, parameters: {e: 0.9}}}\n"
                                      "  record: [ball.h]\n")
    assert run_cli("cosim", path, "-o", tmp_path / "out", "-q") == 0
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["step"] == 0.01 and s["time"]["stop"] == 3.0 and s["steps"] == 300
    assert s["slaves"]["ball"]["interface"] == "me"
    cols = read_csv(tmp_path / "out" / "results.csv")
    assert list(cols) == ["time", "ball.h"]
    assert cols["ball.h"].min() > -1e-6 and cols["ball.h"][0] == 1.0      # bounces, never below the floor


def test_a_start_value_of_an_input(tmp_path, fmus):
    """start: {F: 1} on an unconnected input: x'' = -x + F from x = 1 at rest is the equilibrium, so
    x stays 1 exactly (the derivatives are 0); without it x = cos t."""
    text = "cosimulation:\n  slaves: {m: {fmu: mass.fmu, start: {F: 1.0}}}\n  step: 0.01\n  stop_time: 1\n"
    path = system_dir(tmp_path, fmus, text)
    assert run_cli("cosim", path, "-o", tmp_path / "out", "-q") == 0
    assert np.all(read_csv(tmp_path / "out" / "results.csv")["m.x"] == 1.0)
    path.write_text(text.replace(", start: {F: 1.0}", ""))
    assert run_cli("cosim", path, "-o", tmp_path / "free", "-q") == 0
    assert abs(read_csv(tmp_path / "free" / "results.csv")["m.x"][-1] - np.cos(1.0)) < 1e-9


def test_a_failed_run_keeps_its_samples_and_exits_non_zero(tmp_path, fmus, capsys):
    """m = 0: the first step's accelerations are infinite, the outputs not finite: status failed,
    the message names the slave and the output, the initial sample is kept, exit status 4."""
    path = system_dir(tmp_path, fmus, OSCILLATOR.replace("parameters: {k: 2.0}", "parameters: {k: 2.0, m: 0}"))
    assert run_cli("cosim", path, "-o", tmp_path / "out", "-q") == 4
    assert "FAILED" in capsys.readouterr().out
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["status"] == "failed" and "m1: output" in s["message"] and "not finite" in s["message"]
    assert s["time"]["reached"] == 0.0 and s["failure"]["slave"] == "m1"
    cols = read_csv(tmp_path / "out" / "results.csv")
    assert cols["time"].tolist() == [0.0] and cols["m1.x"][0] == X0


def test_plots_of_the_recorded_outputs_grouped_by_unit(tmp_path, fmus):
    from blindgrasp.plots import recorded_figure

    path = system_dir(tmp_path, fmus)
    assert run_cli("cosim", path, "-o", tmp_path / "out", "-q", "--plots") == 0
    assert (tmp_path / "out" / "recorded.png").stat().st_size > 10_000
    r = api_run(fmus, h=0.01)
    fig = recorded_figure(r, {"m1.x": "m", "m1.v": "m/s", "m2.x2": "m", "m2.F": "N"}, "t")
    panels = {ax.get_ylabel(): sorted(l.get_label() for l in ax.lines) for ax in fig.axes}
    assert panels == {"[m]": ["m1.x", "m2.x2"], "[m/s]": ["m1.v"], "[N]": ["m2.F"]}


def test_grasp_options_are_refused_for_a_system(tmp_path, fmus, capsys):
    path = system_dir(tmp_path, fmus)
    assert run_cli("cosim", path, "-o", tmp_path / "out", "--compare") == 2
    err = capsys.readouterr().err
    assert "--compare applies to a grasp scenario (components:) only" in err and str(path) in err


def test_system_from_mapping_as_an_ssp_reader_gives_it(tmp_path, fmus):
    """The `cosimulation:` mapping with absolute FMU paths (what the SSP reader produces) -> the
    System the file gives; its run is the API's."""
    mapping = {"slaves": {"m1": {"fmu": str(fmus["mass"]), "parameters": {"k": K1}, "start": {"x": X0}},
                          "m2": {"fmu": str(fmus["coupler"]), "parameters": {"kc": KC}}},
               "connections": [["m1.x", "m2.x1"], ["m2.F", "m1.F"]], "step": H, "stop_time": T_END}
    system = system_from_mapping(mapping, tmp_path, "model.ssp")
    assert system.slaves[0] == SlaveSpec("m1", Path(fmus["mass"]).resolve(), None, {"k": K1}, {"x": X0})
    r, ref = system.run(), api_run(fmus)
    assert all(np.array_equal(r[n], ref[n]) for n in ref.columns)
    with pytest.raises(Exception, match=r"^model.ssp: cosimulation.step: "):
        system_from_mapping({**mapping, "step": "fast"}, tmp_path, "model.ssp")


def test_system_refuses_the_jacobian_coupling(fmus):
    with pytest.raises(ValueError, match="zero-order hold"):
        System([SlaveSpec("m", fmus["mass"])], coupling="jacobian")


# -- validate and show -------------------------------------------------------------------------
def test_validate_and_show_print_slaves_variables_connections(tmp_path, fmus, capsys):
    path = system_dir(tmp_path, fmus)
    assert run_cli("validate", path) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"OK {path}") and "2 FMU slaves, 2 connections, 4 recorded outputs" in out
    assert "no algebraic loop" in out
    assert run_cli("show", path) == 0
    out = capsys.readouterr().out
    lines = [line.split() for line in out.splitlines()]
    assert f"m1: {Path(fmus['mass']).resolve()} (FMI 2.0, Co-Simulation, model mass)" in out
    assert ["x", "output", "Real", "m", "given", "0.5", "(start)"] in lines
    assert ["F", "input", "Real", "N", "start", "0.0"] in lines
    assert ["kc", "parameter", "Real", "given", "0.25", "(parameter)"] in lines
    assert "  m1.x -> m2.x1" in out and "  m2.F -> m1.F" in out and "algebraic loop: none" in out


LOOP = """\
cosimulation:
  slaves: {c1: {fmu: coupler.fmu}, c2: {fmu: coupler.fmu}}
  connections: [[c1.F, c2.x1], [c2.F, c1.x1]]
  step: 0.01
  stop_time: 1
"""


def test_an_algebraic_loop_is_reported(tmp_path, fmus, capsys):
    """Each coupler's F depends directly on its x1 (its ModelStructure): F of one driving x1 of the
    other, both ways, is a loop; validate and cosim refuse it, show prints it (exit 2)."""
    path = system_dir(tmp_path, fmus, LOOP)
    loop = "c1.F -> c2.x1 -> c2.F -> c1.x1 -> c1.F"
    said = "algebraic loop between the feedthrough slaves c1, c2: c1.F -> c2.x1 => c2.F -> c1.x1 => c1.F"
    assert run_cli("validate", path) == 2
    assert f"{path}:3: cosimulation.connections: {said}" in capsys.readouterr().err
    assert run_cli("show", path) == 2
    out, err = capsys.readouterr()
    assert f"algebraic loop: {loop}" in out and "c1: " in out and f"algebraic loop {loop}" in err
    assert run_cli("cosim", path, "-o", tmp_path / "out", "-q") == 2
    assert f"{path}:3: cosimulation.connections: {said}" in capsys.readouterr().err


BAD = {   # (what replaces what in OSCILLATOR, the line of the error, what the message must say)
    "unknown_slave": (("[m1.x, m2.x1]", "[m1.x, m3.x1]"), 6,
                      ["cosimulation.connections[1]", "no slave 'm3'; slaves are: m1, m2"]),
    "unknown_output": (("[m1.x, m2.x1]", "[m1.xx, m2.x1]"), 6, ["cosimulation.connections[1]", "'m1' has no output 'xx'"]),
    "input_as_source": (("[m2.F, m1.F]", "[m1.F, m2.x1]"), 6, ["connections[2]", "'m1' has no output 'F'"]),
    "driven_twice": (("[m2.F, m1.F]]", "[m2.F, m1.F], [m2.x2, m1.F]]"), 6,
                     ["connections[3]", "input m1.F is driven twice"]),
    "missing_fmu": (("fmu: coupler.fmu", "fmu: nowhere.fmu"), 5,
                    ["cosimulation.slaves.m2.fmu", "slave 'm2': no FMU at", "nowhere.fmu", "relative to"]),
    "unknown_parameter": (("kc: 0.25", "kcc: 0.25"), 5,
                          ["cosimulation.slaves.m2.parameters", "unknown parameter 'kcc'; parameters are: m, k, kc"]),
    "unknown_start": (("x: 0.5", "xx: 0.5"), 4, ["cosimulation.slaves.m1.start", "start value of 'xx'",
                                                 "no such variable", "settable before initialisation are: x, v, F, m, k"]),
    "calculated_start": (("x: 0.5", "der(x): 0.5"), 4, ["slaves.m1.start", "start value of 'der(x)'",
                                                        "cannot be set before initialisation", "initial calculated"]),
    "non_numeric_step": (("step: 0.001", "step: fast"), 7, ["cosimulation.step", "expected a valid number", "'fast'"]),
    "negative_step": (("step: 0.001", "step: -1"), 7, ["cosimulation.step", "greater than 0"]),
    "from_components": (("{fmu: mass.fmu, parameters: {k: 2.0}, start: {x: 0.5}}", "{from: components}"), 4,
                        ["slaves.m1", "'from: components', which needs a grasp scenario"]),
    "unknown_slave_key": (("{fmu: coupler.fmu,", "{fmu: coupler.fmu, param: 1,"), 5,
                          ["slaves.m2", "unknown key 'param'"]),
    "jacobian": (("algorithm: gauss-seidel", "coupling: jacobian"), 9, ["cosimulation.coupling", "'zoh'"]),
    "order": (("order: [m1, m2]", "order: [m1]"), 10, ["cosimulation.order", "must name every slave once"]),
    "unknown_top_key": (("cosimulation:", "plant: 1\ncosimulation:"), 2, ["unknown key 'plant'"]),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_bad_system_files_give_one_clear_line(tmp_path, fmus, capsys, case):
    (old, new), line, wanted = BAD[case]
    assert old in OSCILLATOR, old
    path = system_dir(tmp_path, fmus, OSCILLATOR.replace(old, new), f"{case}.yaml")
    for argv in (("validate", path), ("cosim", path, "-o", tmp_path / "out", "-q")):
        assert run_cli(*argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"error: {path}:{line}: "), err
        assert "\n" not in err, err
        for w in wanted:
            assert w in err, (w, err)


def test_fmi3_and_jacobi_from_the_command_line(tmp_path, fmus, tmp_path_factory):
    """m1 an FMI 3 FMU (read only after its doStep: FMI 3.0 4.2.1), m2 FMI 2, --algorithm jacobi
    over the file's gauss-seidel: the API's Jacobi run of the same system, to the last bit."""
    from blindgrasp.cosim import Jacobi

    mass3 = build(tmp_path_factory.mktemp("fmi3"), "mass", 3)
    path = system_dir(tmp_path, fmus, OSCILLATOR.replace("fmu: mass.fmu", f"fmu: {mass3}"))
    assert run_cli("cosim", path, "-o", tmp_path / "out", "-q", "--algorithm", "jacobi") == 0
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["algorithm"] == "jacobi" and s["slaves"]["m1"]["fmi_version"] == "3.0"
    m1 = fmu_slave(mass3, "m1", parameters={"k": K1}, start={"x": X0})
    m2 = fmu_slave(fmus["coupler"], "m2", parameters={"kc": KC})
    ref = Jacobi([m1, m2], [("m1.x", "m2.x1"), ("m2.F", "m1.F")], H,
                 record={p: p for p in ("m1.x", "m1.v", "m2.x2", "m2.F")}).run(T_END)
    cols = read_csv(tmp_path / "out" / "results.csv")
    assert all(np.array_equal(cols[n], ref[n]) for n in ref.columns)
    assert not np.array_equal(cols["m1.x"], api_run(fmus)["m1.x"])      # Jacobi is not Gauss-Seidel


def test_the_readme_example(tmp_path, fmus, capsys, monkeypatch):
    """README "Co-simulating your own FMUs": its system file and its Python block run on the tests'
    FMUs, give the same results to the last bit, and the block prints what the README says."""
    import re

    text = (REPO / "README.md").read_text()
    section = text[text.index("### Co-simulating your own FMUs"):]
    section = section[:section.index("\n### ", 10)]
    yaml_block = re.search(r"```yaml\n(.*?)```", section, re.S).group(1)
    python_block = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    printed = re.search(r"prints `([^`]*)`", section).group(1)
    path = system_dir(tmp_path, fmus, yaml_block, "oscillator.yaml")
    monkeypatch.chdir(tmp_path)
    assert run_cli("validate", "oscillator.yaml") == 0
    assert capsys.readouterr().out.strip() in section
    assert run_cli("cosim", path, "-o", tmp_path / "out" / "osc", "-q") == 0
    ns = {}
    exec(compile(python_block, "README.md", "exec"), ns)
    assert capsys.readouterr().out.splitlines()[-1] == printed
    cols = read_csv(tmp_path / "out" / "osc" / "results.csv")
    assert list(cols) == ["time", "m1.x", "m2.x2", "m2.F"] == list(ns["r"].columns)
    assert all(np.array_equal(cols[n], ns["r"][n]) for n in cols)
    row = re.search(r"the row of t = 1 ms:\s+`([^`]*)\.\.\.`", section).group(1)
    assert (tmp_path / "out" / "osc" / "results.csv").read_text().splitlines()[2].startswith(row)
    units = json.loads((tmp_path / "out" / "osc" / "results.units.json").read_text())["units"]
    assert [units[c] for c in ("m1.x", "m2.x2", "m2.F")] == ["m", "m", "N"] and "(m, m, N here)" in section


def test_what_counts_as_a_system_file(tmp_path):
    """Only cosimulation: (no components:, no extends:, which brings a grasp's components)."""
    from blindgrasp.system_file import is_system_file

    cases = {"system": ("cosimulation: {slaves: {a: {fmu: a.fmu}}}\n", True),
             "child": ("extends: paper_2d.yaml\ncosimulation: {step: 1e-3}\n", False),
             "grasp": ("name: g\ncomponents: {}\nconnections: []\ncosimulation: {step: 1e-3}\n", False),
             "plain": ("name: nothing\n", False)}
    for name, (text, expected) in cases.items():
        (tmp_path / f"{name}.yaml").write_text(text)
        assert is_system_file(tmp_path / f"{name}.yaml") is expected, name


@pytest.mark.parametrize("fmi, interface", [(2, "cs"), (3, "cs"), (2, "me"), (3, "me")])
def test_a_slave_that_asks_to_terminate_ends_the_run_as_terminated(tmp_path, fmi, interface, capsys):
    """The stopper FMU (tests/fmus/stopper.h) asks to terminate at t_stop = 9 s (FMI 3
    terminateSimulation; FMI 2 fmi2Discard then fmi2Terminated; ME: the event update's
    terminateSimulation): `blindgrasp cosim` of a system of it ends `terminated` at 9 s, exit status 0,
    with the sample of t = 9 s kept; x = t there (der(x) = 1)."""
    fmu = build(tmp_path, "stopper", fmi)
    (tmp_path / "stop.yaml").write_text(
        f"cosimulation:\n  slaves:\n    stop: {{fmu: {fmu.name}, interface: {interface}}}\n"
        "  step: 0.5\n  stop_time: 20\n")
    assert run_cli("cosim", tmp_path / "stop.yaml", "-o", tmp_path / "out", "-q") == 0
    assert "TERMINATED" in capsys.readouterr().out.upper()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "terminated" and "outcome" not in summary
    cols = read_csv(tmp_path / "out" / "results.csv")
    assert cols["time"][-1] == 9.0 and len(cols["time"]) == 19
    # x' = 1 from x = 0: RK4 (CS) and CVode's BDF and its interpolation to the communication point
    # (ME) are exact on a linear solution, so x(9 s) = 9 up to the rounding of the steps' sums (a few
    # hundred steps at most: < 1e-12); the bound is above that on any machine
    assert abs(cols["stop.x"][-1] - 9.0) < 1e-9


@pytest.mark.parametrize("fmi", [2, 3])
def test_discrete_inputs_of_a_model_exchange_fmu_arrive_and_integers_are_written_as_integers(tmp_path, fmi):
    """A CS source of changing Integer, Enumeration and Boolean outputs (tests/fmus/pattern.h) into a
    Model Exchange feedthrough (tests/fmus/feedthrough.h) from a system file: every input arrives
    exactly (Gauss-Seidel: the feedthrough's outputs equal the source's at each point), and
    results.csv writes those columns as integers (Booleans 0 / 1), the reals bit for bit."""
    src, ft = build(tmp_path, "pattern", 2), build(tmp_path, "feedthrough", fmi)
    (tmp_path / "mixed.yaml").write_text(
        f"cosimulation:\n  slaves:\n    src: {{fmu: {src.name}}}\n    ft: {{fmu: {ft.name}, interface: me}}\n"
        "  connections: [[src.y_c, ft.real_c_in], [src.n, ft.int_in], [src.mode, ft.enum_in], "
        "[src.flag, ft.bool_in]]\n  step: 0.1\n  stop_time: 3\n"
        "  record: [ft.real_c_out, ft.int_out, ft.enum_out, ft.bool_out, src.y_c, src.n, src.mode, src.flag]\n")
    assert run_cli("cosim", tmp_path / "mixed.yaml", "-o", tmp_path / "out", "-q") == 0
    cols = read_csv(tmp_path / "out" / "results.csv")
    for a, b in (("ft.real_c_out", "src.y_c"), ("ft.int_out", "src.n"), ("ft.enum_out", "src.mode"),
                 ("ft.bool_out", "src.flag")):
        assert np.array_equal(cols[a], cols[b]), a
        assert len(set(cols[b])) > 1, b                   # the source's value does change
    rows = (tmp_path / "out" / "results.csv").read_text().splitlines()
    header = [h.strip('"') for h in rows[0].split(",")]
    for row in rows[1:]:
        fields = dict(zip(header, row.split(",")))
        assert all("." not in fields[n] and "e" not in fields[n] for n in ("ft.int_out", "ft.enum_out", "ft.bool_out"))
        assert fields["ft.bool_out"] in ("0", "1")
