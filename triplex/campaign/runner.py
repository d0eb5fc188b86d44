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
  OpenMP threading layer (where the TBB wheel is absent) must not run kernels from two threads of
  one process at once, so a
  worker with more threads runs its batches one at a time.

Each finished batch is written by this process as one part file, atomically, in the order the
batches finish; what a run computes depends only on its case and seed
(:func:`triplex.campaign.plan.run_seed`), so the results are the same, bit for bit, with any
number of workers, on a cluster, in any order and after any resumption. Ctrl-C (or SIGTERM)
stops the workers and raises :class:`CampaignInterrupted`: the parts already written stay, and
the same command resumes.

Its parts, each in its module: a batch and what a worker does with it
(:mod:`triplex.campaign.batch`), the local executors (:mod:`triplex.campaign.executors`: in
this process or a pool of processes) and the Dask executor (:mod:`triplex.campaign.dask_executor`);
this module is the loop that writes their results, resumes, and stops cleanly.

Nothing is written before a run can start: a scheduler is reached (with a timeout,
:data:`triplex.campaign.dask_executor.CONNECT_TIMEOUT`), asked who it is and shown to have
workers before the results folder is created; what goes wrong on the cluster or in a worker is
a :class:`~triplex.errors.CampaignError` (exit status
3 on the command line), a lost Dask worker a warning naming it and the batches it held.

Progress tells the truth: a line while the kernels compile (the first run of a fresh install,
:func:`triplex.system.warmup.kernels_cached`), a bar that moves within a batch on local workers
(the simulation's frame callback, through a shared counter for worker processes; on Dask it
moves per batch: a task reports only when it ends), and a bar of its own for the report's
worst-run reruns.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pyarrow.lib import ArrowCancelled as _ArrowCancelled
from pyarrow.lib import enable_signal_handlers as _arrow_signal_handlers

from triplex.errors import CampaignError, ScenarioError

from .batch import Batch, BatchResult, plan_batches, run_batch, split_result
from .dask_executor import Dask, check_scheduler
from .estimate import DEFAULT_BATCH, default_batch_size
from .executors import Executor, InProcess, Pool
from .plan import Plan
from .results import (
    ResultsLock,
    batch_table,
    check_results,
    done_runs,
    open_results,
    write_part,
)

__all__ = [
    "DEFAULT_BATCH",
    "MAX_BATCH",
    "WORKERS_PER_CORE",
    "Batch",
    "BatchResult",
    "CampaignError",
    "CampaignInterrupted",
    "CampaignRun",
    "check_batch_size",
    "check_workers",
    "max_workers",
    "plan_batches",
    "run_batch",
    "run_campaign",
]

WORKERS_PER_CORE = 4
"""``--workers`` may be at most this many times ``os.cpu_count()``. A worker is a CPU-bound
process with one numba thread: beyond one per core they only share the cores (no gain), and
each holds the interpreter, numpy, pyarrow and the kernels (0.34 GB resident: ``ru_maxrss``
after ``_worker_init`` and a batch of 3 runs), so 100,000 of them would ask for 34 TB. Four
per core leaves room to oversubscribe on purpose (a test of the pool on a small machine) and
still refuses a typo."""

MAX_BATCH = 65_536
"""``--batch-size`` may be at most this. Memory, not this cap, is the real limit, checked per
campaign (:func:`triplex.campaign.estimate.check_fits`); the cap refuses an absurd value before
any estimate, and a batch this large already gives a worker minutes of work per part file."""


class CampaignInterrupted(KeyboardInterrupt):
    """The campaign was stopped (Ctrl-C, SIGTERM); ``done`` of ``total`` runs are kept."""

    def __init__(self, done: int, total: int) -> None:
        if done >= total:
            msg = (
                f"interrupted: all {total} runs are done and kept; run the same command again to "
                "write the summary and the report"
            )
        else:
            msg = (
                f"interrupted: {done} of {total} runs are done and kept; run the same command "
                "again to resume"
            )
        super().__init__(msg)
        self.done = done
        self.total = total


@dataclass
class CampaignRun:
    """What :func:`run_campaign` did, kept up to date as it goes (so that whoever passed it in
    can tell, after an interruption or an error, how far it got): runs (and run-steps)
    simulated now, skipped as done, wall time of the batches, seconds inside the simulations,
    workers and where; ``started`` once the results folder is opened and locked by this run;
    ``compile_seconds`` the one-time kernel compilation it waited for (None: none);
    ``traces_seconds`` the reruns of the worst runs with traces; ``lost_workers`` the Dask
    workers that left while it ran."""

    runs: int = 0
    run_steps: int = 0
    skipped: int = 0
    seconds: float = 0.0
    simulate_seconds: float = 0.0
    workers: int = 1
    where: str = "nothing to run"
    started: bool = False
    compile_seconds: float | None = None
    traces_seconds: float = 0.0
    lost_workers: list[str] = field(default_factory=list)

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
            "compile_seconds": None
            if self.compile_seconds is None
            else round(self.compile_seconds, 3),
            "traces_seconds": round(self.traces_seconds, 3),
            "lost_workers": list(self.lost_workers),
        }


def default_workers() -> int:
    """All the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def max_workers() -> int:
    """The most local worker processes allowed (:data:`WORKERS_PER_CORE` per core)."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


def check_workers(n: int | None) -> None:
    """``--workers``: 1 to :func:`max_workers` (:class:`~triplex.errors.ScenarioError`)."""
    top = max_workers()
    if n is not None and not 1 <= n <= top:
        raise ScenarioError(
            f"--workers: expected 1..{top} ({WORKERS_PER_CORE} per core of the "
            f"{os.cpu_count()}), got {n}"
        )


def check_batch_size(n: int | None) -> None:
    """``--batch-size``: 1 to :data:`MAX_BATCH` (:class:`~triplex.errors.ScenarioError`)."""
    if n is not None and not 1 <= n <= MAX_BATCH:
        raise ScenarioError(f"--batch-size: expected 1..{MAX_BATCH:,}, got {n}")


# ---------------------------------------------------------------------------------------------
# what the user sees: notes, warnings and bars on stderr


class _Screen:
    """Notes and bars (shown when ``enabled``); warnings always."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self._bars: list[Any] = []

    def note(self, msg: str) -> None:
        if self.enabled:
            from tqdm import tqdm

            tqdm.write(msg, file=sys.stderr)

    def warn(self, msg: str) -> None:
        from tqdm import tqdm

        tqdm.write(f"triplex: warning: {msg}", file=sys.stderr)

    def bar(self, total: int, initial: int, desc: str) -> Callable[[float], None]:
        """A bar of ``total`` runs; returns ``advance_to(runs)``: the bar goes to the whole runs'
        worth done (never backwards; the 1e-9 absorbs the rounding of a sum of fractions)."""
        from tqdm import tqdm

        bar = tqdm(
            total=total,
            initial=initial,
            desc=desc,
            unit="run",
            disable=not self.enabled,
            file=sys.stderr,
            dynamic_ncols=True,
            smoothing=0.1,
        )
        self._bars.append(bar)

        def advance_to(n: float) -> None:  # whole runs' worth: the bar shows what is done
            step = min(total, math.floor(n + 1e-9)) - bar.n
            if step > 0:
                bar.update(step)

        return advance_to

    def close(self) -> None:
        for bar in self._bars:
            bar.close()
        self._bars.clear()


def _local_executor(plan: Plan, workers: int | None, screen: _Screen, did: CampaignRun) -> Executor:
    """This process or a pool, after the kernels' one-time compilation, said as it happens:
    compiled here, once, the pool's workers then only load them from the cache."""
    from triplex.system.warmup import COMPILE_SECONDS, kernels_cached, warm_up

    n = default_workers() if workers is None else workers
    check_workers(n)
    cached = kernels_cached()
    if cached is False:
        screen.note(f"compiling kernels (one-time, about {COMPILE_SECONDS} s; cached afterwards)")
        did.compile_seconds = warm_up()
        screen.note(f"compiled kernels in {did.compile_seconds:.1f} s")
    elif n == 1:
        took = warm_up()
        if cached is None and took > 5.0:
            did.compile_seconds = took
            screen.note(f"loaded or compiled kernels in {took:.1f} s")
    if n == 1:
        return InProcess(plan)
    screen.note(f"starting {n} worker processes (each loads the kernels before its first batch)")
    return Pool(plan, n)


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
    tally: CampaignRun | None = None,
) -> tuple[CampaignRun, dict[int, BatchResult]]:
    """Run what is not done yet of ``plan`` into ``out``; returns what was run (``tally``, if
    given, is that record, updated as the campaign goes) and, when ``worst_runs(table)`` is
    given, the traces of the runs it names (``(case, run)`` each: the report's worst runs),
    rerun on the same workers after the campaign. Nothing is written if the folder holds
    another campaign or the cluster cannot be used."""
    out = Path(out)
    did = CampaignRun() if tally is None else tally
    check_workers(workers)
    check_batch_size(batch_size)
    check_results(out, plan)
    ex: Executor | None = None
    if scheduler is not None:
        check_scheduler(scheduler)
        ex = Dask(plan, scheduler, in_flight)  # before anything is written
    try:
        open_results(out, plan)
        with ResultsLock(out):
            did.started = True
            return _run_locked(plan, out, did, ex, workers, batch_size, progress, worst_runs)
    finally:
        if ex is not None:
            ex.close()


def _run_locked(
    plan: Plan,
    out: Path,
    did: CampaignRun,
    ex: Executor | None,
    workers: int | None,
    batch_size: int | None,
    progress: bool,
    worst_runs: Callable[[Any], list[tuple[int, int]]] | None,
) -> tuple[CampaignRun, dict[int, BatchResult]]:
    done = done_runs(out)
    traces: dict[int, BatchResult] = {}
    screen = _Screen(progress)
    did.skipped = plan.runs
    with _interrupts() as seen:
        try:
            if ex is None and (len(done) < plan.runs or worst_runs is not None):
                ex = _local_executor(plan, workers, screen, did)
            elif isinstance(ex, Dask):
                screen.note(
                    "(on Dask the bar moves per batch; a worker's first batch includes loading "
                    "or compiling its kernels)"
                )
            if ex is not None:
                ex.on_warning = screen.warn
                did.workers, did.where = ex.workers, ex.where
            size = batch_size or default_batch_size(plan, did.workers)
            todo = plan_batches(plan, done, size)
            did.skipped = plan.runs - sum(b.runs for b in todo)
            if todo:
                assert ex is not None
                _run_batches(plan, out, ex, todo, did, screen, seen)
            if worst_runs is not None:
                assert ex is not None
                traces = _rerun_worst(plan, out, ex, worst_runs, did, screen)
        except (KeyboardInterrupt, _ArrowCancelled):  # pyarrow turns a SIGINT in its I/O into this
            screen.close()
            if ex is not None:
                ex.close(cancel=True)
            # what the folder holds (a part renamed into place as the signal came is kept)
            raise CampaignInterrupted(len(done_runs(out)), plan.runs) from None
        finally:
            screen.close()
            if isinstance(ex, Dask):
                did.lost_workers = sorted(set(did.lost_workers) | getattr(ex, "lost", set()))
            if ex is not None:
                ex.close()
    return did, traces


def _run_batches(
    plan: Plan,
    out: Path,
    ex: Executor,
    todo: list[Batch],
    did: CampaignRun,
    screen: _Screen,
    seen: list[int],
) -> None:
    """The batches, each written as a part as it finishes; the bar moves as the executor
    reports within batches and at every part."""
    advance = screen.bar(plan.runs, did.skipped, plan.name)
    base = ex.credited()
    ex.on_progress = lambda credited: advance(did.skipped + credited - base)
    t0 = time.perf_counter()
    for res in ex.run(todo):
        b = res.batch
        write_part(out, batch_table(plan, b.run_ids, res.columns))
        if seen:
            raise KeyboardInterrupt
        did.runs += b.runs
        did.run_steps += b.runs * plan.steps(plan.locate(b.run_ids[0])[0])
        did.simulate_seconds += res.seconds
        did.seconds = time.perf_counter() - t0
        advance(did.skipped + did.runs)
    did.seconds = time.perf_counter() - t0
    screen.close()


def _rerun_worst(
    plan: Plan,
    out: Path,
    ex: Executor,
    worst_runs: Callable[[Any], list[tuple[int, int]]],
    did: CampaignRun,
    screen: _Screen,
) -> dict[int, BatchResult]:
    """The report's worst runs, rerun with their time traces, with a bar: the worst runs of
    the cases of one group in one batch (a batch's cost is mostly per frame: bitflip's 12 worst
    runs took 12 batches of one run each before), each run's result then split off its batch
    (one run gives the same bits in any batch)."""
    from .results import read_runs

    t0 = time.perf_counter()
    wanted = worst_runs(read_runs(out))
    advance = screen.bar(len(wanted), 0, "report: worst runs with traces")
    base = ex.credited()
    ex.on_progress = lambda credited: advance(credited - base)
    traces: dict[int, BatchResult] = {}
    for res in ex.run(_worst_batches(plan, wanted)):
        for one in split_result(res):
            traces[plan.locate(one.batch.run_ids[0])[0]] = one
        advance(len(traces))
    screen.close()
    did.traces_seconds = time.perf_counter() - t0
    return traces


def _worst_batches(plan: Plan, wanted: Iterable[tuple[int, int]]) -> list[Batch]:
    """``(case, run)`` pairs as traced batches: one per group, at most DEFAULT_BATCH runs."""
    group_of = {c: g for g, members in enumerate(plan.groups) for c in members}
    by_group: dict[int, list[int]] = {}
    for c, r in wanted:
        by_group.setdefault(group_of.get(c, -1 - c), []).append(plan.run_id(c, r))
    return [
        Batch(tuple(ids[k : k + DEFAULT_BATCH]), traces=True)
        for ids in by_group.values()
        for k in range(0, len(ids), DEFAULT_BATCH)
    ]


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
