"""The Dask executor: a campaign's batches on an existing ``distributed`` cluster.

Before anything is written the scheduler is reached with a timeout (:data:`CONNECT_TIMEOUT`: a
port that accepts and says nothing would otherwise hang ``distributed.Client`` for ever), asked
who it is (:func:`probe_scheduler`), shown to have workers (:data:`WORKER_WAIT`) and each
worker asked for triplex and its version. The plan is scattered once; each batch is submitted
with ``pure=False`` and retries, a few in flight per worker; a worker that leaves is reported
with the runs it held, which are retried on the others; what goes wrong on the cluster is a
:class:`~triplex.errors.CampaignError` naming it.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import queue
import socket
import time
from collections.abc import Iterable, Iterator
from typing import Any

from triplex.errors import CampaignError, ScenarioError

from .batch import Batch, BatchResult, run_batch
from .executors import POLL, Executor
from .plan import Plan

__all__ = [
    "CONNECT_TIMEOUT",
    "RESUBMITS",
    "WORKER_WAIT",
    "Dask",
    "check_scheduler",
    "probe_scheduler",
]

CONNECT_TIMEOUT = 10.0
"""Seconds to reach a Dask scheduler and hear it answer (a port that accepts and says nothing
would otherwise hang ``distributed.Client`` for ever, whatever its own timeout)."""

WORKER_WAIT = 10.0
"""Seconds to wait for a scheduler with no workers to get one before giving up."""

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


class Dask(Executor):
    """A Dask cluster, reached and checked before anything is written (:func:`probe_scheduler`),
    the plan scattered to every worker once."""

    def __init__(self, plan: Plan, address: str, in_flight: int | None) -> None:
        super().__init__()
        try:
            from distributed import Client
        except ImportError as e:  # pragma: no cover - a declared dependency
            raise ScenarioError(f"--scheduler needs dask.distributed: {e}") from None
        check_scheduler(address)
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


def check_scheduler(address: str) -> None:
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
