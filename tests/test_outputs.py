"""What a run writes: units for every column, the scenario as run, safe files, figures, the animation."""
import json

import casadi as ca
import numpy as np
import pytest

from blindgrasp.plots import plot
from blindgrasp.report import figure_title, write_outputs
from blindgrasp.results import read_csv
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from cli_inprocess import blindgrasp

SETS = ["simulation.stop_time=0.3", "components.tip1.k=2e5"]


@pytest.fixture(scope="module")
def short_run(scenario_dir):
    scenario = Scenario.load(scenario_dir / "paper_2d.yaml", SETS)
    prepared = prepare(scenario)
    return scenario, prepared, prepared.simulate()


def test_cli_writes_every_output_with_units(tmp_path, scenario_dir):
    out = tmp_path / "out"                                    # --columns all: every variable, every port's
    p = blindgrasp("run", scenario_dir / "paper_2d.yaml", "-o", out, "--columns", "all",
                   *[a for s in SETS for a in ("--set", s)])
    assert p.returncode == 1, p.stdout + p.stderr            # 0.3 s: not settled
    assert {f.name for f in out.iterdir()} == {"results.csv", "results.units.json", "summary.json", "scenario.yaml"}
    cols = read_csv(out / "results.csv")
    units = json.loads((out / "results.units.json").read_text())["units"]
    assert list(units) == list(cols)                          # same columns, same order
    missing = [n for n, u in units.items() if not u]
    assert not missing, missing
    expected = {"time": "s", "finger1.q[1]": "rad", "finger2.qd[2]": "rad/s", "object.x[2]": "m", "tip1.lambda": "N",
                "tip1.f": "N", "tip1.dx": "m", "tip2.friction_ratio": "1", "delta_M": "kg", "S": "N.m",
                "W": "J", "controller.M_hat": "kg", "finger1.torque.u[1]": "N.m", "finger1.K": "J",
                "object.surface1.f[1]": "N", "passivity_residual": "J", "friction_ratio1": "1", "theta": "rad"}
    assert {n: units[n] for n in expected} == expected
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"]["overrides"] == SETS and summary["files"][-1] == "summary.json"


def test_scenario_yaml_reloads_to_the_same_dae(tmp_path, short_run):
    scenario, prepared, result = short_run
    write_outputs(prepared, scenario, result, tmp_path)
    again = Scenario.load(tmp_path / "scenario.yaml")
    assert again.model == scenario.model
    a, b = prepared.flat, again.problem().build().flatten()
    assert (a.x_names, a.z_names, a.p_names) == (b.x_names, b.z_names, b.p_names)
    assert a.p_values[a.p_index("tip1.k")] == b.p_values[b.p_index("tip1.k")] == 2e5     # the --set kept
    assert np.array_equal(a.p_values, b.p_values, equal_nan=True)
    fa, fb = (ca.Function("f", [f.x, f.z, f.p], [f.ode, f.alg]) for f in (a, b))
    rng = np.random.default_rng(1)
    x, z, p = (rng.normal(size=n) for n in (a.x.numel(), a.z.numel(), a.p.numel()))
    for u, v in zip(fa(x, z, p), fb(x, z, p)):
        assert np.array_equal(np.array(u), np.array(v))
    # and the hash in the summary is the hash of that document
    import hashlib
    text = (tmp_path / "scenario.yaml").read_text()
    assert result.summary()["scenario"]["sha256"] == hashlib.sha256(scenario.to_yaml().encode()).hexdigest()
    assert text.endswith(scenario.to_yaml())


def test_a_failing_writer_leaves_no_partial_file(tmp_path, short_run, monkeypatch):
    _, _, result = short_run
    target = tmp_path / "results.csv"
    target.write_text("old complete file\n")
    import blindgrasp.solver.table as table

    def broken(res, path, *args):
        with open(path, "w") as fh:
            fh.write('"time","half a row')
        raise OSError("disk full")

    monkeypatch.setattr(table, "write_csv", broken)
    with pytest.raises(OSError, match="disk full"):
        result.to_csv(target)
    assert target.read_text() == "old complete file\n"          # the old file, not half a new one
    assert sorted(f.name for f in tmp_path.iterdir()) == ["results.csv"]   # no temporary left behind


def test_figures_and_their_titles(tmp_path, short_run):
    scenario, prepared, result = short_run
    title = figure_title(scenario)
    assert title.splitlines() == [scenario.model.description, "--set " + ", ".join(SETS)]
    for kind in ("fig4", "joints"):
        png = plot(result, tmp_path / f"{kind}.png", title, kind=kind).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_animation_has_frames_that_move(tmp_path, short_run):
    from PIL import Image, ImageChops

    from blindgrasp.animation import animate
    _, prepared, result = short_run
    path = animate(prepared, result, tmp_path / "pinch.gif", frames=4)
    with Image.open(path) as im:
        assert im.n_frames == 4
        im.seek(0)
        first = im.convert("RGB")
        im.seek(im.n_frames - 1)
        last = im.convert("RGB")
    assert ImageChops.difference(first, last).getbbox() is not None     # the pinch moved


def test_mp4_without_ffmpeg_says_it_wrote_a_gif(tmp_path, short_run, monkeypatch):
    from blindgrasp.animation import animate
    from blindgrasp.errors import ScenarioWarning
    _, prepared, result = short_run
    monkeypatch.setenv("PATH", str(tmp_path))              # no ffmpeg on it
    with pytest.warns(ScenarioWarning, match=r"--animate mp4 needs ffmpeg, which is not on PATH: wrote pinch\.gif"):
        path = animate(prepared, result, tmp_path / "pinch.mp4", frames=2)
    assert path.name == "pinch.gif" and path.read_bytes()[:6] == b"GIF89a"


def test_progress_reaches_the_horizon(short_run):
    _, prepared, _ = short_run
    seen = []
    prepared.simulate(progress=lambda done, end: seen.append((done, end)))
    assert seen and seen[-1] == pytest.approx((0.3, 0.3))
    assert all(b[0] >= a[0] for a, b in zip(seen, seen[1:]))


def test_output_dir_errors_are_clear(tmp_path, scenario_dir):
    blocker = tmp_path / "file"
    blocker.write_text("")
    p = blindgrasp("run", scenario_dir / "paper_2d.yaml", "-o", blocker)
    assert p.returncode == 2 and "exists and is not a directory" in p.stderr and "Traceback" not in p.stderr
