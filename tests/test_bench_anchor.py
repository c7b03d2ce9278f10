"""The anchor of `python -m blindgrasp.bench.anchor` (paper_2d written out by hand as one DAE) is
the system `blindgrasp run` integrates: its theta(t) equals the run's at every output sample to a
bound from the tolerances, a wrong parameter in it does not, and the benchmark refuses (exit 3, no
figure) when the reference is not reproduced."""
import re
import subprocess
import sys

import numpy as np
import pytest

from blindgrasp.bench.anchor import X_NAMES, Z_NAMES, Anchor, anchor_dae, check_trajectory
from blindgrasp.bench.check import EXIT_REFUSED, Refused, tolerance
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario

from conftest import SCENARIOS

HORIZON = 0.5          # the tips load and the object starts to turn: theta moves by ~1e-3 rad


@pytest.fixture(scope="module")
def reference():
    """blindgrasp run's trajectory over HORIZON (runner.prepare(...).simulate()) and its bound:
    each of the run's IDAS steps holds theta's local error to reltol |theta| + abstol, the anchor's
    IDAS too; their global errors, hence their difference, stay below the sum over the steps."""
    prepared = prepare(Scenario.load(SCENARIOS / "paper_2d.yaml", [f"simulation.stop_time={HORIZON}"]))
    result = prepared.simulate()
    assert result.ok, result.message
    o = prepared.problem.solver
    return prepared, result, tolerance(result, o.reltol, o.abstol)


def anchor_theta(prepared, result, change=None):
    """The anchor on CasADi's IDAS (SX VM: the same operations as compiled) with the run's options."""
    anchor = Anchor(prepared, result)
    if change:
        name, factor = change
        anchor.p[anchor.p_names.index(name)] *= factor
    _, theta, steps = anchor.idas(prepared.problem.solver, jit=False)()
    assert steps > 100
    return theta


def test_anchor_is_the_minimal_dae_of_the_run():
    """16 states and 10 algebraic variables (accelerations, multipliers), the project's names; the
    project's extra states are the contact modes' discrete ones."""
    dae, names = anchor_dae()
    assert dae["x"].numel() == len(X_NAMES) == 16 and dae["z"].numel() == len(Z_NAMES) == 10
    assert dae["alg"].numel() == 10 and len(names) == dae["p"].numel()


def test_anchor_reproduces_blindgrasp_runs_theta(reference):
    """At every output sample to the bound; the bound is far below theta's motion (it would tell a
    system that stood still or turned otherwise)."""
    prepared, result, bound = reference
    ref = result.columns["object.theta"]
    theta = anchor_theta(prepared, result)
    assert check_trajectory("anchor", theta, ref, bound) <= bound
    assert bound < 1e-3 * np.max(np.abs(ref - ref[0]))


def test_anchor_with_another_tip_viscosity_is_refused(reference):
    """The check can fail: tip 1's c_Delta 1 % off moves theta beyond the bound."""
    prepared, result, bound = reference
    theta = anchor_theta(prepared, result, ("tip1.c", 1.01))
    with pytest.raises(Refused, match="not the same system"):
        check_trajectory("anchor", theta, result.columns["object.theta"], bound)


def bench(*args):
    return subprocess.run([sys.executable, "-m", "blindgrasp.bench.anchor", "--stop", "0.1", "--pairs", "1",
                           *map(str, args)], capture_output=True, text=True)


def test_bench_anchor_checks_before_it_prints():
    """Both tolerances: each anchor's check line first, then (a), (b), (c) and two ratios per rtol."""
    p = bench()
    assert p.returncode == 0, p.stderr
    out = p.stdout
    checks = re.findall(r"rtol (\S+): anchor, .*: max \|theta - blindgrasp run's\| .* = (\S+) rad \(bound (\S+)\)", out)
    assert len(checks) == 4 and all(float(e) <= float(b) for _, e, b in checks)
    figures = [line for line in out.splitlines() if "real time" in line]
    assert len(figures) == 6 and len(re.findall("ratio project / anchor", out)) == 4
    assert out.index("checked:") < out.index(figures[0])


def test_bench_anchor_refuses_a_wrong_expectation():
    """--expect a theta(T) off by 1e-6 rad (beyond the tolerance, below theta's motion): exit
    status 3, the reason on stderr, no figure."""
    run = prepare(Scenario.load(SCENARIOS / "paper_2d.yaml", ["simulation.stop_time=0.1"])).simulate()
    p = bench("--expect", float(run.columns["object.theta"][-1]) + 1e-6, "--no-driver")
    assert p.returncode == EXIT_REFUSED, (p.returncode, p.stdout, p.stderr)
    assert "benchmark refused" in p.stderr and "--expect" in p.stderr
    assert "real time" not in p.stdout and "ratio" not in p.stdout
