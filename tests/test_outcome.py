"""The judged outcome: runs built to fail are judged right, through the CLI's exit status and
summary.json, and the summary's figures are what the results say."""
import json

import numpy as np
import pytest

from blindgrasp.results import read_csv
from blindgrasp.scenario import Scenario, ScenarioError
from blindgrasp.solver.outcome import JudgementSettings, friction_demand, judge, settling_time
from cli_inprocess import blindgrasp

NO_JIT = ["--set", "solver.jit=false"]     # these runs are short: compiling would cost more than it saves


def run_cli(scenario_dir, out, *sets):
    p = blindgrasp("run", scenario_dir / "paper_2d.yaml", "-o", out, *NO_JIT, *[a for s in sets for a in ("--set", s)])
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
    return p, summary


def test_paper_2d_converges_exit_0(tmp_path, scenario_dir):
    p, s = run_cli(scenario_dir, tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert s["outcome"] == "converged" and s["converged"] is True and s["contact_kept"] is True
    assert all(s["settled"].values()) and set(s["settled"]) == {
        "delta_f1", "delta_f2", "delta_lambda1", "delta_lambda2", "delta_N1", "delta_N2", "delta_M", "S",
        "theta", "dY"}
    assert "CONVERGED" in p.stdout and len(p.stdout.strip().splitlines()) >= 4     # a verdict, not one line


def test_small_internal_force_exceeds_friction_from_the_scenario(tmp_path, scenario_dir):
    p, s = run_cli(scenario_dir, tmp_path / "a", "components.controller.f_d=0.05", "simulation.stop_time=1")
    assert p.returncode == 1, p.stdout + p.stderr
    assert s["outcome"] == "friction_exceeded" and not s["converged"]
    mu = Scenario.load(scenario_dir / "paper_2d.yaml").model.judgement.friction_limit
    assert s["friction_limit"] == mu
    judged = max(s["friction"].values(), key=lambda d: d["time_over_limit"])
    assert judged["time_over_limit"] > 0.5 and s["max_friction_ratio"] > 5 * mu
    assert "slip" in s["reason"]
    # the same run judged against a friction coefficient the scenario sets higher is no longer exceeded
    p2, s2 = run_cli(scenario_dir, tmp_path / "b", "components.controller.f_d=0.05", "simulation.stop_time=1",
                     "judgement.friction_limit=50")
    assert s2["friction_limit"] == 50 and s2["outcome"] == "not_settled" and p2.returncode == 1


def test_soft_tips_do_not_settle_in_6_s(tmp_path, scenario_dir):
    p, s = run_cli(scenario_dir, tmp_path, "components.tip1.k=1e4", "components.tip2.k=1e4")
    assert p.returncode == 1, p.stdout + p.stderr
    assert s["outcome"] == "not_settled" and s["contact_kept"] and s["horizon"]["reached"] == 6.0
    assert s["settled"]["delta_N1"] is False and abs(s["final"]["delta_N1"]) > 0.1    # issue: -0.25
    assert s["settling_time"]["delta_N1"] is None                                      # never within 1e-3 N


def test_heavy_object_loses_contact_with_the_time(tmp_path, scenario_dir):
    p, s = run_cli(scenario_dir, tmp_path, "components.object.M=1", "simulation.stop_time=0.5")
    assert p.returncode == 3, p.stdout + p.stderr
    assert s["outcome"] == "contact_lost" and s["contact_kept"] is False
    assert s["contact_lost_tip"] == "tip2" and s["contact_lost_at"] == pytest.approx(0.06, abs=0.005)
    cols = read_csv(tmp_path / "results.csv")        # the results up to the loss are kept, and the loss
    samples = cols["event"] == 0                     # itself as the rows just before and after (event 1, 2)
    assert 0.05 < cols["time"][samples][-1] < s["contact_lost_at"]
    assert list(cols["event"][~samples]) == [1, 2] and np.all(cols["time"][~samples] == cols["time"][-1])
    assert cols["time"][-1] == pytest.approx(s["contact_lost_at"], rel=1e-12)
    assert cols["tip2.separated"][-2:].tolist() == [0, 1]
    assert f"t = {s['contact_lost_at']:.4g} s" in s["reason"] and "tip2" in s["reason"]


def test_a_raised_min_normal_force_is_a_judgement_not_a_separation(tmp_path, scenario_dir):
    """paper_2d's tip 1 presses with 0.492 N at its least: above a min_normal_force of 0.6 N it still
    touches, so the reason says the force fell below the threshold, not that contact was lost."""
    p, s = run_cli(scenario_dir, tmp_path, "judgement.min_normal_force=0.6", "simulation.stop_time=0.1")
    assert p.returncode == 3 and s["outcome"] == "contact_lost" and s["contact_lost_tip"] == "tip1"
    assert s["reason"].startswith("tip1's normal force fell below min_normal_force at t = ")
    assert "below judgement.min_normal_force = 0.6 N" in s["reason"] and "lost contact" not in s["reason"]


def test_solver_failure_writes_results_and_says_when(tmp_path, scenario_dir):
    p, s = run_cli(scenario_dir, tmp_path, "solver.max_num_steps=30")     # IDAS gives up in the first interval
    assert p.returncode == 4, p.stdout + p.stderr
    assert s["outcome"] == "failed" and s["status"] == "failed" and not s["converged"]
    cols = read_csv(tmp_path / "results.csv")                               # what it computed: t = 0
    assert cols["time"][-1] == s["horizon"]["reached"] == 0.0
    assert "IDAS failed between t = 0 s and" in s["reason"] and "TOO_MUCH_WORK" in s["reason"]
    assert "FAILED" in p.stdout


def test_failure_mid_run_is_judged_with_its_time(tmp_path):
    """x' = x^2, x(0) = 1 blows up at t = 1: the samples before it are kept, the summary says when."""
    import casadi as ca
    from blindgrasp.components.system import FlatSystem
    from blindgrasp.solver.simulate import Simulator, SolverOptions
    x, z = ca.SX.sym("x"), ca.SX.sym("z")
    flat = FlatSystem(x, z, ca.SX.sym("p", 0), ode=z * x, alg=z - x, x_names=["x"], z_names=["z"], p_names=[],
                      p_values=[], alg_descriptions=["z = x"], observed={}, energy=ca.SX(0),
                      dissipation=ca.SX(0), power_in=ca.SX(0))
    r = Simulator(flat, SolverOptions(reltol=1e-8, abstol=1e-10, max_num_steps=2000)).run([1.0], [1.0], [], 2.0, 201)
    r.info.update(stop_time=2.0, states=["x"])
    s = r.summary()
    assert s["outcome"] == "failed" and 0.85 < s["horizon"]["reached"] <= 1.0
    assert f"t = {s['horizon']['reached']:.4g} s of 2 s" in s["reason"] and "IDAS failed between" in s["reason"]
    r.to_csv(tmp_path / "results.csv")
    assert read_csv(tmp_path / "results.csv")["time"][-1] == r.time[-1]


def test_summary_figures_are_what_the_results_say(paper_2d):
    _, result = paper_2d
    s = result.summary()
    c, t = result.columns, result.time
    later = t > 0
    assert s["min_normal_force"] == min(c["tip1.f"][later].min(), c["tip2.f"][later].min())
    # the friction ratio: |lambda|/f where f > 1 % of its peak; the 0/0 at t = 0 does not count
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = [np.abs(c[f"lambda{i}"]) / c[f"f{i}"] for i in (1, 2)]
    ok = [later & (c[f"f{i}"] > 0.01 * c[f"f{i}"][later].max()) for i in (1, 2)]
    assert s["max_friction_ratio"] == pytest.approx(max(ratio[i][ok[i]].max() for i in range(2)))
    assert 0.5 < s["max_friction_ratio"] < 2
    # settling time: after it, |q| stays within its tolerance to the end; just before, it does not
    for name, ts in s["settling_time"].items():
        tol = s["tolerances"][name]
        q = c[name] - (c[name][-1] if name in ("theta", "dY") else 0)
        k = int(np.searchsorted(t, ts - 1e-12))
        assert np.all(np.abs(q[k:]) <= tol) and (k == 0 or abs(q[k - 1]) > tol), name
    assert s["final"]["theta"] == c["theta"][-1] and s["final"]["object.x[1]"] == c["object.x[1]"][-1]
    assert s["solver"]["steps"] > 100 and s["solver"]["function_evaluations"] >= s["solver"]["steps"]
    assert s["solver"]["jacobian_evaluations"] > 0 and s["solver"]["reltol"] == 1e-10
    assert set(s["timing"]) == {"setup", "compile", "integrate", "write"} and s["timing"]["integrate"] > 0
    assert s["scenario"]["name"] == "paper_2d" and len(s["scenario"]["sha256"]) == 64
    json.dumps(s, allow_nan=False)                   # plain JSON: no NaN, no numpy types
    # judged again with other settings: a tighter delta_N1 band is no longer met, a looser mu
    strict = result.summary(JudgementSettings(tolerances={"delta_N1": 1e-9}, friction_limit=2.0))
    assert strict["outcome"] == "not_settled" and strict["settled"]["delta_N1"] is False
    assert strict["friction_limit"] == 2.0 and strict["friction"]["tip1"]["time_over_limit"] == 0.0


def test_settling_time_definition():
    t = np.linspace(0, 1, 11)
    q = np.array([5, -3, 2, 0.5, -0.2, 0.05, 0.01, 0, 0, 0, 0.0])
    assert settling_time(t, q, 0.1, 0.0) == pytest.approx(0.5)       # last outside the band at 0.4
    assert settling_time(t, q, 10, 0.0) == 0.0
    assert settling_time(t, np.r_[q[:-1], 1.0], 0.1, 0.0) is None     # ends outside: not settled


def test_friction_ratio_ignores_vanishing_normal_force():
    t = np.linspace(0, 0.1, 21)
    f = np.r_[1e-30, np.full(20, 2.0)]
    lam = np.r_[0.33, np.full(20, 0.5)]
    d = friction_demand(t, f, lam, 1.0, JudgementSettings())
    assert d["max_ratio"] == pytest.approx(0.25) and d["time_over_limit"] == 0.0    # not 3.3e29


def test_friction_grace_tolerates_a_micro_slip_only():
    from blindgrasp.solver import Result
    t = np.linspace(0, 1, 201)
    f = np.full_like(t, 2.0)
    for over, expected in ((1, "converged"), (10, "friction_exceeded")):
        lam = np.full_like(t, 0.2)
        lam[1:1 + over] = 3.0                                     # |lambda|/f = 1.5 > mu for `over` samples
        r = Result(t, {"time": t, "tip1.f": f, "tip1.lambda": lam, "x": np.ones_like(t)},
                   info={"tips": ["tip1"], "states": ["x"], "stop_time": 1.0})
        s = judge(r, JudgementSettings(friction_limit=1.0, friction_grace=0.02))
        assert s["outcome"] == expected and s["max_friction_ratio"] == pytest.approx(1.5)


def test_judgement_section_is_checked(scenario_dir):
    with pytest.raises(ScenarioError, match="judgement.tolerances"):
        Scenario.load(scenario_dir / "paper_2d.yaml", ["judgement.tolerances={delta_Q: 1}"])
    with pytest.raises(ScenarioError, match="judgement.window"):
        Scenario.load(scenario_dir / "paper_2d.yaml", ["judgement.window=2"])
    sc = Scenario.load(scenario_dir / "paper_2d.yaml", ["judgement.tolerances={delta_N1: 0.5}"])
    settings = sc.problem().judgement
    assert settings.tolerance("delta_N1") == 0.5 and settings.tolerance("delta_N2") == 1e-3


def test_mode_log_slip_that_recovers_is_fine_separation_is_not():
    """With hybrid contact modes (Result.events): a slip and re-stick keeps the grasp, a separation loses it."""
    from blindgrasp.solver import Result
    t = np.linspace(0, 1, 201)
    cols = {"time": t, "tip1.f": np.full_like(t, 2.0), "tip1.lambda": np.full_like(t, 0.2), "x": np.ones_like(t)}
    info = {"tips": ["tip1"], "states": ["x"], "stop_time": 1.0}
    slip = [{"time": 0.01, "component": "tip1", "before": "stick", "after": "slip", "why": "|lambda| reached mu_s f"},
            {"time": 0.02, "component": "tip1", "before": "slip", "after": "stick", "why": "slip velocity reached 0"}]
    r = Result(t, cols, info=info, stats={"contacts": {"tip1": {"time_in_slip": 0.01}}})
    r.events = slip
    s = judge(r)
    assert s["outcome"] == "converged" and s["events"] == slip and "slipped for 0.01 s" in s["reason"]
    r.events = slip + [{"time": 0.4321, "component": "tip1", "before": "stick", "after": "separated",
                        "why": "dx reached 0"}]
    s = judge(r)
    assert s["outcome"] == "contact_lost" and s["contact_lost_at"] == 0.4321 and "dx reached 0" in s["reason"]


@pytest.mark.parametrize("law, k", [("hertz", 1.3e4), ("linear", 550.0)])
def test_each_force_law_grasp_is_judged_converged(scenario_dir, law, k):
    """paper_2d with Hertz (k dx^1.5) and linear (k dx) tips, k giving the paper's deformation at
    1 N: over the paper's 6 s the grasp keeps contact and is judged converged (paper's law: above)."""
    from blindgrasp.runner import prepare
    from blindgrasp.scenario import Scenario

    sets = [f"components.{tip}.{key}={value}" for tip in ("tip1", "tip2")
            for key, value in (("law", law), ("k", k))] + ["solver.jit=false"]
    s = prepare(Scenario.load(scenario_dir / "paper_2d.yaml", sets)).simulate().summary()
    assert s["contact_kept"] and s["min_normal_force"] > 0.3
    assert s["outcome"] == "converged", s["reason"]
