"""Where the cases run: a local process pool (default), a Dask LocalCluster, or an existing
dask.distributed cluster. One interface, so that the driver has one code path:

    start()                          start the workers
    capacity                         cases to keep submitted at once
    submit(fn, task, key) -> handle  run fn(task) somewhere
    wait(handles, timeout) -> done   the handles finished (at least one, or none after timeout)
    outcome(handle) -> (kind, value) ("ok", row) | ("lost", reason): the worker died running it, retry
                                     once | ("dead", reason): a failed row at once | ("again", reason):
                                     it ran beside a worker that died | ("queued", reason): it had not
                                     started (both resubmitted)
    close()

A worker that dies (a segfault in compiled code, os.abort, SIGKILL) costs only the case it ran:
the pool's other cases are resubmitted and the dead one is retried once on a fresh worker; if it
kills that one too it is a failed row. A case running longer than the pool's case_timeout (hung in
code that never checks simulation.max_wall_time) has its worker killed and is a failed row at once. Dask retries on its own (distributed.scheduler.allowed-failures,
1 for --dask-local) and then raises KilledWorker: the same failed row.
Engine layer: imports nothing of scenarios or the solver.
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import tempfile
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path


# What a case imports (the scenario and solver layers, CasADi, NumPy: ~0.6 s of CPU), imported once by
# the forkserver, so that every worker (and every fresh one after a crash or a hang) starts forked
# from it instead of importing them again. Named, not imported here: the engine layer stays below.
PRELOAD = ["blindgrasp.sweep.case", "blindgrasp.runner", "blindgrasp.scenario"]


def _marked_call(markers: str, fn, task, key: str):
    """Run fn(task) in a pool worker with a marker file naming the case (what a dead worker ran)."""
    mark = Path(markers) / str(os.getpid())
    mark.write_text(key)
    try:
        return fn(task)
    finally:
        mark.unlink(missing_ok=True)


def _watch(driver: int):
    """In each pool worker: exit when the driver is gone (SIGKILL, a crashed machine's session), so
    that no idle worker outlives it (a worker holds both ends of its task queue: it sees no EOF)."""
    import threading
    import time

    def loop():
        while True:
            time.sleep(1.0)
            try:
                os.kill(driver, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:
                pass

    threading.Thread(target=loop, daemon=True, name="blindgrasp-driver-watch").start()


def _describe(code) -> str:
    if code is None:
        return "worker process died"
    if code < 0:
        try:
            return f"worker process killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"worker process killed by signal {-code}"
    return f"worker process exited with status {code}"


class PoolExecutor:
    """concurrent.futures.ProcessPoolExecutor with `spawn` (or forkserver) workers."""

    name = "process pool"

    def __init__(self, workers: int = 2, context: str | None = None, case_timeout: float | None = None):
        """case_timeout [s]: a case still running after this long hangs (in code that never checks its
        wall budget): its worker is killed and the case is a failed row (not retried)."""
        if workers < 1:
            raise ValueError(f"-j {workers}: expected at least 1 worker")
        self.workers = workers
        self.context = context or ("forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn")
        self.capacity = 2 * workers       # one queued behind each running case: no idle worker while the driver writes
        self._pool = None
        self._generation = 0
        self._of: dict = {}          # future -> (generation, key)
        self._lost: dict = {}        # generation -> {key: reason} of the cases whose worker died
        self._markers = None
        self.case_timeout = case_timeout
        self._killed: dict = {}      # pid -> reason, workers killed for hanging

    def start(self):
        self._markers = tempfile.TemporaryDirectory(prefix="blindgrasp-sweep-")
        self._new_pool()

    def _new_pool(self):
        self._generation += 1
        for m in Path(self._markers.name).iterdir():
            m.unlink(missing_ok=True)
        context = multiprocessing.get_context(self.context)
        if self.context == "forkserver":     # before its server starts (once per driver process)
            context.set_forkserver_preload(PRELOAD)
        self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=context,
                                            initializer=_watch, initargs=(os.getpid(),))
        self._processes = {}

    def submit(self, fn, task, key: str):
        try:
            f = self._pool.submit(_marked_call, self._markers.name, fn, task, key)
        except BrokenProcessPool:        # a worker died after the last wait: its futures come later
            self._replace_pool()
            f = self._pool.submit(_marked_call, self._markers.name, fn, task, key)
        self._of[f] = (self._generation, key)
        self._processes.update(getattr(self._pool, "_processes", None) or {})
        return f

    def wait(self, handles, timeout: float):
        self._processes.update(getattr(self._pool, "_processes", None) or {})
        done, _ = cf.wait(handles, timeout=timeout, return_when=cf.FIRST_COMPLETED)
        if self.case_timeout is not None:
            self._kill_hung()
        return done

    def _kill_hung(self):
        import time
        now = time.time()
        for mark in Path(self._markers.name).iterdir():
            try:
                age, pid = now - mark.stat().st_mtime, int(mark.name)
            except (OSError, ValueError):
                continue
            proc = self._processes.get(pid)
            if age > self.case_timeout and pid not in self._killed and proc is not None and proc.exitcode is None:
                self._killed[pid] = f"hung: no answer after {self.case_timeout:g} s (--case-timeout); worker killed"
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass

    def outcome(self, handle):
        generation, key = self._of.pop(handle)
        try:
            return "ok", handle.result()
        except BrokenProcessPool:
            if generation == self._generation:
                self._replace_pool()
            reason = self._lost[generation].get(key)
            if reason is None:
                return "queued", "not started when its pool broke"
            if reason.startswith("hung"):
                return "dead", reason
            return ("lost", reason) if reason else ("again", "running beside the worker that died")

    def _replace_pool(self):
        """The pool broke: name what its workers ran (before the markers go), start a fresh one."""
        self._lost.setdefault(self._generation, self._culprits())
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._new_pool()

    def _culprits(self) -> dict:
        """{case key: reason} of the cases running when the pool broke: the reason for a worker that
        died by itself, "" for one the pool then terminated (SIGTERM: innocent)."""
        out = {}
        for pid, proc in list(self._processes.items()):
            proc.join(timeout=2)
            code = proc.exitcode
            mark = Path(self._markers.name) / str(pid)
            if not mark.exists():
                continue
            culprit = code is not None and code != -signal.SIGTERM
            out[mark.read_text()] = (self._killed.get(pid) or _describe(code)) if culprit else ""
        return out

    def close(self, kill: bool = False):
        """Stop the workers: after their running cases, or (kill: Ctrl-C) at once."""
        if self._pool is not None:
            if kill:
                for proc in list((getattr(self._pool, "_processes", None) or {}).values()):
                    proc.kill()
            self._pool.shutdown(wait=not kill, cancel_futures=True)
        if self._markers is not None:
            self._markers.cleanup()


class DaskExecutor:
    """A dask.distributed Client: on a LocalCluster of n single-threaded worker processes, or on the
    cluster whose scheduler is at `address` (its workers need the package and a C compiler)."""

    def __init__(self, local_workers: int | None = None, address: str | None = None):
        self.local_workers, self.address = local_workers, address
        self.name = f"dask LocalCluster ({local_workers} workers)" if address is None else f"dask scheduler {address}"
        self.client = self.cluster = None
        self.capacity = 1
        self._pending = set()

    def start(self):
        import dask
        from distributed import Client, LocalCluster
        if self.address is None:
            with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                                  "distributed.worker.daemon": False}):
                self.cluster = LocalCluster(n_workers=self.local_workers, threads_per_worker=1, processes=True,
                                            dashboard_address=None, silence_logs=40)
                self.client = Client(self.cluster)
        else:
            self.client = Client(self.address, timeout=30)
        threads = sum(w.get("nthreads", 1) for w in self.client.scheduler_info()["workers"].values())
        self.capacity = 2 * max(threads, 1)

    def submit(self, fn, task, key: str):
        import uuid
        f = self.client.submit(fn, task, key=f"case-{key}-{uuid.uuid4().hex[:8]}", pure=False)
        self._pending.add(f)
        return f

    def wait(self, handles, timeout: float):
        from distributed import wait
        try:
            done, _ = wait(handles, timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return set()
        return done

    def outcome(self, handle):
        from distributed import KilledWorker
        self._pending.discard(handle)
        try:
            return "ok", handle.result()
        except KilledWorker as err:
            return "dead", f"worker process died running it (dask KilledWorker: {err})"

    def close(self, kill: bool = False):
        if self.client is not None:
            if kill:
                self.client.cancel(list(self._pending))
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def executor(jobs: int = 2, dask_local: int | None = None, scheduler: str | None = None,
             case_timeout: float | None = None):
    """The CLI's choice: -j N (pool), --dask-local N, --scheduler tcp://HOST:PORT. case_timeout: the
    pool's (Dask's workers cannot be killed per task: there the wall budget is the only limit)."""
    if scheduler:
        return DaskExecutor(address=scheduler)
    if dask_local:
        return DaskExecutor(local_workers=dask_local)
    return PoolExecutor(jobs, case_timeout=case_timeout)
