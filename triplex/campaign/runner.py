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

Nothing is written before a run can start: a scheduler is reached (with a timeout,
:data:`CONNECT_TIMEOUT`), asked who it is and shown to have workers before the results folder is
created; what goes wrong on the cluster or in a worker is a :class:`CampaignError` (exit status
3 on the command line), a lost Dask worker a warning naming it and the batches it held.

Progress tells the truth: a line while the kernels compile (the first run of a fresh install,
:func:`triplex.system.warmup.kernels_cached`), a bar that moves within a batch on local workers
(the simulation's frame callback, through a shared counter for worker processes; on Dask it
moves per batch: a task reports only when it ends), and a bar of its own for the report's
worst-run reruns.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import multiprocessing
import os
import queue
import signal
import socket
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

from triplex.errors import CampaignError, ScenarioError
from triplex.system.recorders import fault_labels
from triplex.system.simulation import simulate

from .estimate import DEFAULT_BATCH, default_batch_size
from .expect import judge
from .plan import Plan, run_inputs
from .results import (
    ResultsLock,
    batch_table,
    check_results,
    done_runs,
    open_results,
    write_part,
)

__all__ = [
    "CONNECT_TIMEOUT",
    "DEFAULT_BATCH",
    "MAX_BATCH",
    "WORKERS_PER_CORE",
    "WORKER_WAIT",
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

CONNECT_TIMEOUT = 10.0
"""Seconds to reach a Dask scheduler and hear it answer (a port that accepts and says nothing
would otherwise hang ``distributed.Client`` for ever, whatever its own timeout)."""

WORKER_WAIT = 10.0
"""Seconds to wait for a scheduler with no workers to get one before giving up."""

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


@dataclass(frozen=True)
class Batch:
    """The runs ``run_ids`` (of one group of cases); ``traces``: keep the time traces of every
    run of the batch (the report's worst runs, batched by group: :func:`_rerun_worst`)."""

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


def run_batch(
    plan: Plan, batch: Batch, progress: Callable[[float], None] | None = None
) -> BatchResult:
    """Simulate one batch and judge its runs (what a worker does). ``progress``, if given, is
    called as the frames go with the runs' worth done so far (``runs * frames / all frames``,
    a float up to ``batch.runs``)."""
    ci = plan.locate(batch.run_ids[0])[0]
    case = plan.cases[ci]
    faults, seeds, drawn = run_inputs(plan, batch.run_ids)
    frames = None
    if progress is not None:
        n, steps, report = batch.runs, plan.steps(ci), progress

        def frames(k: int) -> None:
            report(n * k / steps)

    t0 = time.perf_counter()
    with _SIM_LOCK:
        res = simulate(
            plan.system,
            faults,
            case.duration,
            seeds,
            case.disturbance,
            traces=batch.traces,
            progress=frames,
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
# executors: each yields results as batches finish, with a bounded number in flight, and calls
# ``on_progress(credited)`` with the runs' worth simulated so far (within batches: local only)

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


class _Executor:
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


class _InProcess(_Executor):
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


class _Pool(_Executor):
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


_VERSION_EXPR = "__import__('triplex._version', fromlist=['__version__']).__version__"


def _dask_task(plan: Plan, batch: Batch) -> BatchResult:
    import numba

    numba.set_num_threads(1)  # (per calling thread) a worker thread is a core, as in a pool
    return run_batch(plan, batch)


RESUBMITS = 3
"""How many times a batch the scheduler cancelled is submitted again before it is an error."""


def _cancelled(e: BaseException) -> bool:
    return type(e).__name__ in ("FutureCancelledError", "CancelledError")


def _runs_text(batch: Batch) -> str:
    a, b = batch.run_ids[0], batch.run_ids[-1]
    return f"run {a}" if a == b else f"runs {a}-{b}"


def _cluster_error(e: BaseException, batch: Batch | None) -> CampaignError:
    """What went wrong on the cluster, in one line (the remote traceback is in the log)."""
    what = str(e) if type(e) is Exception else f"{type(e).__name__}: {e}"  # a remote error
    where = f"{_runs_text(batch)} failed on the cluster" if batch else "the cluster failed"
    if "ModuleNotFoundError" in what or "No module named" in what:
        from triplex._version import __version__

        return CampaignError(
            f"a Dask worker cannot import triplex ({what}): install triplex {__version__} (the "
            "same version as here) on every worker"
        )
    if type(e).__name__ == "KilledWorker":
        tries = getattr(e, "allowed_failures", -2) + 1
        last = getattr(getattr(e, "last_worker", None), "address", "?")
        return CampaignError(
            f"{where}: every worker that ran it died ({tries} in a row, the last {last}): out "
            "of memory? try a smaller --batch-size"
        )
    return CampaignError(f"{where}: {what}")


class _Dask(_Executor):
    """A Dask cluster, reached and checked before anything is written (:func:`probe_scheduler`),
    the plan scattered to every worker once."""

    def __init__(self, plan: Plan, address: str, in_flight: int | None) -> None:
        super().__init__()
        try:
            from distributed import Client
        except ImportError as e:  # pragma: no cover - a declared dependency
            raise ScenarioError(f"--scheduler needs dask.distributed: {e}") from None
        _check_scheduler(address)
        _wait_for_workers(address, probe_scheduler(address, CONNECT_TIMEOUT))
        try:
            self._client = Client(address, timeout=f"{CONNECT_TIMEOUT}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as e:
            raise CampaignError(
                f"--scheduler {address}: cannot reach the Dask scheduler: {e}"
            ) from None
        self._closed = False
        self.address = address
        try:
            info = self._client.scheduler_info(n_workers=-1)
            self._known = set(info.get("workers", {}))
            threads = sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values())
            self.workers = max(1, len(self._known))
            self.where = f"dask {address}, {self.workers} workers, {threads} threads"
            self._in_flight = in_flight or max(2, 2 * threads)
            self._check_workers_have_triplex()
            self._plan_value = plan
            self._plan = self._client.scatter(plan, broadcast=True, hash=False)
        except CampaignError:
            self.close()
            raise
        except Exception as e:
            self.close()
            raise _cluster_error(e, None) from None
        self.lost: set[str] = set()
        self._pending: dict[Any, Batch] = {}
        self._events: queue.Queue[Any] = queue.Queue()
        self._client.subscribe_topic("all", self._events.put)

    def _check_workers_have_triplex(self) -> None:
        """Every worker imports triplex, this version: a worker without it would otherwise
        fail to load the scattered plan from its peers and retry for ever (a hung campaign, seen
        with one such worker among good ones). Asked with the builtin ``eval`` of a fixed
        expression: the one function a worker without triplex can still unpickle."""
        from triplex._version import __version__

        got = self._client.run(eval, _VERSION_EXPR, on_error="return")
        bad = {w: v for w, v in sorted(got.items()) if v != __version__}
        if not bad:
            return
        w, v = next(iter(bad.items()))
        more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
        if isinstance(v, BaseException):
            raise CampaignError(
                f"Dask worker {w}{more} cannot import triplex ({type(v).__name__}: {v}): "
                f"install triplex {__version__} (the same version as here) on every worker"
            )
        raise CampaignError(
            f"Dask worker {w}{more} has triplex {v}, this is {__version__}: install the same "
            "version on every worker (a run gives the same bits only with the same code)"
        )

    def run(self, batches: Iterable[Batch]) -> Iterator[BatchResult]:
        it = iter(batches)
        done: queue.Queue[Any] = queue.Queue()
        self._pending = {}
        again: dict[Batch, int] = {}

        def submit(b: Batch | None) -> None:
            if b is not None:
                f = self._client.submit(_dask_task, self._plan, b, pure=False, retries=2)
                self._pending[f] = b
                f.add_done_callback(done.put)

        for _ in range(self._in_flight):
            submit(next(it, None))
        while self._pending:
            try:
                f = done.get(timeout=POLL)
            except queue.Empty:
                self._watch()
                continue
            self._watch()  # before the batch leaves the pending ones
            b = self._pending.pop(f)
            try:
                res = f.result()
            except Exception as e:
                if not _cancelled(e) or again.get(b, 0) >= RESUBMITS:
                    raise _cluster_error(e, b) from None
                again[b] = again.get(b, 0) + 1
                self._resubmit(b, e)
                submit(b)
                continue
            yield res
            submit(next(it, None))

    def _resubmit(self, b: Batch, e: BaseException) -> None:
        """A batch the scheduler cancelled (seen after a worker was lost: its task "already
        forgotten"): said, the plan scattered again if it went with the worker, and the batch
        submitted again; its result is the same bits wherever and however often it runs."""
        self.on_warning(f"{_runs_text(b)} cancelled on the cluster ({e}); submitted again")
        if self._plan.status != "finished":
            self._plan = self._client.scatter(self._plan_value, broadcast=True, hash=False)

    def _watch(self) -> None:
        """Report each worker that left: the scheduler's ``remove-worker`` event (topic
        ``all``) names it and the tasks it was processing, which the scheduler gives to the
        other workers (up to ``distributed.scheduler.allowed-failures`` deaths per task)."""
        while True:
            try:
                _, msg = self._events.get_nowait()
            except queue.Empty:
                return
            if not isinstance(msg, dict) or msg.get("action") != "remove-worker":
                continue
            w = str(msg.get("worker", "?"))
            keys = set(msg.get("processing-tasks", ()))
            held = sorted(
                (b for f, b in self._pending.items() if f.key in keys), key=lambda b: b.run_ids
            )
            self.lost.add(w)
            how = "retired" if msg.get("expected") else "lost"
            if held:
                what = f"with {', '.join(_runs_text(b) for b in held)} in progress: retried on"
                self.on_warning(f"Dask worker {w} left the cluster ({how}) {what} the others")
            else:
                self.on_warning(
                    f"Dask worker {w} left the cluster ({how}); no batch of this campaign was on it"
                )

    def close(self, cancel: bool = False) -> None:
        if getattr(self, "_closed", True):
            return
        self._closed = True
        if cancel and getattr(self, "_pending", None):
            with contextlib.suppress(Exception):
                self._client.cancel(list(self._pending))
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


def probe_scheduler(address: str, timeout: float) -> dict[str, Any]:
    """Ask what listens at ``address`` who it is (Dask's ``identity`` call), within
    ``timeout`` seconds for each step: a closed port, an unknown host, a silent or foreign
    server are a :class:`CampaignError` naming the address, in seconds, not a hang.
    ``tcp://`` only (other schemes need security settings: left to ``distributed.Client``)."""
    import asyncio

    from distributed.comm.addressing import get_address_host_port, parse_address
    from distributed.comm.core import connect

    if parse_address(address)[0] != "tcp":
        return {}
    host, port = get_address_host_port(address)
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except ConnectionRefusedError:
        raise CampaignError(
            f"--scheduler {address}: connection refused: no Dask scheduler listens there "
            "(start one with `dask scheduler`; its address is printed as it starts)"
        ) from None
    except OSError as e:
        why = "no answer" if isinstance(e, TimeoutError) else (e.strerror or str(e))
        raise CampaignError(
            f"--scheduler {address}: cannot reach it within {timeout:g} s ({why})"
        ) from None

    async def ask() -> Any:
        comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
        try:
            await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), timeout)
            return await asyncio.wait_for(comm.read(), timeout)
        finally:
            comm.abort()

    with cf.ThreadPoolExecutor(1) as pool:  # its own event loop, whatever this thread runs
        try:
            info = pool.submit(asyncio.run, ask()).result()
        except Exception:
            info = None
    if not isinstance(info, dict) or "type" not in info:
        raise CampaignError(
            f"--scheduler {address}: something accepts connections there but no Dask scheduler "
            f"answered within {timeout:g} s: is it the scheduler's address (default port 8786)?"
        )
    if info["type"] != "Scheduler":
        raise CampaignError(
            f"--scheduler {address}: that is a Dask {info['type']}, not a scheduler"
        )
    return info


def _wait_for_workers(address: str, info: dict[str, Any]) -> None:
    """A scheduler with no worker is given :data:`WORKER_WAIT` seconds to get one."""
    end = time.monotonic() + WORKER_WAIT
    while info and not info.get("n_workers", len(info.get("workers", ()))):
        if time.monotonic() >= end:
            raise CampaignError(
                f"--scheduler {address}: the scheduler has no workers (waited {WORKER_WAIT:g} s); "
                f"start some with `dask worker {address} --nthreads 1`"
            )
        time.sleep(min(0.5, WORKER_WAIT))
        info = probe_scheduler(address, CONNECT_TIMEOUT)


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


def _local_executor(
    plan: Plan, workers: int | None, screen: _Screen, did: CampaignRun
) -> _Executor:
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
        return _InProcess(plan)
    screen.note(f"starting {n} worker processes (each loads the kernels before its first batch)")
    return _Pool(plan, n)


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
    ex: _Executor | None = None
    if scheduler is not None:
        _check_scheduler(scheduler)
        ex = _Dask(plan, scheduler, in_flight)  # before anything is written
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
    ex: _Executor | None,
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
            elif isinstance(ex, _Dask):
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
            if isinstance(ex, _Dask):
                did.lost_workers = sorted(set(did.lost_workers) | getattr(ex, "lost", set()))
            if ex is not None:
                ex.close()
    return did, traces


def _run_batches(
    plan: Plan,
    out: Path,
    ex: _Executor,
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
    ex: _Executor,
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


def split_result(res: BatchResult) -> list[BatchResult]:
    """One :class:`BatchResult` per run of a batch (its columns and traces of that run alone;
    the traces ``t`` and ``f_d`` are the batch's, shared by its runs)."""
    out = []
    for i, rid in enumerate(res.batch.run_ids):
        columns = {k: np.asarray(v)[i : i + 1] for k, v in res.columns.items()}
        traces = {
            k: v if k in _SHARED_TRACES else np.asarray(v)[i : i + 1] for k, v in res.traces.items()
        }
        out.append(BatchResult(Batch((rid,), res.batch.traces), columns, traces, res.seconds))
    return out


_SHARED_TRACES = ("t", "f_d")
"""The traces of a batch that have no run axis (:meth:`TraceRecorder.traces`)."""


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
