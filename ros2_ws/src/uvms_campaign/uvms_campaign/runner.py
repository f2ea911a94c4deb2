"""Run a campaign: the tasks not yet in the store, on a local process pool or a Dask cluster.

plan() turns a spec into RunTasks (every sample x every pair label, sample-major order). run_campaign()
skips the run_ids already stored (resume after a kill), executes the rest with at most 2 tasks in flight
per worker, and stores each row as it arrives (one transaction per row). The executors differ only in
where execute() runs: LocalPool (concurrent.futures over spawned processes, one BLAS thread each) or
DaskPool (distributed.Client at an address; the workers need this workspace on their Python path).
"""

from __future__ import annotations

import collections
import concurrent.futures
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterable

from uvms_scenario.scenario import load_scenario, thaw

from .current_limit import current_limit_mps
from .rows import RunStatus
from .sampler import run_overrides, sample
from .spec import CampaignSpec
from .store import CampaignStore
from .task import RunTask, execute, run_id_of

THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def base_source_of(spec: CampaignSpec) -> dict:
    """The completed source of the spec's base scenario (validated; ScenarioError if it is invalid)."""
    return thaw(load_scenario(spec.base).source)


def plan(spec: CampaignSpec, base_source: dict) -> list[RunTask]:
    tasks = []
    for i in range(spec.samples):
        s = sample(spec, i)
        for label in spec.labels:
            tasks.append(
                RunTask(
                    run_id=run_id_of(i, label),
                    sample_id=i,
                    cell=s.cell,
                    label=label,
                    seed=s.seed,
                    base_source=base_source,
                    base_path=spec.base,
                    overrides=run_overrides(spec, s, label),
                    draws=dict(s.draws),
                )
            )
    return tasks


def _single_thread_blas() -> None:
    for k in THREAD_ENV:
        os.environ[k] = "1"


class LocalPool:
    """A process pool over `workers` spawned processes (spawn: no inherited locks or threads)."""

    name = "local"

    def __init__(self, workers: int):
        self.workers = workers
        saved = {k: os.environ.get(k) for k in THREAD_ENV}
        _single_thread_blas()  # inherited by the spawned workers (numpy reads it at import)
        try:
            self.pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=workers, mp_context=multiprocessing.get_context("spawn")
            )
            self.pool.submit(int, 0).result()  # start one worker now (the spawn errors surface here)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v

    def map_unordered(self, tasks: Iterable[RunTask], inflight: int):
        pending = set()
        it = iter(tasks)
        for task in it:
            pending.add(self.pool.submit(execute, task))
            if len(pending) >= inflight:
                break
        while pending:
            done, pending = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for fut in done:
                yield fut.result()
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(self.pool.submit(execute, nxt))

    def close(self) -> None:
        self.pool.shutdown(wait=False, cancel_futures=True)


class DaskPool:
    """The same tasks on a Dask distributed cluster (`--scheduler tcp://host:8786`, or a Client)."""

    name = "dask"

    def __init__(self, address):
        import distributed  # noqa: PLC0415 - only a Dask campaign needs it

        self._distributed = distributed
        self.client = address if isinstance(address, distributed.Client) else distributed.Client(address)
        self._own = not isinstance(address, distributed.Client)
        self.workers = max(1, sum(self.client.nthreads().values()))
        self.client.run(_single_thread_blas)

    def map_unordered(self, tasks: Iterable[RunTask], inflight: int):
        it = iter(tasks)
        first = [
            self.client.submit(execute, t, key=f"uvms-run-{t.run_id}-{id(self)}", pure=False)
            for t in _take(it, inflight)
        ]
        ac = self._distributed.as_completed(first)
        for fut in ac:
            yield fut.result()
            fut.release()
            for t in _take(it, 1):
                ac.add(self.client.submit(execute, t, key=f"uvms-run-{t.run_id}-{id(self)}", pure=False))

    def close(self) -> None:
        if self._own:
            self.client.close()


def _take(it, n: int) -> list:
    out = []
    for _ in range(n):
        x = next(it, None)
        if x is None:
            break
        out.append(x)
    return out


class Progress:
    """One status line: runs done / total, rejected, errors, unsafe, rate and ETA (stderr)."""

    def __init__(self, total: int, done_before: int, stream=None, min_interval_s: float = 1.0):
        self.total, self.done0 = total, done_before
        self.n = 0
        self.counts = collections.Counter()
        self.t0 = time.monotonic()
        self.stream = stream if stream is not None else sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.min_interval_s = min_interval_s if self.tty else 30.0
        self._last = -1e9

    def update(self, row: dict) -> None:
        self.n += 1
        self.counts[row["status"]] += 1
        if row["status"] == RunStatus.OK.value and not row.get("safe"):
            self.counts["unsafe"] += 1
        now = time.monotonic()
        if now - self._last >= self.min_interval_s or self.done0 + self.n == self.total:
            self._last = now
            self.stream.write(("\r" if self.tty else "") + self.line(now) + ("" if self.tty else "\n"))
            self.stream.flush()

    def line(self, now: float) -> str:
        done = self.done0 + self.n
        el = now - self.t0
        rate = self.n / el if el > 0 else 0.0
        eta = (self.total - done) / rate if rate > 0 else float("nan")
        failed = self.counts[RunStatus.ERROR.value] + self.counts[RunStatus.DIVERGED.value]
        pct = 100.0 * done / self.total if self.total else 100.0
        return (
            f"campaign: {done}/{self.total} runs ({pct:5.1f} %), failed {failed}, rejected "
            f"{self.counts[RunStatus.REJECTED.value]}, unsafe {self.counts['unsafe']}, "
            f"{rate * 3600:.0f} runs/h, ETA {_hms(eta)}"
        )

    def close(self) -> None:
        if self.tty and self.n:
            self.stream.write("\n")
            self.stream.flush()


def _hms(s: float) -> str:
    if s != s:  # nan
        return "--"
    s = int(round(s))
    return (
        f"{s // 3600:d}h{(s % 3600) // 60:02d}m{s % 60:02d}s" if s >= 3600 else f"{s // 60:d}m{s % 60:02d}s"
    )


def run_campaign(
    spec: CampaignSpec,
    out_dir,
    workers: int | None = None,
    scheduler=None,
    progress: bool | Callable = True,
    limit: int | None = None,
) -> dict:
    """Execute the missing runs of `spec` into out_dir/campaign.sqlite. Returns {'planned', 'skipped',
    'executed', 'session'}. limit: stop after this many new runs (tests, partial runs). A KeyboardInterrupt
    leaves every stored row in place (run the same command again to resume)."""
    base_scenario = load_scenario(spec.base)
    base = thaw(base_scenario.source)
    tasks = plan(spec, base)
    with CampaignStore(out_dir) as store:
        store.initialise(
            spec.canonical(),
            spec.digest(),
            base,
            [d.key for d in spec.vary],
            current_limit_mps(base_scenario),
        )
        done = store.done_ids()
        todo = [t for t in tasks if t.run_id not in done]
        if limit is not None:
            todo = todo[: max(0, int(limit))]
        result = {"planned": len(tasks), "skipped": len(tasks) - len(todo), "executed": 0, "session": None}
        if not todo:
            return result
        pool = DaskPool(scheduler) if scheduler is not None else LocalPool(workers or os.cpu_count() or 1)
        session = store.start_session(pool.workers, None if scheduler is None else str(scheduler))
        result["session"] = session
        by_id = {t.run_id: t for t in todo}
        bar = Progress(len(tasks), len(tasks) - len(todo)) if progress is True else None
        try:
            for row in pool.map_unordered(todo, inflight=2 * pool.workers):
                task = by_id[row["run_id"]]
                store.add(row, session, task.overrides, task.draws)
                result["executed"] += 1
                if bar is not None:
                    bar.update(row)
                elif callable(progress):
                    progress(row)
        finally:
            if bar is not None:
                bar.close()
            pool.close()
            store.finish_session(session)
    return result
