"""The command line, run as a user would (subprocess), and what it writes."""
import json
import os
import subprocess
import sys

import numpy as np

from blindgrasp.plots import FIG4_PANELS
from blindgrasp.results import DIAGNOSTICS, read_csv

REQUIRED = ["time", "theta", "dY", "delta_f1", "delta_f2", "delta_lambda1", "delta_lambda2", "delta_M",
            "delta_N1", "delta_N2", "S", "f1", "f2", "lambda1", "lambda2", "W", "passivity_residual",
            "friction_ratio1", "friction_ratio2"]


def test_run_writes_results_and_fig4(tmp_path, scenario_dir):
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "blindgrasp.cli", "run", str(scenario_dir / "paper_2d.yaml"),
                        "-o", str(out), "--set", "simulation.stop_time=0.5", "--plots"],
                       capture_output=True, text=True)
    assert p.returncode == 1, p.stderr                           # 0.5 s is too short to settle
    assert json.loads((out / "summary.json").read_text())["outcome"] == "not_settled"
    header = (out / "results.csv").read_text().splitlines()[0]
    assert header.startswith('"time",')                          # FMI cross-check style
    cols = read_csv(out / "results.csv")
    assert list(cols)[0] == "time"
    for name in REQUIRED:
        assert name in cols, name
    for state in ["finger1.q[1]", "finger2.qd[2]", "object.x[2]", "object.theta", "object.w"]:
        assert state in cols
    assert cols["time"][-1] == 0.5 and len(cols["time"]) == 101
    assert np.all(np.diff(cols["W"]) <= 1e-12)
    png = (out / "fig4.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 50_000
    # the same folder again, without --plots: the earlier run's figures go, the folder holds one run
    (out / "notes.txt").write_text("mine")
    p = subprocess.run([sys.executable, "-m", "blindgrasp.cli", "run", str(scenario_dir / "paper_2d.yaml"),
                        "-o", str(out), "--set", "simulation.stop_time=0.1"], capture_output=True, text=True)
    summary = json.loads((out / "summary.json").read_text())
    assert p.returncode == 1 and summary["removed"] == ["fig4.png", "joints.png"], p.stderr
    assert sorted(f.name for f in out.iterdir()) == sorted(summary["files"] + ["notes.txt"])   # not the run's: kept


def test_fig4_panels_have_symbol_and_unit():
    from blindgrasp.solver.outcome import PAPER_QUANTITIES
    assert len(FIG4_PANELS) == 10
    for col, caption, unit in FIG4_PANELS:
        assert col in DIAGNOSTICS
        assert "$" in caption and unit == PAPER_QUANTITIES[col][2]     # a symbol; the judgement's unit


def test_export_controller_cli_writes_valid_fmus(tmp_path, scenario_dir):
    from fmpy.validation import validate_fmu
    for v in (2, 3):
        fmu = tmp_path / f"c{v}.fmu"
        p = subprocess.run([sys.executable, "-m", "blindgrasp.cli", "export-controller",
                            str(scenario_dir / "paper_2d.yaml"), "-o", str(fmu), "--fmi", str(v)],
                           capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        assert validate_fmu(str(fmu)) == []


def test_cosim_cli_tracks_the_monolithic_run(tmp_path, scenario_dir, paper_2d):
    _, mono = paper_2d
    p = subprocess.run([sys.executable, "-m", "blindgrasp.cli", "cosim", str(scenario_dir / "paper_2d.yaml"),
                        "-o", str(tmp_path), "--step", "2.5e-4", "-q", "--set", "simulation.stop_time=0.2"],
                       capture_output=True, text=True,
                       env={**os.environ, "BLINDGRASP_CACHE_DIR": str(tmp_path / "cache")})
    assert p.returncode == 1, p.stderr          # judged like `run`: 0.2 s is too short to settle
    cols = read_csv(tmp_path / "results.csv")
    t = cols["time"]
    assert t[-1] == 0.2
    k = np.searchsorted(t, mono.time[mono.time <= 0.2])
    for name in ["finger1.q[1]", "finger2.q[2]", "object.theta"]:
        assert np.abs(cols[name][k] - mono[name][: len(k)]).max() < 2e-3
