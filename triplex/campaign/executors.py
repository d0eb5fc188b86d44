"""Local executors of a campaign's batches: in this process, or a pool of worker processes.

Each executor yields results as batches finish, with a bounded number in flight, and calls
``on_progress(credited)`` with the runs' worth simulated so far: within batches (the
simulation's frame callback, through a counter shared with the worker processes). The Dask
executor is :mod:`triplex.campaign.dask_executor`.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import signal
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from triplex.errors import CampaignError

from .batch import Batch, BatchResult, run_batch
from .plan import Plan

__all__ = ["POLL", "Executor", "InProcess", "Pool"]


_WORKER_PLAN: Plan | None = None
_WORKER_COUNTER: Any = None


def _worker_init(plan: Plan, counter: Any = None) -> None:
    global _WORKER_PLAN, _WORKER_COUNTER
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    import numba

    numba.set_num_threads(1)
    from triplex.system.warmup import warm_up

    warm_up()
    _WORKER_PLAN = plan
    _WORKER_COUNTER = counter


def _pool_task(batch: Batch) -> BatchResult:
    """A batch in a worker process, adding its progress to the shared counter as it goes and
    exactly ``batch.runs`` in all (the parent polls the counter)."""
    assert _WORKER_PLAN is not None
    counter, credited = _WORKER_COUNTER, [0.0]
    if counter is None:
        return run_batch(_WORKER_PLAN, batch)

    def credit(x: float) -> None:
        with counter.get_lock():
            counter.value += x - credited[0]
        credited[0] = x

    res = run_batch(_WORKER_PLAN, batch, credit)
    credit(float(batch.runs))
    return res


class Executor:
    workers = 1
    where = "local"

    def __init__(self) -> None:
        self.on_progress: Callable[[float], None] = lambda credited: None
        self.on_warning: Callable[[str], None] = lambda msg: None

    def credited(self) -> float:
        """Runs' worth simulated so far, within batches where the executor can see it."""
        return 0.0

    def run(self, batches: Iterable[Batch]) -> Iterator[BatchResult]:
        raise NotImplementedError

    def close(self, cancel: bool = False) -> None:
        """Release the workers (``cancel``: stop them now); may be called more than once."""


class InProcess(Executor):
    def __init__(self, plan: Plan) -> None:
        super().__init__()
        self.plan = plan
        self.where = "local, in process"
        self._credited = 0.0

    def credited(self) -> float:
        return self._credited

    def run(self, batches: Iterable[Batch]) -> Iterator[BatchResult]:
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(1)  # one worker is one core, as in a pool
        try:
            for b in batches:
                base = self._credited

                def credit(x: float, base: float = base) -> None:
                    self._credited = base + x
                    self.on_progress(self._credited)

                res = run_batch(self.plan, b, credit)
                self._credited = base + b.runs
                yield res
        finally:
            numba.set_num_threads(before)


POLL = 0.25
"""Seconds between two looks at the workers' progress (and, on Dask, at who is still there)."""


class Pool(Executor):
    def __init__(self, plan: Plan, workers: int) -> None:
        super().__init__()
        self.workers = workers
        self.where = f"local, {workers} processes"
        ctx = multiprocessing.get_context("spawn")
        self._counter = ctx.Value("d", 0.0)
        self._pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=ctx,
            initializer=_worker_init,
            initargs=(plan, self._counter),
        )
        self._closed = False

    def credited(self) -> float:
        return float(self._counter.value)

    def run(self, batches: Iterable[Batch]) -> Iterator[BatchResult]:
        it = iter(batches)
        pending: set[cf.Future[BatchResult]] = set()

        def fill() -> None:
            while len(pending) < 2 * self.workers:
                b = next(it, None)
                if b is None:
                    return
                pending.add(self._pool.submit(_pool_task, b))

        fill()
        while pending:
            done, _ = cf.wait(pending, timeout=POLL, return_when=cf.FIRST_COMPLETED)
            self.on_progress(self.credited())
            for f in done:
                pending.discard(f)
                try:
                    res = f.result()
                except cf.process.BrokenProcessPool:
                    raise CampaignError(
                        "a local worker process died (killed, or out of memory: try a smaller "
                        "--batch-size or fewer --workers)"
                    ) from None
                yield res
            fill()

    def close(self, cancel: bool = False) -> None:
        if self._closed:
            return
        self._closed = True
        if cancel:
            for p in list(getattr(self._pool, "_processes", {}).values()):
                p.terminate()
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)
