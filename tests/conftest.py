import os
from pathlib import Path

import pytest

from blindgrasp.fmu.controller import export_controller
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
# The tests' FMUs and plant-slave steps at -O0 (fmu/codegen.py OPT_ENV; the same numbers): a fresh cache compiles every one,
# and the compile, not the few steps a test takes, is their cost. CLI subprocesses inherit it.
os.environ.setdefault("BLINDGRASP_FMU_OPT", "-O0")
# A background compile starts at once (solver/cache.py WORKER_DELAY; read at each start, so also for
# the compiles this process starts): a test that waits for one would otherwise sleep 3 s first.
os.environ.setdefault("BLINDGRASP_COMPILE_DELAY", "0")


@pytest.hookimpl(tryfirst=True)        # before pytest-xdist reads the groups (--dist loadgroup)
def pytest_collection_modifyitems(items):
    """The `slow` tests first: under pytest-xdist the longest runs start at once, beside the rest,
    instead of ending the run alone (the order is the same in every worker, as xdist needs). A test
    that uses a fixture of module (or class) scope runs on the worker of its module's other such
    tests (an xdist_group per module): the fixture is computed once, not on every worker."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
    for item in items:
        if item.get_closest_marker("xdist_group") is None and _shares_a_fixture(item):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))


def _shares_a_fixture(item) -> bool:
    info = getattr(item, "_fixtureinfo", None)
    return info is not None and any(defs[-1].scope in ("module", "class", "package")
                                    for defs in info.name2fixturedefs.values() if defs)


@pytest.fixture(scope="session", autouse=True)
def compile_cache(tmp_path_factory):
    """The tests compile into a cache of their own (solver/cache.py), never the user's, one per test
    run: under pytest-xdist a worker's base temp is <run's base temp>/gwN, so all workers share
    <run's base temp>/compile-cache (a DAE is compiled once for them all; the cache is safe under
    concurrency). CLI subprocesses inherit it."""
    base = tmp_path_factory.getbasetemp()
    path = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "compile-cache"
    path.mkdir(exist_ok=True)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("BLINDGRASP_CACHE_DIR", str(path))
        _compile_paper_2d(path)
        yield path


def _compile_paper_2d(path):
    """paper_2d's IDA driver and DAE (most tests run it, with other parameters and horizons: one
    library each) compiled now, once for all workers (the cache's lock per entry: the others wait,
    then load it; the second worker starts with the other one, so that both compile at once): a miss
    would run on the VM and compile at idle priority, which gets no CPU while the workers keep every
    core busy."""
    prepared = prepare(Scenario.load(SCENARIOS / "paper_2d.yaml"))
    builds = [prepared.simulator.driver,     # what runs use (events on IDA's steps); engine idas:
              lambda: prepared.simulator.integrator(prepared.problem.output_interval, 1, restart=True, wait=True)]
    if int(os.environ.get("PYTEST_XDIST_WORKER", "gw0")[2:]) % 2:
        builds.reverse()
    for build in builds:
        build()


@pytest.fixture(scope="session")
def scenario_dir():
    return SCENARIOS


@pytest.fixture(scope="session")
def paper_2d_4ms():
    """paper_2d sampled every 4 ms: the Jacobian-coupled co-simulation's problem (tests/test_coupling.py,
    tests/test_fused.py), its communication step the output interval."""
    return Scenario.load(SCENARIOS / "paper_2d.yaml", ["simulation.output_interval=0.004"]).problem()


@pytest.fixture(scope="session")
def controller_fmus(paper_2d_4ms, tmp_path_factory):
    """paper_2d_4ms's controller as Co-Simulation FMUs, by FMI version (2, 3)."""
    d = tmp_path_factory.mktemp("controller_fmus")
    return {v: export_controller(paper_2d_4ms, d / f"controller{v}.fmu", v) for v in (2, 3)}


def _run(name):
    prepared = prepare(Scenario.load(SCENARIOS / f"{name}.yaml"))
    return prepared, prepared.simulate()


@pytest.fixture(scope="session")
def paper_2d():
    return _run("paper_2d")


@pytest.fixture(scope="session")
def paper_2d_parallel():
    return _run("paper_2d_parallel")


@pytest.fixture(params=["paper_2d", "paper_2d_parallel"])
def any_2d(request, paper_2d, paper_2d_parallel):
    return {"paper_2d": paper_2d, "paper_2d_parallel": paper_2d_parallel}[request.param]
