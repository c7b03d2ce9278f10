"""The `cosimulation:` section of a scenario and `blindgrasp cosim` (issue 7, item 2).

* a scenario with a `cosimulation:` section runs through the CLI: results.csv has the columns of
  `blindgrasp run` (the paper's diagnostics), summary.json is judged, --compare writes compare.csv
  whose errors in theta, f1 and f2 halve (first order, ratio >= 1.6) when the step halves;
* an FMU-by-path controller (relative to the scenario file, connections written by name) gives
  the same numbers as the controller exported on the fly (cached: exported once);
* bad `cosimulation:` sections are clear errors naming the key.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from blindgrasp.cosim import controller_connections
from blindgrasp.cosim_report import controller_fmu
from blindgrasp.scenario import Scenario, ScenarioError
from blindgrasp.solver.table import read_csv
from cli_inprocess import blindgrasp

HORIZON = 0.1


def _cli(*args, cache):
    return blindgrasp(*args, env={"BLINDGRASP_CACHE_DIR": str(cache)})


def _scenario(scenario_dir, folder: Path, section: dict, name="cosim.yaml") -> Path:
    doc = yaml.safe_load((scenario_dir / "paper_2d.yaml").read_text())
    doc["simulation"]["stop_time"] = HORIZON
    doc["cosimulation"] = section
    path = folder / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def cosim_runs(tmp_path_factory, scenario_dir, compile_cache):
    """The section's step (5e-4 s; --columns variables: every variable, as the by-path runs are
    compared on) and half of it (--step; the default columns), both with --compare. They use the
    suite's compile cache (the compiled DAE, plant step and controller FMU shared with the others);
    the file first_run_ended says when the first one had ended."""
    d = tmp_path_factory.mktemp("cosim_scenario")
    cache = compile_cache
    path = _scenario(scenario_dir, d, {"slaves": {"plant": {"from": "components"},
                                                  "controller": {"from": "controller", "fmi": 2}},
                                       "step": 5e-4, "algorithm": "gauss-seidel", "coupling": "zoh"})
    runs = {}
    for h, extra in ((5e-4, ["--columns", "variables"]), (2.5e-4, ["--step", "2.5e-4"])):
        out = d / f"out_{h:g}"
        p = _cli("cosim", path, "-o", out, "--compare", "-q", *extra, cache=cache)
        runs[h] = (p, out)
        if not (d / "first_run_ended").exists():
            (d / "first_run_ended").touch()
    return d, cache, path, runs


def test_cosim_cli_writes_the_outputs_of_run(cosim_runs, paper_2d, tmp_path):
    d, cache, path, runs = cosim_runs
    p, out = runs[5e-4]
    assert p.returncode in (0, 1), p.stderr        # judged: 0.1 s is too short to settle (exit 1)
    assert "h = 0.0005 s, gauss-seidel, zoh, controller FMI 2: 200 steps" in p.stdout, p.stdout
    cols = read_csv(out / "results.csv")
    _, mono = paper_2d
    header = (out / "results.csv").read_text().splitlines()[0]
    assert header == mono.to_csv(tmp_path / "mono.csv", columns="variables").read_text().splitlines()[0]   # run's
    default = (runs[2.5e-4][1] / "results.csv").read_text().splitlines()[0]               # columns, in order
    assert default == mono.to_csv(tmp_path / "paper.csv").read_text().splitlines()[0]
    units = json.loads((out / "results.units.json").read_text())["units"]
    assert units["theta"] == "rad" and units["f1"] == "N"
    for name in ("theta", "f1", "f2", "delta_M", "S", "dY", "E", "passivity_residual", "tip1.lambda"):
        assert np.all(np.isfinite(cols[name])), name
    np.testing.assert_allclose(cols["time"], np.arange(0, HORIZON + 1e-12, 0.005), atol=1e-12)
    # the diagnostics are those of the co-simulated states: close to the monolithic ones
    k = len(cols["time"])
    assert np.abs(cols["theta"] - mono["theta"][:k]).max() < 2e-3
    assert np.abs(cols["f1"] - mono["f1"][:k]).max() < 0.2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "not_settled" and p.returncode == 1
    assert summary["contact_kept"] and summary["horizon"]["reached"] == pytest.approx(HORIZON)
    assert summary["solver"]["kind"] == "co-simulation" and summary["solver"]["steps"] == 200
    assert {"results.csv", "results.units.json", "scenario.yaml", "compare.csv", "compare.png",
            "summary.json"} <= set(summary["files"])
    assert set(summary["compare"]) >= {"theta", "f1", "f2"}
    fmu = controller_fmu(Scenario.load(path).problem(), 2)      # the cache's (it exists: no export)
    assert fmu.stat().st_mtime <= (d / "first_run_ended").stat().st_mtime   # exported once, reused after


def _compare(out):
    lines = (out / "compare.csv").read_text().splitlines()
    assert lines[0] == "quantity,unit,max_abs_error,at,final_error,max_abs_monolithic"
    return {row.split(",")[0]: float(row.split(",")[2]) for row in lines[1:]}


def test_compare_errors_shrink_at_first_order(cosim_runs):
    _, _, _, runs = cosim_runs
    for h, (p, _) in runs.items():
        assert p.returncode in (0, 1), p.stderr
        assert "max |cosim - mono|" in p.stdout
    coarse, fine = _compare(runs[5e-4][1]), _compare(runs[2.5e-4][1])
    for q in ("theta", "f1", "f2"):
        assert fine[q] > 0 and coarse[q] / fine[q] >= 1.6, (q, coarse[q], fine[q])
    assert coarse["theta"] < 5e-3


def test_fmu_by_path_slave_gives_the_same_run(cosim_runs, scenario_dir):
    d, cache, _, runs = cosim_runs
    sub = d / "by_path"
    sub.mkdir()
    fmu = sub / "fmus" / "ctrl.fmu"
    fmu.parent.mkdir()
    p = _cli("export-controller", scenario_dir / "paper_2d.yaml", "-o", fmu, "--fmi", "2", cache=cache)
    assert p.returncode == 0, p.stderr
    system = Scenario.load(scenario_dir / "paper_2d.yaml").problem().build()
    pairs = [list(c) for c in controller_connections(system, "plant", "ctl")]
    path = _scenario(scenario_dir, sub, {"slaves": {"plant": {"from": "components"}, "ctl": {"fmu": "fmus/ctrl.fmu"}},
                                         "connections": pairs, "step": 5e-4})
    out = sub / "out"
    p = _cli("cosim", path, "-o", out, "-q", cache=cache)
    assert p.returncode in (0, 1), p.stderr
    mine, ref = read_csv(out / "results.csv"), read_csv(runs[5e-4][1] / "results.csv")
    # export-controller's FMU has the horizon of paper_2d.yaml, the cached one 0.1 s: same law, same numbers
    for name in ("object.theta", "finger1.q[3]", "f2", "S"):
        np.testing.assert_allclose(mine[name], ref[name], rtol=1e-12, atol=1e-14)


def test_plant_fmu_by_path_with_the_exported_controller(cosim_runs, scenario_dir):
    """The plant as a Co-Simulation FMU (export-plant, its own implicit integrator) in place of the
    IDAS plant slave: the same co-simulation to the plant integrators' accuracy. It does not output
    every state, so results.csv holds its recorded outputs and summary.json says why."""
    d, cache, _, runs = cosim_runs
    sub = d / "plant_fmu"
    sub.mkdir()
    p = _cli("export-plant", scenario_dir / "paper_2d.yaml", "-o", sub / "plant.fmu", "--fmi", "2", "--kind", "cs",
             cache=cache)
    assert p.returncode == 0, p.stderr
    system = Scenario.load(scenario_dir / "paper_2d.yaml").problem().build()
    pairs = [list(c) for c in controller_connections(system, "plant", "controller")]
    path = _scenario(scenario_dir, sub, {"slaves": {"plant": {"fmu": "plant.fmu"}, "controller": {"from": "controller"}},
                                         "connections": pairs, "step": 5e-4})
    p = _cli("cosim", path, "-o", sub / "out", "-q", cache=cache)
    assert p.returncode in (0, 1), p.stderr
    summary = json.loads((sub / "out" / "summary.json").read_text())
    assert summary["diagnostics"].startswith("not evaluated: the co-simulation records no") and summary["contact_kept"]
    mine, ref = read_csv(sub / "out" / "results.csv"), read_csv(runs[5e-4][1] / "results.csv")
    np.testing.assert_allclose(mine["time"], ref["time"], atol=1e-12)
    assert np.abs(mine["object.theta"] - ref["object.theta"]).max() < 1e-5
    assert np.abs(mine["tip1.f"] - ref["tip1.f"]).max() < 1e-3


def test_cli_options_override_the_section(cosim_runs):
    d, cache, path, _ = cosim_runs
    out = d / "fmi3_jacobi"
    p = _cli("cosim", path, "-o", out, "-q", "--fmi", "3", "--algorithm", "jacobi", "--step", "1e-3",
             "--set", "simulation.stop_time=0.02", cache=cache)
    assert p.returncode in (0, 1), p.stderr
    assert "h = 0.001 s, jacobi, zoh, controller FMI 3: 20 steps" in p.stdout, p.stdout
    solver = json.loads((out / "summary.json").read_text())["solver"]
    assert (solver["fmi"], solver["algorithm"], solver["step"]) == (3, "jacobi", 1e-3)


# ---------------------------------------------------------------- bad sections


@pytest.mark.parametrize("section, message", [
    ({"slaves": {"plant": {"form": "components"}}}, r"cosimulation\.slaves: slave 'plant': got an unknown key "
                                                    r"'form' \(did you mean 'from'\?\)"),
    ({"slaves": {"p": {"from": "plant"}}}, r"cosimulation\.slaves: slave 'p': from: expected 'components' or "
                                           r"'controller', got 'plant'"),
    ({"slaves": {"p": {"fmu": "x.fmu", "fmi": 3}}}, r"slave 'p': got 'fmi', which applies to \{from: controller\}"),
    ({"slaves": {"p": {"from": "components", "fmu": "x.fmu"}}}, r"slave 'p': got both 'from' and 'fmu'"),
    ({"slaves": {"a.b": {"from": "components"}}}, r"got the slave name 'a\.b'; expected a non-empty name without"),
    ({"step": 0}, r"cosimulation\.step: expected a value greater than 0, got 0"),
    ({"algorithm": "newton"}, r"cosimulation\.algorithm: expected 'gauss-seidel' or 'jacobi', got 'newton'"),
    ({"coupling": "magic"}, r"cosimulation\.coupling: expected .zoh. or .jacobian."),
    ({"stepsize": 1e-3}, r"cosimulation: unknown key 'stepsize'|cosimulation\.stepsize: unknown key 'stepsize'"),
    ({"connections": [["plant.finger1.q[1]"]]}, r"cosimulation\.connections: connection 1: expected a pair "
                                                r"\[slave\.output, slave\.input\]"),
])
def test_bad_sections_name_the_key(tmp_path, scenario_dir, section, message):
    with pytest.raises(ScenarioError, match=message):
        Scenario.load(_scenario(scenario_dir, tmp_path, section))


def test_bad_slaves_and_connections_found_before_the_run(tmp_path, scenario_dir, monkeypatch):
    from blindgrasp.cosim_report import setup

    monkeypatch.setenv("BLINDGRASP_CACHE_DIR", str(tmp_path / "cache"))

    cases = [
        ({"slaves": {"plant": {"from": "components"}, "ctl": {"fmu": "missing.fmu"}}},
         r"cosimulation\.slaves\.ctl\.fmu: no FMU at .*missing\.fmu"),
        ({"connections": [["plant.finger1.q[9]", "controller.finger1.q[1]"]]},
         r"cosimulation: connection plant\.finger1\.q\[9\] -> controller\.finger1\.q\[1\]: 'plant' has no output"),
        ({"slaves": {"plant": {"from": "components"}}}, r"cosimulation: no connections given"),
        ({"order": ["plant"]}, r"cosimulation: order \['plant'\]: must name every slave once"),
    ]
    for section, message in cases:
        sc = Scenario.load(_scenario(scenario_dir, tmp_path, section))
        with pytest.raises(ScenarioError, match=message):
            setup(sc)
    sc = Scenario.load(scenario_dir / "paper_2d.yaml")
    for h in (10.0, 0.0, -1e-3):                  # a step past the horizon is bad input, not a solver failure
        with pytest.raises(ScenarioError, match=rf"cosimulation\.step: communication step h = {h:g} s: "
                                                r"expected 0 < h <= the horizon \(simulation\.stop_time = 6 s\)"):
            setup(sc, step=h)


def test_bad_section_through_the_cli_is_one_line(tmp_path, scenario_dir):
    path = _scenario(scenario_dir, tmp_path, {"slaves": {"plant": {"from": "components"}, "ctl": {"fmu": "no.fmu"}}})
    p = _cli("cosim", path, "-o", tmp_path / "out", "-q", cache=tmp_path / "cache")
    assert p.returncode == 2
    assert "cosimulation.slaves.ctl.fmu: no FMU at" in p.stderr and "Traceback" not in p.stderr, p.stderr


# ---------------------------------------------------------------- stability check and Jacobian coupling


def test_zoh_step_beyond_the_critical_one_warns_and_strict_refuses(cosim_runs):
    d, cache, path, runs = cosim_runs
    summary = json.loads((runs[5e-4][1] / "summary.json").read_text())
    assert summary["stability"]["stable"] and summary["stability"]["critical_step"] > 1e-3
    out = d / "unstable"
    p = _cli("cosim", path, "-o", out, "--step", "1.4e-3", "-q", cache=cache)
    assert "warning   gauss-seidel at h = 0.0014 s: UNSTABLE" in p.stdout, p.stdout + p.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["stability"]["stable"] and summary["stability"]["critical_step"] < 1.4e-3
    p = _cli("cosim", path, "-o", d / "strict", "--step", "1.4e-3", "-q", "--strict", cache=cache)
    assert p.returncode == 2 and "--strict: gauss-seidel at h = 0.0014 s: UNSTABLE" in p.stderr, p.stderr
    assert "finger1 joint 3" in p.stderr and not (d / "strict" / "results.csv").exists()


def test_jacobian_coupling_through_the_cli(cosim_runs, scenario_dir):
    """4 ms, three times the zero-order hold's critical step: contact kept, theta on the monolithic run."""
    d, cache, _, _ = cosim_runs
    doc = yaml.safe_load((scenario_dir / "paper_2d.yaml").read_text())
    doc["simulation"]["stop_time"] = 0.3
    doc["cosimulation"] = {"step": 4e-3, "coupling": "jacobian"}
    path = d / "jacobian.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    out = d / "jacobian"
    p = _cli("cosim", path, "-o", out, "-q", "--compare", cache=cache)
    assert p.returncode in (0, 1), p.stderr
    assert "h = 0.004 s, gauss-seidel, jacobian" in p.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["contact_kept"] and "stability" not in summary        # no ZOH: nothing to check
    rows = {r.split(",")[0]: r.split(",") for r in (out / "compare.csv").read_text().splitlines()[1:]}
    assert abs(float(rows["theta"][4])) < 1e-4            # final |theta - theta_mono| [rad]
    with pytest.raises(ScenarioError, match=r"cosimulation: .*Jacobian coupling needs two slaves"):
        from blindgrasp.cosim_report import setup
        doc["cosimulation"] = {"coupling": "jacobian", "slaves": {"plant": {"from": "components"}}, "connections": []}
        path.write_text(yaml.safe_dump(doc, sort_keys=False))
        setup(Scenario.load(path))
