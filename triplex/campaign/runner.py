"""Running a campaign: batches of runs on local processes or a Dask cluster, resumable.

:func:`run_campaign` splits every case's runs into batches (contiguous runs of one case,
``batch_size`` of them: hundreds of runs per step call, never one task per run), skips the
batches whose part file exists already (:mod:`triplex.campaign.results`), and runs the others:

- ``workers=1``: in this process;
- ``workers=N``: on ``N`` local processes (spawned, each with one numba thread: a worker is a
  core), the plan sent once to each;
- ``scheduler="tcp://HOST:PORT"``: on an existing Dask distributed cluster (the plan scattered
  to every worker once; each batch submitted with ``pure=False`` and retries, a few batches in
  flight per worker). Start the workers with ``--nthreads 1`` (one process per core): numba's
  default threading layer must not run kernels from two threads of one process at once, so a
  worker with more threads runs its batches one at a time.

Each finished batch is written by this process as one part file, atomically, in the order the
batches finish; what a run computes depends only on its case and seed
(:func:`triplex.campaign.plan.run_seed`), so the results are the same, bit for bit, with any
number of workers, on a cluster, in any order and after any resumption. Ctrl-C (or SIGTERM)
stops the workers and raises :class:`CampaignInterrupted`: the parts already written stay, and
the same command resumes.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pyarrow.lib import ArrowCancelled as _ArrowCancelled
from pyarrow.lib import enable_signal_handlers as _arrow_signal_handlers

from triplex.errors import ScenarioError
from triplex.system.recorders import fault_labels
from triplex.system.simulation import simulate

from .expect import judge
from .plan import Plan, run_inputs
from .results import ResultsLock, batch_table, done_runs, open_results, write_part

__all__ = [
    "Batch",
    "BatchResult",
    "CampaignInterrupted",
    "CampaignRun",
    "plan_batches",
    "run_batch",
    "run_campaign",
]

DEFAULT_BATCH = 256
"""Runs per batch (fewer when the campaign is small, so that every worker gets some)."""


class CampaignInterrupted(KeyboardInterrupt):
    """The campaign was stopped (Ctrl-C, SIGTERM); ``done`` of ``total`` runs are kept."""

    def __init__(self, done: int, total: int) -> None:
        super().__init__(
            f"interrupted: {done} of {total} runs are done and kept; run the same command again "
            "to resume"
        )
        self.done = done
        self.total = total


@dataclass(frozen=True)
class Batch:
    """The runs ``run_ids`` (of one group of cases); ``traces``: keep the time traces of the
    first one (the report's worst runs)."""

    run_ids: tuple[int, ...]
    traces: bool = False

    @property
    def runs(self) -> int:
        return len(self.run_ids)


@dataclass
class BatchResult:
    """A batch's columns (metrics, drawn values, ``passed``, ``reason``), its traces when asked
    for, and the seconds its simulation took in the worker."""

    batch: Batch
    columns: dict[str, Any]
    traces: dict[str, np.ndarray] = field(default_factory=dict)
    seconds: float = 0.0


@dataclass
class CampaignRun:
    """What :func:`run_campaign` did: runs (and run-steps) simulated now, skipped as done,
    wall time of the batches, seconds inside the simulations, workers and where."""

    runs: int
    run_steps: int
    skipped: int
    seconds: float
    simulate_seconds: float
    workers: int
    where: str

    @property
    def runs_per_s(self) -> float:
        return self.runs / self.seconds if self.seconds > 0 else math.nan

    @property
    def run_steps_per_s(self) -> float:
        return self.run_steps / self.seconds if self.seconds > 0 else math.nan

    def as_dict(self) -> dict[str, Any]:
        return {
            "runs": self.runs,
            "run_steps": self.run_steps,
            "skipped_runs": self.skipped,
            "seconds": round(self.seconds, 3),
            "simulate_seconds": round(self.simulate_seconds, 3),
            "runs_per_s": round(self.runs_per_s, 2) if self.runs else None,
            "run_steps_per_s": round(self.run_steps_per_s, 1) if self.runs else None,
            "workers": self.workers,
            "where": self.where,
        }


def plan_batches(plan: Plan, done: set[int], batch_size: int) -> list[Batch]:
    """The batches still to run: each group's runs not in a finished part (case after case,
    run after run), in pieces of at most ``batch_size``. A group is the cases that differ only
    in fault values (a size or bit sweep), so small cases still make full batches."""
    out: list[Batch] = []
    for members in plan.groups:
        ids = [
            plan.run_id(c, r)
            for c in members
            for r in range(plan.seeds)
            if plan.run_id(c, r) not in done
        ]
        for k in range(0, len(ids), batch_size):
            out.append(Batch(tuple(ids[k : k + batch_size])))
    return out


_SIM_LOCK = threading.Lock()  # one simulation at a time per process (numba's workqueue layer)


def run_batch(plan: Plan, batch: Batch) -> BatchResult:
    """Simulate one batch and judge its runs (what a worker does)."""
    case = plan.cases[plan.locate(batch.run_ids[0])[0]]
    faults, seeds, drawn = run_inputs(plan, batch.run_ids)
    t0 = time.perf_counter()
    with _SIM_LOCK:
        res = simulate(
            plan.system,
            faults,
            case.duration,
            seeds,
            case.disturbance,
            traces=[0] if batch.traces else False,
        )
    seconds = time.perf_counter() - t0
    labels = fault_labels(faults)
    passed, reason = judge(
        plan.expect,
        res.metrics,
        [(lab, f.at) for lab, f in zip(labels, faults, strict=True)],
        duration=case.duration,
    )
    columns: dict[str, Any] = {**drawn, **res.metrics, "passed": passed, "reason": reason}
    traces = {k: np.asarray(v) for k, v in res.traces.items()}
    return BatchResult(batch, columns, traces, seconds)


# ---------------------------------------------------------------------------------------------
# executors: each yields (batch, result) as batches finish, with a bounded number in flight

_WORKER_PLAN: Plan | None = None


def _worker_init(plan: Plan) -> None:
    global _WORKER_PLAN
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    import numba

    numba.set_num_threads(1)
    from triplex.system.warmup import warm_up

    warm_up()
    _WORKER_PLAN = plan


def _pool_task(batch: Batch) -> BatchResult:
    assert _WORKER_PLAN is not None
    return run_batch(_WORKER_PLAN, batch)


class _Executor:
    workers = 1
    where = "local"

    def run(self, batches: Iterable[Batch]) -> Iterator[BatchResult]:
        raise NotImplementedError

    def close(self, cancel: bool = False) -> None:
        """Release the workers (``cancel``: stop them now)."""


class _InProcess(_Executor):
    def __init__(self, plan: Plan) -> None:
        self.plan = plan
        self.where = "local, in process"

    def run(self, batches: Iterable[Batch]) -> Iterator[BatchResult]:
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(1)  # one worker is one core, as in a pool
        try:
            for b in batches:
                yield run_batch(self.plan, b)
        finally:
            numba.set_num_threads(before)


class _Pool(_Executor):
    def __init__(self, plan: Plan, workers: int) -> None:
        self.workers = workers
        self.where = f"local, {workers} processes"
        self._pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_worker_init,
            initargs=(plan,),
        )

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
            done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for f in done:
                pending.discard(f)
                yield f.result()
            fill()

    def close(self, cancel: bool = False) -> None:
        if cancel:
            for p in list(getattr(self._pool, "_processes", {}).values()):
                p.terminate()
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)


def _dask_task(plan: Plan, batch: Batch) -> BatchResult:
    import numba

    numba.set_num_threads(1)  # (per calling thread) a worker thread is a core, as in a pool
    return run_batch(plan, batch)


class _Dask(_Executor):
    def __init__(self, plan: Plan, address: str, in_flight: int | None) -> None:
        try:
            from distributed import Client
        except ImportError as e:  # pragma: no cover - a declared dependency
            raise ScenarioError(f"--scheduler needs dask.distributed: {e}") from None
        _check_scheduler(address)
        try:
            self._client = Client(address, timeout="10s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as e:
            raise ScenarioError(
                f"--scheduler {address}: cannot reach the Dask scheduler: {e}"
            ) from None
        info = self._client.scheduler_info()
        threads = sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values())
        self.workers = max(1, len(info.get("workers", {})))
        self.where = f"dask {address}, {self.workers} workers, {threads} threads"
        self._in_flight = in_flight or max(2, 2 * threads)
        self._plan = self._client.scatter(plan, broadcast=True, hash=False)

    def run(self, batches: Iterable[Batch]) -> Iterator[BatchResult]:
        from distributed import as_completed

        it = iter(batches)
        ac = as_completed(loop=self._client.loop)
        self._futures = ac

        def submit() -> bool:
            b = next(it, None)
            if b is None:
                return False
            ac.add(self._client.submit(_dask_task, self._plan, b, pure=False, retries=2))
            return True

        for _ in range(self._in_flight):
            if not submit():
                break
        for fut in ac:
            try:
                res = fut.result()
            except Exception as e:
                msg = f"a batch failed on the cluster: {type(e).__name__}: {e}"
                raise ScenarioError(msg) from None
            yield res
            submit()

    def close(self, cancel: bool = False) -> None:
        if cancel and getattr(self, "_futures", None) is not None:
            try:
                self._client.cancel(list(self._futures.futures))
            except Exception:
                pass
        self._client.close()


def _check_scheduler(address: str) -> None:
    """A scheduler address must name a host and a port (``tcp://HOST:PORT``)."""
    from distributed.comm.addressing import get_address_host_port

    try:
        get_address_host_port(address)
    except ValueError as e:
        raise ScenarioError(
            f"--scheduler {address}: expected a Dask scheduler address tcp://HOST:PORT ({e})"
        ) from None


def default_workers() -> int:
    """All the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _executor(
    plan: Plan, workers: int | None, scheduler: str | None, in_flight: int | None
) -> _Executor:
    if scheduler is not None:
        return _Dask(plan, scheduler, in_flight)
    n = default_workers() if workers is None else workers
    if n < 1:
        raise ScenarioError(f"--workers: expected at least 1, got {n}")
    return _InProcess(plan) if n == 1 else _Pool(plan, n)


def _progress(total: int, initial: int, name: str, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit="run",
        desc=name,
        disable=not enabled,
        file=sys.stderr,
        dynamic_ncols=True,
        smoothing=0.1,
    )


def run_campaign(
    plan: Plan,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    batch_size: int | None = None,
    progress: bool = False,
    in_flight: int | None = None,
    worst_runs: Callable[[Any], list[tuple[int, int]]] | None = None,
) -> tuple[CampaignRun, dict[int, BatchResult]]:
    """Run what is not done yet of ``plan`` into ``out``; returns what was run and, when
    ``worst_runs(table)`` is given, the traces of the runs it names (``(case, run)`` each:
    the report's worst runs), rerun on the same workers after the campaign."""
    out = Path(out)
    if scheduler is not None:
        _check_scheduler(scheduler)  # before anything is written
    open_results(out, plan)
    with ResultsLock(out):
        return _run_locked(
            plan, out, workers, scheduler, batch_size, progress, in_flight, worst_runs
        )


def _run_locked(
    plan: Plan,
    out: Path,
    workers: int | None,
    scheduler: str | None,
    batch_size: int | None,
    progress: bool,
    in_flight: int | None,
    worst_runs: Callable[[Any], list[tuple[int, int]]] | None,
) -> tuple[CampaignRun, dict[int, BatchResult]]:
    done = done_runs(out)
    if batch_size is not None and batch_size < 1:
        raise ScenarioError(f"--batch-size: expected at least 1, got {batch_size}")
    left = len(plan_batches(plan, done, max(1, plan.runs)))
    traces: dict[int, BatchResult] = {}
    ran = steps = 0
    sim_s = 0.0
    ex: _Executor | None = None
    bar: Any = None

    t0 = time.perf_counter()
    skipped = plan.runs
    with _interrupts() as seen:
        try:
            if left or worst_runs is not None:
                ex = _executor(plan, workers, scheduler, in_flight)
            n_workers = ex.workers if ex is not None else 1
            if batch_size is None:
                per = math.ceil(plan.runs / max(1, n_workers))
                batch_size = max(8, min(DEFAULT_BATCH, per))
            todo = plan_batches(plan, done, batch_size)
            skipped = plan.runs - sum(b.runs for b in todo)
            bar = _progress(plan.runs, skipped, plan.name, progress)
            t0 = time.perf_counter()
            if todo:
                assert ex is not None
                for res in ex.run(todo):
                    b = res.batch
                    write_part(out, batch_table(plan, b.run_ids, res.columns))
                    if seen:
                        raise KeyboardInterrupt
                    ran += b.runs
                    steps += b.runs * plan.steps(plan.locate(b.run_ids[0])[0])
                    sim_s += res.seconds
                    bar.update(b.runs)
            seconds = time.perf_counter() - t0
            bar.close()
            if worst_runs is not None:
                from .results import read_runs

                wanted = worst_runs(read_runs(out))
                assert ex is not None
                for res in ex.run(Batch((plan.run_id(c, r),), traces=True) for c, r in wanted):
                    traces[plan.locate(res.batch.run_ids[0])[0]] = res
        except (KeyboardInterrupt, _ArrowCancelled):  # pyarrow turns a SIGINT in its I/O into this
            if bar is not None:
                bar.close()
            if ex is not None:
                ex.close(cancel=True)
                ex = None
            # what the folder holds (a part renamed into place as the signal came is kept)
            raise CampaignInterrupted(len(done_runs(out)), plan.runs) from None
        finally:
            where = ex.where if ex is not None else "nothing to run"
            if ex is not None:
                ex.close()
    return CampaignRun(ran, steps, skipped, seconds, sim_s, n_workers, where), traces


@contextlib.contextmanager
def _interrupts() -> Iterator[list[int]]:
    """While a campaign runs, a Ctrl-C (or SIGTERM) is never lost: once seen it is remembered
    (the list yielded), and the run loop checks it again after every part written, so an
    interrupt swallowed inside a library call still stops the run. pyarrow's own cancelling
    handler is off meanwhile, so every signal reaches this one: a fresh-clone test run once saw a
    SIGINT sent right after a part was written leave the campaign running to its end. (pyarrow
    has no getter for its setting: it is turned on again afterwards, its default.)"""
    seen: list[int] = []
    if not _main_thread():
        yield seen
        return

    def on_signal(signum: int, frame: Any) -> None:
        seen.append(signum)
        raise KeyboardInterrupt

    old_term = signal.signal(signal.SIGTERM, on_signal)
    old_int = signal.signal(signal.SIGINT, on_signal)
    _arrow_signal_handlers(False)
    try:
        yield seen
    finally:
        signal.signal(signal.SIGTERM, old_term)
        if old_int is not None:
            signal.signal(signal.SIGINT, old_int)
        _arrow_signal_handlers(True)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()
