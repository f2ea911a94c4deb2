"""Run a campaign: the tasks not yet in the store, on a local process pool or a Dask cluster.

plan() turns a spec into RunTasks (every sample x every pair label, sample-major order). run_campaign()
skips the run_ids already stored (resume after a kill), executes the rest with at most 2 tasks in flight
per worker, and stores each row as it arrives (one transaction per row). A spec with a current along the
physical limit (law along_limit) first computes, in the same pool, the limits its pending samples need
and the store lacks (one per (u, omega), each stored as it arrives: a kill loses none). The executors
differ only in where execute() runs: LocalPool (concurrent.futures over spawned processes, one BLAS
thread each) or DaskPool (distributed.Client at an address; the workers need this workspace on their
Python path).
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

from .current_limit import (
    LimitJob,
    compute_limit,
    current_limit_mps,
    limit_key_text,
    limit_scenario_source,
    source_digest,
)
from .rows import RunStatus
from .sampler import Sample, resolve, run_overrides, sample
from .spec import CampaignSpec
from .store import CampaignStore
from .task import RunTask, execute, run_id_of

THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def base_source_of(spec: CampaignSpec) -> dict:
    """The completed source of the spec's base scenario (validated; ScenarioError if it is invalid)."""
    return thaw(load_scenario(spec.base).source)


def sample_ids_of(spec: CampaignSpec, sample_ids=None) -> list[int]:
    """The sample ids a run covers: all, or the given ones (IndexError naming one outside the spec)."""
    if sample_ids is None:
        return list(range(spec.samples))
    ids = sorted({int(i) for i in sample_ids})
    for i in ids:
        if not 0 <= i < spec.samples:
            raise IndexError(f"sample {i} outside 0 .. {spec.samples - 1}")
    return ids


def limit_jobs(spec: CampaignSpec, base_source: dict, samples_: Iterable[Sample], have) -> list[LimitJob]:
    """The limits the open samples need that `have` (stored limit keys) lacks, one job per (u, omega)."""
    source = limit_scenario_source(base_source, spec.set)
    digest = source_digest(source)
    jobs = {}
    for s in samples_:
        if s.open:
            key = limit_key_text(digest, *s.current.limit_key)
            if key not in have and key not in jobs:
                jobs[key] = LimitJob(key, source, spec.base, s.current.direction, s.current.omega)
    return list(jobs.values())


def resolved(spec: CampaignSpec, base_source: dict, s: Sample, limits) -> Sample:
    """The sample with its current along the limit completed from `limits` (key -> m/s; KeyError if
    its limit is missing)."""
    if not s.open:
        return s
    digest = source_digest(limit_scenario_source(base_source, spec.set))
    return resolve(s, limits[limit_key_text(digest, *s.current.limit_key)])


def plan(spec: CampaignSpec, base_source: dict, limits=None, sample_ids=None) -> list[RunTask]:
    """The RunTasks of the samples (default all), each once per pair label. limits: key -> m/s of every
    limit an along_limit sample needs (KeyError if one is missing)."""
    tasks = []
    for i in sample_ids_of(spec, sample_ids):
        s = resolved(spec, base_source, sample(spec, i), limits or {})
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
                    limit_mps=s.limit_mps,
                    limit_fraction=s.limit_fraction,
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

    def map_unordered(self, tasks: Iterable, inflight: int, fn: Callable = execute):
        pending = set()
        it = iter(tasks)
        for task in it:
            pending.add(self.pool.submit(fn, task))
            if len(pending) >= inflight:
                break
        while pending:
            done, pending = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for fut in done:
                yield fut.result()
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(self.pool.submit(fn, nxt))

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

    def map_unordered(self, tasks: Iterable, inflight: int, fn: Callable = execute):
        it = iter(tasks)

        def submit(t):
            name = getattr(t, "run_id", None) or getattr(t, "key", "")
            return self.client.submit(fn, t, key=f"uvms-{fn.__name__}-{name}-{id(self)}", pure=False)

        ac = self._distributed.as_completed([submit(t) for t in _take(it, inflight)])
        for fut in ac:
            yield fut.result()
            fut.release()
            for t in _take(it, 1):
                ac.add(submit(t))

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


def ensure_limits(
    spec, base_source, samples_, have: dict, pool, add: Callable, progress: bool = True
) -> dict:
    """Compute in `pool` the limits the open samples need and `have` (key -> m/s) lacks, passing each
    result to add() as it arrives (CampaignStore.add_limit); `have` with them."""
    have = dict(have)
    jobs = limit_jobs(spec, base_source, samples_, have)
    t0 = time.monotonic()
    for n, res in enumerate(pool.map_unordered(jobs, inflight=2 * pool.workers, fn=compute_limit), 1):
        add(res)
        have[res["key"]] = res["limit_mps"]
        if progress and (n == len(jobs) or n % 25 == 0):
            el = time.monotonic() - t0
            print(f"campaign: {n}/{len(jobs)} physical limits ({el:.0f} s)", file=sys.stderr, flush=True)
    return have


def open_pool(workers: int | None, scheduler):
    return DaskPool(scheduler) if scheduler is not None else LocalPool(workers or os.cpu_count() or 1)


def initialise_store(store: CampaignStore, spec: CampaignSpec, base_scenario) -> dict:
    """Record the spec in the store (StoreError for another campaign's store); the base's source."""
    base = thaw(base_scenario.source)
    store.initialise(
        spec.canonical(), spec.digest(), base, list(spec.recorded_keys), current_limit_mps(base_scenario)
    )
    return base


def run_campaign(
    spec: CampaignSpec,
    out_dir,
    workers: int | None = None,
    scheduler=None,
    progress: bool | Callable = True,
    limit: int | None = None,
    sample_ids=None,
) -> dict:
    """Execute the missing runs of `spec` into out_dir/campaign.sqlite. Returns {'planned', 'skipped',
    'executed', 'session'}. limit: stop after this many new runs (tests, partial runs); sample_ids: run
    only these samples (planned then counts theirs). A KeyboardInterrupt leaves every stored row and limit
    in place (run the same command again to resume)."""
    base_scenario = load_scenario(spec.base)
    ids = sample_ids_of(spec, sample_ids)
    with CampaignStore(out_dir) as store:
        base = initialise_store(store, spec, base_scenario)
        done = store.done_ids()
        pending = [i for i in ids if any(run_id_of(i, lab) not in done for lab in spec.labels)]
        if limit is not None:  # the samples the first `limit` missing runs belong to
            pending = pending[: max(0, int(limit))]
        drawn = [sample(spec, i) for i in pending]
        pool = None
        if spec.along_limit is not None and limit_jobs(spec, base, drawn, store.limits()):
            pool = open_pool(workers, scheduler)
        try:
            limits = store.limits()
            if pool is not None:
                limits = ensure_limits(spec, base, drawn, limits, pool, store.add_limit, progress is True)
            tasks = plan(spec, base, limits, pending)
        except BaseException:
            if pool is not None:
                pool.close()
            raise
        todo = [t for t in tasks if t.run_id not in done]
        if limit is not None:
            todo = todo[: max(0, int(limit))]
        planned = len(ids) * len(spec.labels)
        result = {"planned": planned, "skipped": planned - len(todo), "executed": 0, "session": None}
        if not todo:
            if pool is not None:
                pool.close()
            return result
        pool = pool or open_pool(workers, scheduler)
        session = store.start_session(pool.workers, None if scheduler is None else str(scheduler))
        result["session"] = session
        by_id = {t.run_id: t for t in todo}
        bar = Progress(planned, planned - len(todo)) if progress is True else None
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
