"""Sweeps that run: the same table on the process pool and on a Dask LocalCluster, nothing lost when
the driver or a worker is killed (--resume), hanging and crashing cases as failed rows, the CLI."""
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from blindgrasp.cli import main
from blindgrasp.sweep import Sweep
from blindgrasp.sweep.case import TEST_ABORT
from blindgrasp.sweep.executors import DaskExecutor, PoolExecutor

PAPER = Path(__file__).resolve().parent.parent / "scenarios" / "paper_2d.yaml"
TIMING = {"wall_time", "sim_time", "simulate_time"}          # the only columns that depend on the machine's load


def write(tmp_path, name, body):
    path = tmp_path / name
    path.write_text(f"name: {path.stem}\nextends: {PAPER}\n" + body)
    return path


GRID = """
set: {simulation.stop_time: 0.1}
axes:
  k: {linked: [tip1.k, tip2.k], log: [1.0e4, 1.0e7], n: 8}
  object.M: {lin: [0.01, 0.08], n: 8}
"""


def rows(table):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in table.to_pylist()]


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("grid")
    path = write(tmp, "grid64.yaml", GRID)
    table = Sweep.load(path).run(PoolExecutor(2), tmp / "pool")
    return path, table


def test_pool_and_dask_give_the_same_table(grid, tmp_path):
    path, pool = grid
    assert pool.num_rows == 64 and [r["case"] for r in pool.to_pylist()] == [str(k) for k in range(64)]
    assert {r["outcome"] for r in pool.to_pylist()} <= {"converged", "not_settled", "friction_exceeded", "contact_lost"}
    dask = Sweep.load(path).run(DaskExecutor(local_workers=2), tmp_path / "dask")
    assert rows(dask) == rows(pool)
    # the cases differ from each other (the table is not 64 copies of one run)
    assert len({r["final_theta"] for r in pool.to_pylist()}) == 64


def test_an_existing_scheduler(tmp_path, capsys):
    """--scheduler tcp://HOST:PORT: a cluster started elsewhere (here a LocalCluster of 1 worker)."""
    from distributed import LocalCluster
    path = write(tmp_path, "four.yaml", "set: {simulation.stop_time: 0.05}\naxes: {tip1.k: [1.0e5, 2.0e5, 3.0e5]}\n")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert main(["sweep", str(path), "-o", str(tmp_path / "o"), "--scheduler", cluster.scheduler_address,
                     "-q", "--no-plots"]) == 0
    assert "3 cases (0 failed)" in capsys.readouterr().out
    local = Sweep.load(path).run(PoolExecutor(1), tmp_path / "pool")
    assert rows(pq.read_table(tmp_path / "o" / "results.parquet")) == rows(local)


def _journal(out: Path) -> int:
    return len(list((out / "parts").glob("*.parquet"))) if (out / "parts").exists() else 0


def _cli(*args, env=None):
    return subprocess.Popen([sys.executable, "-m", "blindgrasp.cli", "sweep", *map(str, args), "-q", "--no-plots"],
                            env={**os.environ, **(env or {})}, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def _until(cond, timeout=120):
    t0 = time.monotonic()
    while not cond():
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.02)


def test_driver_killed_then_resumed_equals_the_uninterrupted_table(grid, tmp_path):
    path, pool = grid
    out = tmp_path / "killed"
    proc = _cli(path, "-o", out, "-j", "2")
    _until(lambda: _journal(out) >= 10)
    os.killpg(proc.pid, signal.SIGKILL)           # the driver and its workers, as a crashed machine
    proc.wait()
    before = {r["case"]: r for r in pq.ParquetDataset(out / "parts").read().to_pylist()}
    assert 10 <= len(before) < 64 and not (out / "results.parquet").exists()
    done = _cli(path, "-o", out, "-j", "2", "--resume")
    stdout, stderr = done.communicate(timeout=300)
    assert done.returncode == 0, stderr
    assert f"{len(before)} from the earlier run" in stdout
    table = pq.read_table(out / "results.parquet")
    assert rows(table) == rows(pool)              # no case missing, none twice, the same values
    again = {r["case"]: r for r in table.to_pylist()}
    # the finished cases were not run again: their rows (wall times included) are the journal's
    assert all(again[k]["wall_time"] == r["wall_time"] for k, r in before.items())
    assert _journal(out) == 0
    # a second --resume has nothing left to run; a plain run refuses the used directory
    assert main(["sweep", str(path), "-o", str(out), "--resume", "-q", "--no-plots"]) == 0
    assert pq.read_table(out / "results.parquet").num_rows == 64
    assert main(["sweep", str(path), "-o", str(out), "-q", "--no-plots"]) == 2


def test_a_killed_worker_costs_nothing(grid, tmp_path):
    """SIGKILL to the worker running a case: the pool's cases are run again on fresh workers, the
    table equals the uninterrupted one, no failed row."""
    path, pool = grid
    # the workers' markers in a TMPDIR of their own, short: the pool's forkserver puts its AF_UNIX
    # socket there (at most 107 bytes of path; pytest-xdist's tmp_path is longer)
    out, markers = tmp_path / "worker", Path(tempfile.mkdtemp(prefix="bg-", dir="/tmp"))
    proc = _cli(path, "-o", out, "-j", "2", env={"TMPDIR": str(markers)})
    _until(lambda: _journal(out) >= 8 or proc.poll() is not None)
    assert proc.poll() is None, proc.communicate()
    victim = None
    def running():
        nonlocal victim
        marks = [m for d in markers.glob("blindgrasp-sweep-*") for m in d.iterdir()]
        victim = int(marks[0].name) if marks else None
        return victim is not None
    _until(running)
    os.kill(victim, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=300)
    shutil.rmtree(markers, ignore_errors=True)
    assert proc.returncode == 0, stderr
    assert rows(pq.read_table(out / "results.parquet")) == rows(pool)


def test_a_pool_broken_between_wait_and_submit_is_replaced():
    """The driver submits after a wait that returned other cases, and a worker dies in between (the
    CI race of a killed worker): the submit goes to a fresh pool, the dead case is "lost" (retried)."""
    ex = PoolExecutor(1)
    ex.start()
    try:
        dying = ex.submit(os._exit, 1, "dies")
        assert ex.wait([dying], timeout=60) == {dying}      # broken now; the driver has not asked yet
        fine = ex.submit(abs, -3, "after")
        assert ex.outcome(dying) == ("lost", "worker process exited with status 1")
        assert ex.wait([fine], timeout=60) == {fine} and ex.outcome(fine) == ("ok", 3)
    finally:
        ex.close()


FRICTION = Path(__file__).resolve().parent.parent / "scenarios" / "paper_2d_friction.yaml"


def test_hanging_crashing_and_overrunning_cases_are_failed_rows(tmp_path):
    """A wall budget of 0.2 s on a 200 s horizon (Coulomb tips at mu = 0.25 creep for seconds: about
    0.45 s of IDA steps and events on an idle core, 0.01 s for the 0.02 s horizon, which keeps 20x
    of margin for a loaded machine),
    a case that aborts its worker (os.abort, as a segfault in compiled code would) and one that hangs
    where no wall budget is checked (a sleep; the pool's case timeout kills its worker), both via
    the test hook: failed rows with the reason; the rest of the sweep runs."""
    path = tmp_path / "bad.yaml"
    path.write_text(f"name: bad\nextends: {FRICTION}\n" + """
set: {simulation.max_wall_time: 0.2, simulation.output_interval: 0.01,
     tip1.mu_s: 0.25, tip1.mu_k: 0.25, tip2.mu_s: 0.25, tip2.mu_k: 0.25}
axes:
  simulation.stop_time: [0.02, 200]
  tip1.k: [2.0e5, 3.0e5, 4.0e5]
""")
    table = {}
    # by the second sweep the DAE is compiled (cached): a case takes < 0.5 s (prepare in a worker forked
    # from the preloaded forkserver, then at most the 0.2 s budget), a quarter of the hang timeout
    for hook, timeout in (("abort", None), ("hang", 2.0)):
        os.environ[TEST_ABORT] = f"{hook}:components.tip1.k=300000.0"
        try:
            table[hook] = Sweep.load(path).run(PoolExecutor(2, case_timeout=timeout), tmp_path / hook)
        finally:
            del os.environ[TEST_ABORT]
    for hook, reason in (("abort", "killed by SIGABRT while running this case (2 times)"),
                         ("hang", "hung: no answer after 2 s (--case-timeout); worker killed")):
        got = {(r["simulation.stop_time"], r["tip1.k"]): r for r in table[hook].to_pylist()}
        assert len(got) == 6
        for stop in (0.02, 200.0):
            assert got[(stop, 3e5)]["outcome"] == "failed" and reason in got[(stop, 3e5)]["reason"]
        for k in (2e5, 4e5):
            assert got[(0.02, k)]["outcome"] != "failed", got[(0.02, k)]["reason"]
            overrun = got[(200.0, k)]
            assert overrun["outcome"] == "failed" and "exceeded max_wall_time = 0.2 s" in overrun["reason"]
            # stopped at its budget: the integration ran 0.2 s (+ the step that crossed it), not 0.45 s
            # (wall_time may hold the DAE's compile: the first case of its structure in a worker)
            assert overrun["sim_time"] < 0.4, overrun["sim_time"]


def test_cli_validate_and_bad_sweep_files(tmp_path, capsys):
    good = write(tmp_path, "g.yaml", "axes: {tip1.k: [1.0e5, 2.0e5]}\n")
    assert main(["validate", str(good)]) == 0
    assert "2 cases, every case's overrides checked" in capsys.readouterr().out
    bad = write(tmp_path, "b.yaml", "axes: {tip1.k: [1.0e5, -2.0e5]}\n")
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "b.yaml" in err and "axis 'tip1.k' = -200000.0" in err and "case 1" in err
    assert main(["sweep", str(bad), "-o", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o" / "manifest.json").exists()
    assert main(["sweep", str(good)]) == 2
    assert "expected a sweep file and -o DIR" in capsys.readouterr().err
