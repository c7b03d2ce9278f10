"""Sweep files: axes, linked parameters, sampling, the checks before any case runs, and that a case
run through the sweep's cached structure is the case `blindgrasp run` would run."""
from pathlib import Path

import numpy as np
import pytest

from blindgrasp.errors import ScenarioError
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.sweep import Sweep, is_sweep_file
from blindgrasp.sweep.case import metrics, run_case

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
PAPER = SCENARIOS / "paper_2d.yaml"


def sweep_file(tmp_path, body: str, name="s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(f"extends: {PAPER}\n" + body)
    return path


def test_grid_lists_ranges_and_linked_axes(tmp_path):
    s = Sweep.load(sweep_file(tmp_path, """
set: {simulation.stop_time: 0.2}
axes:
  k: {linked: [tip1.k, tip2.k], log: [1.0e4, 1.0e6], n: 3}
  object.M: [0.02, 0.04]
  controller.f_d: {lin: [1.0, 2.0], n: 2}
"""))
    cases = s.cases()
    assert len(cases) == 3 * 2 * 2
    assert [c.values["k"] for c in cases[::4]] == pytest.approx([1e4, 1e5, 1e6], rel=1e-12)
    last = cases[-1]
    assert last.values == {"k": pytest.approx(1e6), "object.M": 0.04, "controller.f_d": 2.0}
    assert last.overrides[0] == "simulation.stop_time=0.2"
    assert "components.tip1.k=1000000.0" in last.overrides and "components.tip2.k=1000000.0" in last.overrides
    params, structural = s.split(last.overrides)
    assert params == {"tip1.k": 1e6, "tip2.k": 1e6, "object.M": 0.04, "controller.f_d": 2.0}
    assert structural == ["simulation.stop_time=0.2"]
    assert is_sweep_file(s.path) and not is_sweep_file(PAPER)


def test_latin_hypercube_one_point_per_stratum_and_seeded(tmp_path):
    body = """
axes:
  tip1.k: {log: [1.0e4, 1.0e6]}
  object.M: {lin: [0.02, 0.06]}
sampling: {latin: 10, seed: SEED}
"""
    s = Sweep.load(sweep_file(tmp_path, body.replace("SEED", "3")))
    k = np.array([c.values["tip1.k"] for c in s.cases()])
    m = np.array([c.values["object.M"] for c in s.cases()])
    # one point in each tenth of each range (log10 for the log axis)
    assert sorted(np.floor((np.log10(k) - 4) / 2 * 10).astype(int)) == list(range(10))
    assert sorted(np.floor((m - 0.02) / 0.04 * 10).astype(int)) == list(range(10))
    again = Sweep.load(sweep_file(tmp_path, body.replace("SEED", "3"), "a.yaml"))
    other = Sweep.load(sweep_file(tmp_path, body.replace("SEED", "4"), "b.yaml"))
    assert [c.values for c in again.cases()] == [c.values for c in s.cases()]
    assert [c.values for c in other.cases()] != [c.values for c in s.cases()]
    rnd = Sweep.load(sweep_file(tmp_path, body.replace("latin: 10, seed: SEED", "random: 50, seed: 1"), "r.yaml"))
    k = np.array([c.values["tip1.k"] for c in rnd.cases()])
    assert len(k) == 50 and k.min() >= 1e4 and k.max() <= 1e6


@pytest.mark.parametrize("body, expected", [
    ("axes: {tip1.kk: [1, 2]}\nbogus: 1\n", "unknown key 'bogus'"),
    ("axes: {tipp1.k: [1.0e5]}\n", "no component 'tipp1' (did you mean 'tip1'?)"),
    ("axes: {tip1.k: {log: [1.0e5, 1.0e4], n: 3}}\n", "expected a < b"),
    ("axes: {tip1.k: {log: [0, 1.0e4], n: 3}}\n", "needs a > 0"),
    ("axes: {tip1.k: {lin: [1.0e4, 1.0e5]}}\n", "needs n: an integer >= 2"),
    ("axes: {tip1.k: [1.0e5]}\nmetrics: [settle]\n", "unknown metric 'settle'"),
    ("axes: {tip1.k: [1.0e5]}\nsampling: {latin: 4}\n", "need a range"),
    ("axes: {tip1.mu: {lin: [0.1, 0.9]}}\nfind: {axis: mu, tolerance: 1.0e-4}\n", "'mu' is not an axis"),
    ("axes: {mu: {lin: [0.1, 0.9], linked: [tip1.k]}}\nfind: {axis: mu, tolerance: 1.0e-4, max_runs: 10}\n",
     "takes 15 runs, more than max_runs = 10"),
    ("axes: {tips: {variants: {rigid: [1, 2]}}}\n", "variants.rigid: expected a mapping path -> value"),
    ("axes: {tips: {variants: {rigid: {tipp1.k: 1.0}}}}\n", "no component 'tipp1'"),
    ("axes: {tips: {variants: {soft: {}}, n: 2}}\n", "a variant axis has variants: only"),
    ("axes: {tips: {variants: {soft: {}}}, tip1.k: {log: [1.0e4, 1.0e5]}}\nsampling: {random: 4}\n",
     "variants: are named choices"),
    ("axes: {object.M: [0.04]}\nderived: {object.I: \"{object.M} * __import__('os')\"}\n",
     "only numbers, {names}, + - * / ** and parentheses are allowed (found Call)"),
    ("axes: {object.M: [0.04]}\nderived: {object.I: 0.001}\n", "expected an expression over {component.parameter}"),
    ("axes: {object.M: [0.04]}\nderived: {object.I: \"{objct.M} / 12\"}\n", "no component 'objct'"),
])
def test_bad_sweep_files_name_the_file_and_entry(tmp_path, body, expected):
    path = sweep_file(tmp_path, body)
    with pytest.raises(ScenarioError) as err:
        Sweep.load(path)
    assert expected in str(err.value) and "s.yaml" in str(err.value)


def test_every_case_checked_before_the_first_runs(tmp_path):
    """A value the component refuses (k < 0), deep in the grid: the error names the sweep file, the
    axis, the case and its overrides, and nothing was run (no table)."""
    s = Sweep.load(sweep_file(tmp_path, """
axes:
  object.M: [0.02, 0.04]
  k: {linked: [tip1.k, tip2.k], values: [1.0e5, -1.0]}
"""))
    out = tmp_path / "out"
    with pytest.raises(ScenarioError) as err:
        s.run(out=out)
    msg = str(err.value)
    assert "s.yaml" in msg and "axis 'k' = -1.0" in msg and "case 1 " in msg and "components.tip1.k=-1.0" in msg
    assert not out.exists()
    bad = Sweep.load(sweep_file(tmp_path, "axes: {tip1.kay: [1.0]}\n", "n.yaml"))
    with pytest.raises(ScenarioError, match=r"n.yaml.*axis 'tip1.kay'.*unknown parameter 'kay'"):
        bad.check()


def test_a_case_is_the_run_it_names(tmp_path):
    """The worker's cached structure with parameter values (p) gives the run a fresh scenario with the
    same overrides gives (bit for bit: the same DAE, the same p)."""
    s = Sweep.load(sweep_file(tmp_path, """
set: {simulation.stop_time: 0.1}
axes:
  k: {linked: [tip1.k, tip2.k], values: [1.0e5, 3.0e5]}
  tip1.r: [0.012]
"""))
    s.check()
    rows = [run_case(s.task(c)) for c in s.cases()]           # the second reuses the first's structure
    for case, row in zip(s.cases(), rows):
        fresh = prepare(Scenario.load(PAPER, case.overrides)).simulate()
        expected = metrics(fresh.summary(), fresh)
        for key in ("outcome", "reason", "min_normal_force", "max_friction_ratio", "rest_friction_ratio", "final_theta"):
            assert row[key] == expected[key], key
    assert rows[0]["final_theta"] != rows[1]["final_theta"]


def test_a_variant_axis_sets_its_own_overrides(tmp_path):
    """tips: {variants: {soft: {}, rigid: {tip1: {type: RigidTip, ...}, ...}}}: the values are the names,
    each sets its own overrides (a whole component: structural, one build per variant); the rigid
    cases really run rigid tips: their normal force is the constraint's multiplier, 2.1 N from t = 0 on,
    while the soft tips start from f = 0 (dx = 0) and press with 0.5 N at the first sample (5 ms)."""
    s = Sweep.load(sweep_file(tmp_path, """
set: {simulation.stop_time: 0.05}
axes:
  tips:
    variants:
      soft: {}
      rigid:
        tip1: {type: RigidTip, r: 0.010}
        tip2: {type: RigidTip, r: 0.020}
  object.M: [0.02, 0.04]
"""))
    cases = s.cases()
    assert [c.values["tips"] for c in cases] == ["soft", "soft", "rigid", "rigid"]
    assert cases[0].overrides == ["simulation.stop_time=0.05", "components.object.M=0.02"]
    rigid = cases[3]
    assert 'components.tip1={"type": "RigidTip", "r": 0.01}' in rigid.overrides
    params, structural = s.split(rigid.overrides)
    assert params == {"object.M": 0.04} and len(structural) == 3
    s.check()
    assert s.units["object.M"] == "kg" and s.units["tips"] == ""
    soft_row, rigid_row = run_case(s.task(cases[1])), run_case(s.task(rigid))
    assert rigid_row["min_normal_force"] > 1.5 > 0.75 > soft_row["min_normal_force"]


@pytest.mark.parametrize("path", sorted((SCENARIOS / "sweeps").glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_sweep_files_are_valid(path):
    s = Sweep.load(path)
    s.check()
    assert s.planned() and all(s.units[a.label] for a in s.axes if a.numeric and a.paths[0].startswith(("components.",
                                                                                                        "initial.")))


def test_the_engine_imports_no_scenario_files():
    """DESIGN.md's layers: the sweep engine (axes, plans, driver, executors, table) sits below the face
    and imports neither scenario files nor the CLI; only spec, check, case, run, maps and cli are the face's."""
    import ast
    folder = Path(__file__).resolve().parent.parent / "blindgrasp" / "sweep"
    face = {"spec", "check", "case", "run", "maps", "cli"}
    for module in ("axes", "threshold", "driver", "executors", "table"):
        tree = ast.parse((folder / f"{module}.py").read_text())
        names = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        names += [("." * n.level) + (n.module or "") for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        for name in names:
            assert not name.startswith("blindgrasp") and name.lstrip(".") not in face, (module, name)
            assert name.split(".")[0] not in ("matplotlib", "yaml", "pydantic"), (module, name)


def test_one_factor_at_a_time(tmp_path):
    """The base case, then each axis's values alone (the others at the base's own)."""
    s = Sweep.load(sweep_file(tmp_path, """
sampling: one_at_a_time
axes:
  k: {linked: [tip1.k, tip2.k], values: [1.0e5, 3.0e5]}
  initial.values.object.theta: [0.1]
  spin: {linked: [tip1.contact, tip2.contact], values: [coulomb]}
"""))
    cases = s.cases()
    assert [c.values for c in cases] == [{}, {"k": 1e5}, {"k": 3e5}, {"initial.values.object.theta": 0.1},
                                         {"spin": "coulomb"}]
    assert cases[0].overrides == [] and cases[3].overrides == ["initial.values.object.theta=0.1"]
    assert cases[4].overrides == ['components.tip1.contact="coulomb"', 'components.tip2.contact="coulomb"']


def test_derived_parameters_follow_the_case(tmp_path):
    """derived: object.I = M (w^2 + h^2) / 12 from each case's M and l1 = l2 (axes) and the base's h
    (50 mm), units and all ('40 g' given in set:); a name without a value anywhere is refused."""
    s = Sweep.load(sweep_file(tmp_path, """
set: {object.h: 50 mm}
axes:
  half: {linked: [object.l1, object.l2], values: [0.005, 0.013]}
  object.M: [0.001, 0.04]
derived:
  object.I: "{object.M} * (({object.l1} + {object.l2})**2 + {object.h}**2) / 12"
"""))
    for case in s.cases():
        M, w = case.values["object.M"], 2 * case.values["half"]
        [item] = [o for o in case.overrides if o.startswith("components.object.I=")]
        assert float(item.split("=")[1]) == pytest.approx(M * (w ** 2 + 0.05 ** 2) / 12, rel=1e-15)
    assert len(s.cases()) == 4
    bad = Sweep.load(sweep_file(tmp_path, "axes: {object.M: [0.04]}\nderived: {object.I: \"{tip1.mu_s} * 2\"}\n",
                                "b.yaml"))
    with pytest.raises(ScenarioError, match=r"\{tip1.mu_s\} has no value in this case"):
        bad.cases()
