"""What a campaign will cost before it runs: cases, runs, run-steps, time and memory.

:func:`estimate` reads a :class:`~triplex.campaign.plan.Plan` (nothing is simulated) and gives an
:class:`Estimate`; :func:`format_estimate` is what ``triplex run --dry-run`` prints. A run-step is
one controller period of one run (``Plan.steps(case)`` of them per run), the unit the simulation
costs in.

Time: a batch of ``B`` runs of ``T`` steps costs ``T * (FRAME_SECONDS + B * RUN_STEP_SECONDS)``
core-seconds (a frame costs the same Python work whatever the batch, plus the kernels' work per
run), and the batches are spread over the workers (never more workers than batches). Both
constants are CPU time measured on the machine the project is developed on (see
:data:`RUN_STEP_SECONDS`): an estimate for a machine like that one, not a promise for another.
The one-time compilation of the numba kernels (tens of seconds on a fresh install, nothing once
they are cached) is not included.

Memory: a worker holds one batch at a time; its peak is :data:`BASE_BYTES` (the interpreter,
numpy, numba and the loaded kernels: the same for any batch) plus, per run of the batch,
:data:`RUN_BYTES` of state and :data:`STEP_BYTES` per run-step (the filtered force kept over the
run for the isolation fits, and the fits' windows), plus :data:`SHARED_STEP_BYTES` per step shared
by the batch (the time grid and the disturbance on the plant's substeps). :func:`batch_bytes` is
that model; the constants were measured with ``tracemalloc`` and ``ru_maxrss`` (see
:data:`RUN_BYTES`). A batch above :data:`MEMORY_LIMIT` is refused (:func:`check_fits`), and the
default batch (:func:`default_batch_size`) is never larger than what fits.
"""

from __future__ import annotations

import math
from collections.abc import Sized
from dataclasses import dataclass
from typing import Protocol

from triplex.errors import ScenarioError


class PlanLike(Protocol):
    """What an estimate reads of a :class:`triplex.campaign.plan.Plan` (a protocol, so that
    this module, which the planner uses for its caps, does not import the planner)."""

    @property
    def source(self) -> str: ...
    @property
    def sweep_line(self) -> int: ...
    @property
    def runs(self) -> int: ...
    @property
    def seeds(self) -> int: ...
    @property
    def cases(self) -> Sized: ...
    @property
    def groups(self) -> tuple[tuple[int, ...], ...]: ...
    def steps(self, case: int) -> int: ...


__all__ = [
    "BASE_BYTES",
    "DEFAULT_BATCH",
    "FRAME_SECONDS",
    "MEMORY_LIMIT",
    "RUN_BYTES",
    "RUN_STEPS_PER_S",
    "RUN_STEP_SECONDS",
    "SHARED_STEP_BYTES",
    "STEP_BYTES",
    "Estimate",
    "batch_bytes",
    "batch_seconds",
    "check_fits",
    "default_batch_size",
    "duration_text",
    "estimate",
    "format_estimate",
    "largest_batch",
    "size_text",
]

FRAME_SECONDS = 1.6e-3
"""Core-seconds per frame of a batch, whatever its size (the Python work of one frame).

Measured: ``python /tmp/h2a/measure_time.py B 0.5`` (the campaign of
``benchmarks/bench_campaign.py``, one fault per plane, 0.5 s runs = 1000 frames, one numba
thread, kernels warm, ``time.process_time`` around one ``triplex.simulate`` call) took 1.528,
2.433 and 4.377 ms of CPU per frame for B = 1, 64 and 256 runs, on the 2-core development
machine (Python 3.11) while about seven other sessions shared it: its wall time was about ten
times the CPU time, and ``python -m benchmarks --only campaign --repeat 1`` gave 15,155
run-steps/s of wall time for the bare simulations at that load. The least-squares line through
the three, 1.61 ms + 10.9 us per run, is within 6 % of each; CPU time is what one idle core of
such a machine would take.
"""

RUN_STEP_SECONDS = 1.1e-5
"""Core-seconds per run-step beyond :data:`FRAME_SECONDS` (the slope of the line above)."""

DEFAULT_BATCH = 256
"""Runs per batch by default (:data:`triplex.campaign.runner.DEFAULT_BATCH`)."""

RUN_STEPS_PER_S = DEFAULT_BATCH / (FRAME_SECONDS + DEFAULT_BATCH * RUN_STEP_SECONDS)
"""Run-steps per core-second in batches of :data:`DEFAULT_BATCH` (about 58,000)."""

BASE_BYTES = 300 * 2**20
"""A worker's resident memory before its first batch: 280 MiB measured (``ru_maxrss`` after
importing triplex and running one warm-up frame: 293.4-293.7 MB over five fresh interpreters),
rounded up to 300 MiB."""

RUN_BYTES = 40_000
"""Bytes of state per run of a batch, whatever the duration: 37,026 B measured, rounded up.

Measured with ``python /tmp/h2a/measure_mem.py B DURATION`` (``tracemalloc`` peak over one
``triplex.simulate`` call of the same campaign as :data:`FRAME_SECONDS`; numba's own allocations
are not traced, and the resident memory grew by 1-2 MB more than the traced peak): the peak was
449,589 / 878,436 B (B = 1, 1000 / 4000 steps), 3,828,932 / 7,401,280 B (B = 64) and
14,207,916 / 27,587,444 B (B = 256). A least-squares reading of the six: 269,512 B per call,
37,026 B per run, 126 B per step and 16.9 B per run-step; the model with the rounded constants
over-predicts a seventh measurement (B = 32, 16,000 steps: 11,624,915 B) by 5 %."""

STEP_BYTES = 18
"""Bytes per run and step: 16.9 B measured (:data:`RUN_BYTES`), rounded up; 8 B of it is the
filtered transmitted force kept over the run (float64)."""

SHARED_STEP_BYTES = 128
"""Bytes per step shared by a batch: 126 B measured (:data:`RUN_BYTES`): the time grid, and
the disturbance at the plant's 4 substeps per step."""

MEMORY_LIMIT = 2 * 2**30
"""Peak bytes a worker may need: 2 GiB.

Why: a worker is a core (one numba thread each), and 2 GiB per core is what a modest machine
has (an 8 GB laptop with 4 cores; Dask gives each worker the machine's memory divided by the
workers by default). It holds any run of the schema's longest duration at the reference rate
(3600 s at 2 kHz: 1.27 GiB for a batch of one, :func:`batch_bytes`), and any default batch of
the shipped scenarios (256 runs of 2 s: 0.32 GiB)."""


@dataclass(frozen=True)
class Estimate:
    """The cost of a campaign: ``cases``, ``runs``, ``run_steps`` (controller periods over all
    runs); ``seconds`` the estimated wall time on ``workers`` cores and ``seconds_per_core`` the
    total core-seconds; ``peak_bytes`` the estimated peak memory of one worker with batches of
    ``batch_size`` runs; ``batches`` how many batches; ``note`` what the figures assume."""

    cases: int
    runs: int
    run_steps: int
    seconds: float
    seconds_per_core: float
    peak_bytes: int
    note: str
    workers: int = 1
    batch_size: int = 1
    batches: int = 0

    @property
    def fits(self) -> bool:
        """Whether a worker's estimated peak stays within :data:`MEMORY_LIMIT`."""
        return self.peak_bytes <= MEMORY_LIMIT


def batch_seconds(runs: int, steps: int) -> float:
    """Estimated core-seconds of one batch of ``runs`` runs of ``steps`` steps."""
    return steps * (FRAME_SECONDS + runs * RUN_STEP_SECONDS)


def batch_bytes(runs: int, steps: int) -> int:
    """Estimated peak bytes of a worker simulating a batch of ``runs`` runs of ``steps`` steps."""
    return int(BASE_BYTES + runs * (RUN_BYTES + STEP_BYTES * steps) + SHARED_STEP_BYTES * steps)


def largest_batch(steps: int, limit: int = MEMORY_LIMIT) -> int:
    """The most runs of ``steps`` steps one batch may hold within ``limit`` bytes (0: none)."""
    room = limit - BASE_BYTES - SHARED_STEP_BYTES * steps
    per = RUN_BYTES + STEP_BYTES * steps
    return max(0, room // per)


def default_batch_size(plan: PlanLike, workers: int = 1) -> int:
    """The runner's default batch: ``DEFAULT_BATCH`` runs, fewer for a small campaign (so that
    every worker gets some, at least 8), and never more than fit in :data:`MEMORY_LIMIT` for
    the plan's longest run (at least 1: :func:`check_fits` refuses a run that alone does not
    fit)."""
    per = math.ceil(plan.runs / max(1, workers))
    size = max(8, min(DEFAULT_BATCH, per))
    return max(1, min(size, largest_batch(_max_steps(plan))))


def _max_steps(plan: PlanLike) -> int:
    return max((plan.steps(m[0]) for m in _groups(plan)), default=0)


def _groups(plan: PlanLike) -> tuple[tuple[int, ...], ...]:
    return plan.groups or tuple((c,) for c in range(len(plan.cases)))


def estimate(plan: PlanLike, *, workers: int = 1, batch_size: int | None = None) -> Estimate:
    """The cost of running ``plan`` on ``workers`` cores with batches of ``batch_size`` runs
    (default :func:`default_batch_size`): each group's runs in batches, as the runner cuts
    them; the wall time is the core-seconds shared by the workers, or the longest batch."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ScenarioError(f"workers: expected an integer >= 1, got {workers!r}")
    if batch_size is None:
        batch_size = default_batch_size(plan, workers)
    elif isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise ScenarioError(f"batch size: expected an integer >= 1, got {batch_size!r}")
    run_steps = batches = 0
    core_s = longest = 0.0
    peak = batch_bytes(0, 0)
    for members in _groups(plan):
        steps = plan.steps(members[0])  # the cases of a group share their duration
        n = len(members) * plan.seeds
        k = math.ceil(n / batch_size)
        run_steps += n * steps
        batches += k
        core_s += steps * (k * FRAME_SECONDS + n * RUN_STEP_SECONDS)
        longest = max(longest, batch_seconds(min(n, batch_size), steps))
        peak = max(peak, batch_bytes(min(n, batch_size), steps))
    wall = max(core_s / max(1, min(workers, batches)), longest)
    note = (
        f"CPU time measured on the developers' 2-core machine ({RUN_STEPS_PER_S:,.0f} "
        f"run-steps/s per core in batches of {DEFAULT_BATCH}); kernel compilation excluded"
    )
    return Estimate(
        cases=len(plan.cases),
        runs=plan.runs,
        run_steps=run_steps,
        seconds=wall,
        seconds_per_core=core_s,
        peak_bytes=peak,
        note=note,
        workers=workers,
        batch_size=batch_size,
        batches=batches,
    )


def check_fits(plan: PlanLike, e: Estimate) -> None:
    """Refuse (one-line :class:`~triplex.errors.ScenarioError` at the file's ``sweep:`` line) a
    batch whose estimated peak exceeds :data:`MEMORY_LIMIT`."""
    if e.fits:
        return
    biggest = largest_batch(_max_steps(plan))
    hint = f"; use a batch size of at most {biggest}" if biggest >= 1 else ""
    where = f"{plan.source}:{plan.sweep_line}" if plan.sweep_line else plan.source
    raise ScenarioError(
        f"{where}: {e.runs:,} runs in batches of {e.batch_size}: a worker would need "
        f"about {size_text(e.peak_bytes)}, more than the {size_text(MEMORY_LIMIT)} allowed{hint}"
    )


def size_text(n: float) -> str:
    """``n`` bytes in binary units (``1.3 GiB``)."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if abs(n) < 1024 or unit == "TiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TiB"  # pragma: no cover - the loop returns


def duration_text(s: float) -> str:
    """``s`` seconds as s, min, h or days."""
    if s < 0.1:
        return "under 0.1 s"
    if s < 60:
        return f"{s:.1f} s"
    if s < 3600:
        return f"{s / 60:.1f} min"
    if s < 86400:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"


def format_estimate(e: Estimate) -> str:
    """A few lines for ``--dry-run``: cases, runs, run-steps, time on the workers, memory."""
    return "\n".join(
        [
            f"cases:      {e.cases:,}",
            f"runs:       {e.runs:,} in {e.batches:,} batches of at most {e.batch_size}",
            f"run-steps:  {e.run_steps:,}",
            f"time:       about {duration_text(e.seconds)} on {e.workers} "
            f"core{'s' if e.workers != 1 else ''} ({duration_text(e.seconds_per_core)} on one)",
            f"memory:     about {size_text(e.peak_bytes)} peak per worker"
            + ("" if e.fits else f" (more than the {size_text(MEMORY_LIMIT)} allowed)"),
            f"estimate:   {e.note}",
        ]
    )
