"""The one code path of every sweep: submit cases to an executor as capacity allows, append each
finished row to the journal at once, feed it to the plan (a threshold search answers with its next
point), until nothing is left. A case already in the journal (--resume) is fed from there, not run.
Engine layer.
"""
from __future__ import annotations

import time
from collections import deque

RETRIES = 1        # a case whose worker died is run once more on a fresh worker
BESIDE = 5         # ... and one running beside a dying worker this often fails (a culprit never named)


def execute(plan, executor, journal, make_task, fn, row_of, progress=None) -> dict:
    """Run plan's points. make_task(point) -> task for fn (run in the workers); row_of(point, metrics)
    -> the table row. progress(row or None, failed: bool) is told of each case. Returns key -> row."""
    finished = journal.finished()
    queue = deque(plan.start())
    inflight = {}
    deaths, beside = {}, {}
    while queue or inflight:
        while queue and len(inflight) < executor.capacity:
            point = queue.popleft()
            if point.key in finished:
                if progress:
                    progress(finished[point.key], resumed=True)
                queue.extend(plan.feed(point, finished[point.key]))
                continue
            inflight[executor.submit(fn, make_task(point), point.key)] = point
        if not inflight:
            continue
        for handle in executor.wait(list(inflight), timeout=0.5):
            point = inflight.pop(handle)
            kind, value = executor.outcome(handle)
            if kind == "again":              # it ran beside a worker that died
                beside[point.key] = beside.get(point.key, 0) + 1
                if beside[point.key] > BESIDE:
                    kind, value = "dead", f"the pool broke {beside[point.key]} times ({value})"
            if kind in ("again", "queued") or (kind == "lost" and deaths.get(point.key, 0) < RETRIES):
                deaths[point.key] = deaths.get(point.key, 0) + (kind == "lost")
                queue.appendleft(point)
                continue
            if kind != "ok":
                tries = deaths.get(point.key, 0) + 1
                value = {"outcome": "failed",
                         "reason": f"{value} while running this case" + (f" ({tries} times)" if tries > 1 else "")}
            row = row_of(point, value)
            journal.append(row)
            finished[point.key] = row
            if progress:
                progress(row, resumed=False)
            queue.extend(plan.feed(point, row))
    return finished


class Progress:
    """A tqdm bar on stderr: done, failed, rate, time to go."""

    def __init__(self, total: int, show: bool, label: str = "cases"):
        self.failed = self.resumed = 0
        self.t0 = time.perf_counter()
        self.bar = None
        if show:
            import sys
            from tqdm import tqdm
            self.bar = tqdm(total=total, unit="case", file=sys.stderr, desc=label, dynamic_ncols=True)

    def __call__(self, row, resumed=False):
        self.failed += row.get("outcome") == "failed"
        self.resumed += resumed
        if self.bar is not None:
            self.bar.set_postfix_str(f"failed {self.failed}" + (f", resumed {self.resumed}" if self.resumed else ""),
                                     refresh=False)
            self.bar.update(1)

    def close(self):
        if self.bar is not None:
            self.bar.close()
