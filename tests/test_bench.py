"""`python -m blindgrasp.bench.radau` times what `blindgrasp run` integrates, or prints no figure: every run
it timed ends at the run's theta(T) (bench/check.py), and a reference it does not reproduce refuses."""
import re
import subprocess
import sys

import pytest

from blindgrasp.bench.check import EXIT_REFUSED
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario

from conftest import SCENARIOS

HORIZON = 0.1          # the tips loading: theta moves by ~1e-4 rad, 2/3 of the 6 s run's IDAS steps


def bench(*args):
    return subprocess.run([sys.executable, "-m", "blindgrasp.bench.radau", "--stop", str(HORIZON), "--repeat", "1",
                           "--radau-repeat", "0", *map(str, args)], capture_output=True, text=True)


@pytest.fixture(scope="module")
def run_theta():
    """theta(T) as `blindgrasp run` computes it (runner.prepare(...).simulate()), and its excursion."""
    r = prepare(Scenario.load(SCENARIOS / "paper_2d.yaml", [f"simulation.stop_time={HORIZON}"])).simulate()
    assert r.ok
    theta = r.columns["object.theta"]
    return theta[-1], abs(theta[-1] - theta[0])


def test_bench_checks_its_runs_against_blindgrasp_run(run_theta):
    """The figures come after the check line, whose reference is the run's theta(T) to the last
    printed digit; the integrator moved the system (theta is not its start value)."""
    theta, moved = run_theta
    p = bench()
    assert p.returncode == 0, p.stderr
    out = p.stdout
    assert out.startswith("warming the compile cache")
    check = re.search(r"checked: theta\(([\d.]+) s\) of every run timed = blindgrasp run's (\S+) rad \(to (\S+):", out)
    assert check, out
    assert float(check[1]) == HORIZON and float(check[2]) == pytest.approx(theta, rel=1e-11, abs=0)
    assert float(check[3]) < 1e-3 * moved                 # the check tells a run that stood still
    figures = [line for line in out.splitlines() if "real time" in line]
    assert len(figures) == 3 and out.index(check[0]) < out.index(figures[0])


def test_bench_refuses_a_reference_it_does_not_reproduce(run_theta):
    """--expect a theta(T) off by 1e-6 rad (far beyond the tolerance, far below theta's motion):
    exit status 3, the reason on stderr, not one figure on stdout."""
    theta, _ = run_theta
    p = bench("--expect", theta + 1e-6)
    assert p.returncode == EXIT_REFUSED, (p.returncode, p.stdout, p.stderr)
    assert "benchmark refused" in p.stderr and "--expect" in p.stderr
    assert "real time" not in p.stdout and "ratio" not in p.stdout
