"""Threshold searches: the smallest mu that holds paper_2d_friction's grasp, to 1e-4 in 14 runs, is
the grasp's own friction demand at rest; as a curve over the object's mass, one bisection per mass."""
from pathlib import Path

from blindgrasp.sweep import Sweep
from blindgrasp.sweep.executors import PoolExecutor
from blindgrasp.sweep.threshold import Bisection

SWEEPS = Path(__file__).resolve().parent.parent / "scenarios" / "sweeps"


def test_bisection_brackets_a_known_boundary():
    """The plan alone against a step at 0.4321: both ends, then halvings; the bracket holds the step."""
    b = Bisection(0, "x", {}, (0.0, 1.0), 1e-3, False, {"converged"})
    todo, n = b.start(), 0
    while todo:
        p = todo.pop()
        n += 1
        todo += b.feed(p, {"outcome": "converged" if p.values["x"] >= 0.4321 else "not_settled"})
    r = b.result()
    assert r["not_holding"] < 0.4321 <= r["boundary"] and r["width"] <= 1e-3 and r["holds_above"]
    assert n == 2 + 10                      # 2^-10 < 1e-3 <= 2^-9
    none = Bisection(0, "x", {}, (0.0, 1.0), 1e-3, False, {"converged"})
    for p in none.start():
        assert none.feed(p, {"outcome": "converged"}) == []
    assert none.result()["boundary"] is None and "both ends hold" in none.result()["note"]


def rows_of(table):
    return {r["case"]: r for r in table.to_pylist()}


def test_smallest_mu_that_holds_is_the_friction_demand_at_rest(tmp_path):
    """At the boundary the tip at rest sticks at the edge of its friction cone: the holding run's
    |lambda_1|/f_1 at the end equals its mu, and runs just below creep (|lambda|/f = mu_k = mu, the
    loop never settles). So the boundary and the settled grasp's demand agree to the bracket's width
    (1e-4) plus the demand's own drift with mu over it (d(demand)/d(mu) ~ 1e-3, so < 1e-7)."""
    sweep = Sweep.load(SWEEPS / "friction_threshold.yaml")
    table = sweep.run(PoolExecutor(2), tmp_path / "mu")
    (b,) = sweep.run_summary["boundary"]
    assert b["runs"] == table.num_rows <= 14 and b["width"] <= 1e-4 and b["holds_above"]
    rows = rows_of(table)
    holding = min((r for r in rows.values() if r["outcome"] == "converged"), key=lambda r: r["mu"])
    assert holding["mu"] == b["boundary"]
    assert abs(b["boundary"] - holding["rest_friction_ratio"]) <= 1e-4
    # every holding run needs the same friction at rest, and less than its mu
    demands = [r["rest_friction_ratio"] for r in rows.values() if r["outcome"] == "converged"]
    assert max(demands) - min(demands) < 1e-3
    assert all(r["rest_friction_ratio"] <= r["mu"] + 1e-9 for r in rows.values() if r["outcome"] == "converged")
    assert 0.3164 < b["boundary"] < 0.3203          # docs/contact-modes.md's bracket, found by hand
    # --resume replays the search from the table: no run, the same boundary
    again = sweep.run(PoolExecutor(2), tmp_path / "mu", resume=True)
    assert sweep.run_summary["resumed"] == b["runs"] and sweep.run_summary["boundary"] == [b]
    assert again.to_pylist() == table.to_pylist()


def test_threshold_curve_over_mass(tmp_path):
    """One bisection per mass, in flight together: each boundary is that mass's own demand at rest (to
    its 1e-3 tolerance), and the demand depends on the mass: the curve is monotonic and spans many
    tolerances (it falls with M, 0.35 at 20 g to 0.30 at 50 g: scenarios/sweeps/friction_threshold_mass.yaml)."""
    sweep = Sweep.load(SWEEPS / "friction_threshold_mass.yaml")
    table = sweep.run(PoolExecutor(2), tmp_path / "curve")
    rows = list(table.to_pylist())
    curve = sorted(sweep.run_summary["boundary"], key=lambda b: b["object.M"])
    assert [b["object.M"] for b in curve] == [0.02, 0.03, 0.04, 0.05]
    for b in curve:
        assert b["width"] <= 1e-3 and b["runs"] <= 12
        mine = [r for r in rows if r["group"] == b["group"] and r["outcome"] == "converged"]
        at = min(mine, key=lambda r: r["mu"])
        assert at["mu"] == b["boundary"] and abs(b["boundary"] - at["rest_friction_ratio"]) <= 1e-3
    mus = [b["boundary"] for b in curve]
    assert mus in (sorted(mus), sorted(mus, reverse=True)) and abs(mus[-1] - mus[0]) > 10e-3
    assert (tmp_path / "curve" / "boundary.json").exists()
    from blindgrasp.sweep import maps
    ((path, fig),) = maps.figures(tmp_path / "curve")
    ax = fig.axes[0]
    assert path.name == "boundary.png" and ax.get_xlabel() == "object.M [kg]" and ax.get_ylabel() == "mu [1]"
    assert list(ax.lines[0].get_ydata()) == mus
