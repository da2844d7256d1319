"""Where the items run: in this process (:class:`SerialEngine`), in local worker processes
(:class:`LocalEngine`, the default: one per core) or on a Dask cluster (:class:`DaskEngine`: a
``LocalCluster`` it starts, or an existing scheduler).

An engine is a context manager with ``run(jobs) -> iterator of records`` that yields each job's record as it
finishes (in any order).  A job is the argument tuple of :func:`mpeg4fa.batch.worker.run_item`.  Worker
processes keep their per-process cache (face models...) for the whole batch.  A worker that dies takes no
item with it: the local engine restarts its pool and resubmits the unfinished items; Dask reschedules them
on the surviving workers.  An item whose worker died ``max_crashes`` times fails with that message.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from typing import Any

from ..errors import ValidationError
from .worker import init_worker, run_item, run_items

Job = tuple[str, dict[str, Any], str, dict[str, Any]]


def cpu_count() -> int:
    """Cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _crash_record(job: Job, why: str) -> dict[str, Any]:
    item = job[1]
    return {"id": item["id"], "input": item["path"], "task": job[0], "state": "failed", "outputs": [],
            "figures": {}, "error": f"{item['path']}: error: {why}", "seconds": 0.0, "worker": None,
            "rss_mb": None}


class SerialEngine:
    """Every item in this process, one after the other (what a single command does, with the cache)."""

    name = "serial"
    workers = 1
    warm_in_driver = True

    def __enter__(self) -> SerialEngine:
        return self

    def __exit__(self, *exc: Any) -> None:
        pass

    def run(self, jobs: list[Job]) -> Iterator[dict[str, Any]]:
        for job in jobs:
            yield run_item(*job)


class LocalEngine:
    """Local worker processes (``concurrent.futures.ProcessPoolExecutor``), ``workers`` of them (default:
    the cores)."""

    name = "local"
    warm_in_driver = True   # workers are forked from the driver after the task's warm-up

    def __init__(self, workers: int | None = None, max_crashes: int = 3) -> None:
        self.workers = int(workers or cpu_count())
        self.max_crashes = max_crashes
        self._pool: Any = None   # a ProcessPoolExecutor while started

    def _new_pool(self):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        # fork: the workers start with what the driver's warm-up loaded (where there is no fork, they load
        # it with their first item)
        method = "fork" if "fork" in mp.get_all_start_methods() else None
        return ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context(method),
                                   initializer=init_worker)

    def __enter__(self) -> LocalEngine:
        self._pool = self._new_pool()
        return self

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        if self._pool is not None:
            # Ctrl-C: drop the queued items and wait only for the ones running (their outputs are atomic).
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def run(self, jobs: list[Job]) -> Iterator[dict[str, Any]]:
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        crashes: dict[str, int] = {}
        pending = {self._pool.submit(run_item, *job): job for job in jobs}   # submission order kept
        while pending:
            finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            broken = False
            for fut in finished:
                try:
                    rec = fut.result()
                except BrokenProcessPool:
                    broken = True
                    continue
                pending.pop(fut)
                yield rec
            if not broken:
                continue
            # A worker died: the pool is unusable and every unfinished future fails with it.  The items
            # taken first (the pool runs them in order) were the ones running: they count a crash.
            todo = list(pending.values())
            for job in todo[:self.workers]:
                crashes[job[1]["id"]] = crashes.get(job[1]["id"], 0) + 1
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool()
            pending = {}
            for job in todo:
                if crashes.get(job[1]["id"], 0) >= self.max_crashes:
                    yield _crash_record(job, f"its worker process died {self.max_crashes} times")
                else:
                    pending[self._pool.submit(run_item, *job)] = job


class DaskEngine:
    """A Dask cluster: ``address=None`` starts a ``dask.distributed.LocalCluster`` of ``workers`` processes
    (one thread each); ``address="tcp://HOST:PORT"`` connects to an existing scheduler, whose workers must
    have mpeg4fa installed and see the inputs and the batch folder at the same paths; ``client=`` uses a
    ``distributed.Client`` the caller already has (and leaves it open)."""

    name = "dask"

    def __init__(self, address: str | None = None, workers: int | None = None,
                 connect_timeout: float = 10.0, client: Any = None, chunk: int | None = None) -> None:
        self.chunk = chunk
        self.address = address
        self.connect_timeout = connect_timeout
        self.workers = int(workers or cpu_count())
        self.cluster: Any = None   # a distributed.LocalCluster (dask is imported lazily)
        self.client: Any = None    # a distributed.Client
        self._given = client   # a distributed.Client the caller owns (not closed here)

    def __enter__(self) -> DaskEngine:
        import dask
        from distributed import Client, LocalCluster

        if self._given is not None:
            self.client = self._given
            self.address = self.client.scheduler.address
            self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))
            return self
        try:
            if self.address is None:
                # Dask's nannies set MALLOC_TRIM_THRESHOLD_=65536 in their workers: glibc then hands freed
                # frame buffers back to the kernel and faults them in again for the next item (decode items
                # took 40 % longer here).  Our workers keep glibc's default.
                with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
                    self.cluster = LocalCluster(
                        n_workers=self.workers, threads_per_worker=1, processes=True, dashboard_address=None,
                        silence_logs=logging.ERROR,
                        env={"MPEG4FA_THREADS": os.environ.get("MPEG4FA_THREADS", "1")})
                self.client = Client(self.cluster)
            else:
                self.client = Client(self.address, timeout=f"{self.connect_timeout}s")
                self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))
        except OSError as exc:
            self.__exit__(None)
            raise ValidationError(f"cannot reach the Dask scheduler: {exc}", source=self.address or "LocalCluster") \
                from None
        if self.address is None:
            self.address = self.cluster.scheduler_address
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.client is not None:
            if self.client is not self._given:
                self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None

    def warm(self, task: str, options: dict[str, Any]) -> None:
        """The task's warm-up on every worker at once (model loading is start-up, not item time); a worker
        that joins later warms up with its first item."""
        from .worker import warm_worker

        self.client.run(warm_worker, task, options)

    def chunk_size(self, n: int) -> int:
        """Items per Dask task: ``chunk``, or about eight tasks per worker, at most 16 items (a lost worker
        costs its chunk's rerun; the progress bar moves by chunks)."""
        if self.chunk:
            return max(1, int(self.chunk))
        return max(1, min(16, n // (8 * max(1, self.workers))))

    def run(self, jobs: list[Job]) -> Iterator[dict[str, Any]]:
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        k = self.chunk_size(len(jobs))
        chunks = [jobs[i:i + k] for i in range(0, len(jobs), k)]
        by_key: dict[str, list[Job]] = {}
        futures = []
        for chunk in chunks:
            first = chunk[0]
            fut = self.client.submit(run_items, chunk, pure=False,
                                     key=f"mpeg4fa-{first[0]}-{first[1]['id']}+{len(chunk) - 1}-"
                                         f"{os.urandom(4).hex()}")
            by_key[fut.key] = chunk
            futures.append(fut)
        try:
            for fut in as_completed(futures):
                chunk = by_key[fut.key]
                try:
                    recs = fut.result()
                except KilledWorker:
                    recs = [_crash_record(job, "its worker process died too often (Dask KilledWorker)")
                            for job in chunk]
                fut.release()
                yield from recs
        finally:
            self.client.cancel([f for f in futures if not f.done()])
