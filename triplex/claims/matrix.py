"""Two-fail operative, measured as the claim it is: P(operative) per ordered pair of fault kinds
and gap class, with exact bounds (the paper: "two-fail operative"; its servoactuator "will
continue to work satisfactorily after any two failures").

A :class:`MatrixClaim` covers one plane (``sensor``, ``controller``, ``actuator``) or whole
channels (``channel``). Its **cells** are every ordered pair ``(first kind, second kind)`` of the
kinds the search draws in that plane (:func:`~triplex.claims.draw.kinds_of`) and every gap class
of :data:`GAPS` (the same sample, 0-50 ms, 50-500 ms). One example of a cell: the first fault in
one channel at an onset in :data:`ONSETS`, the second in another channel after a gap drawn in
the cell's class, both permanent, each at or above its kind's declared second-fault size
(:data:`~triplex.claims.space.LOCATABLE`; for a kind declared not locatable, at or above its
declared detectable size, :data:`~triplex.claims.space.DETECTION`), in a disturbance of the
claims' space (example ``i`` of every cell shares disturbance ``i // GROUP``: the cells are
compared on the same disturbances, and one batch runs :data:`GROUP` examples of every cell).

Each run is classified (:func:`classify`):

- **operative**: no invariant broken, no healthy unit isolated in any plane, no plane
  ``FAILED``, never fail-passive (no channel but a faulty channel's, not the system), isolation
  at least :data:`~triplex.claims.claims.MIN_ISOLATION_DB` at the end of the run and again over
  the window 0.75-1 s after the last isolation (``isolation_db_recovered``: "within 1 s after the
  second fault is isolated"; :data:`~triplex.claims.claims.MANOEUVRE_DB` where a manoeuvre's
  load ramps in the window or stopped ramping less than
  :data:`~triplex.claims.claims.MANOEUVRE_SETTLE` before it:
  :func:`~triplex.claims.claims.isolation_bound`);
- **explicit**: not operative, but the system says so: a plane ``FAILED``, a channel or the
  system fail-passive, and never a healthy unit isolated while a faulty one stays in use
  (:func:`~triplex.claims.claims.explicit_failure`);
- **silent**: neither. A silent run is a bug wherever it happens.

The claim holds when every **claimed** cell (both kinds declared locatable) has P(operative)
at least :data:`MIN_P_OPERATIVE` at the lower end of its exact two-sided 95 % interval (so at
least 72 runs per cell: 60 of 60 reads only 0.940) and no cell, claimed or not, has a silent
run; it fails on a silent run or a claimed cell whose interval lies below the bound, and is
``open`` while some claimed cell has too few runs to say (:attr:`CellResult.state`). Unclaimed
cells are measured and shown: they are the limits the README names.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from faults import PLANES
from triplex.campaign.summary import clopper_pearson
from triplex.claims.claims import (
    MIN_ISOLATION_DB,
    explicit_failure,
    failed_code,
    faulty_units,
    healthy_isolated,
    isolation_bound,
)
from triplex.claims.draw import draw_disturbance, draw_value, kinds_of
from triplex.claims.search import run_examples
from triplex.claims.space import (
    DETECTION,
    LOCATABLE,
    SIZES,
    DisturbanceCase,
    Example,
    FaultCase,
    Range,
)
from triplex.errors import ConfigError
from triplex.system.config import SystemConfig, reference_system

__all__ = [
    "GAPS",
    "GROUP",
    "MATRIX_CLAIMS",
    "MIN_P_OPERATIVE",
    "ONSETS",
    "Cell",
    "CellResult",
    "Gap",
    "MatrixClaim",
    "MatrixResult",
    "classify",
    "draw_cell_example",
    "draw_matrix",
    "format_matrix",
    "get_matrix_claim",
    "matrix_claim_names",
    "search_matrix",
    "summary_line",
]

MIN_P_OPERATIVE = 0.95
"""The lower end of the exact two-sided 95 % interval of P(operative) every claimed cell
reaches."""

ONSETS = (0.35, 1.0)
"""The first fault's onset range (s): the identification moves the gains from 0.3 s, and the
last second onset (1.5 s) leaves the recovery window (0.75-1 s after its isolation) and the
end-of-run window (the last 0.5 s of 3 s) inside the run."""

RECOVERY_WINDOW = (0.75, 1.0)
"""The window (s after the last isolation) ``isolation_db_recovered`` is measured over. A
last isolation so late that the window ends after the run (a latent fault isolated in its last
second: an open coil found when the demand grows) leaves nothing to measure there: the run is
judged by its end-of-run isolation alone."""

DT = 5e-4  # s: the controller's frame (onsets and gaps on its grid)

GROUP = 5
"""Example indices per batch: one batch holds ``GROUP`` examples of every cell (540 runs for
the sensor matrix: large enough that the per-frame cost of a batch is small against its runs).
Example ``i`` of every cell flies disturbance ``i`` (75 disturbances per matrix at 75 runs per
cell; each run its own, :func:`triplex.simulate`'s ``disturbances``)."""


@dataclass(frozen=True)
class Gap:
    """A gap class: the second fault ``lo`` to ``hi`` frames after the first (inclusive)."""

    name: str
    lo: int
    hi: int


GAPS = (Gap("same sample", 0, 0), Gap("0-50 ms", 1, 100), Gap("50-500 ms", 101, 1000))
"""The gap classes of the matrix, in frames of 0.5 ms: 0, 0.5-50 ms, 50.5-500 ms."""


@dataclass(frozen=True)
class Cell:
    """One cell of a matrix: the first fault's kind, the second's, the gap class (index into
    :data:`GAPS`)."""

    first: str
    second: str
    gap: int

    @property
    def name(self) -> str:
        return f"{self.first}->{self.second} {GAPS[self.gap].name}"


@dataclass(frozen=True)
class MatrixClaim:
    """Two faults in ``plane`` (or two whole channels): see the module docstring."""

    name: str
    plane: str
    statement: str

    @property
    def kinds(self) -> tuple[str, ...]:
        return kinds_of(self.plane)

    def cells(self) -> list[Cell]:
        """Every cell, first kind major, then second kind, then gap class."""
        return [Cell(a, b, g) for a in self.kinds for b in self.kinds for g in range(len(GAPS))]

    def claimed(self, cell: Cell) -> bool:
        """Whether the claim covers ``cell``: both kinds declared locatable (at the same sample
        too, for the same-sample class)."""
        locs = [LOCATABLE.get((self.plane, k)) for k in (cell.first, cell.second)]
        if any(loc is None for loc in locs):
            return False
        return cell.gap != 0 or all(loc is not None and loc.same_sample for loc in locs)


def _min_size(plane: str, kind: str, param: str) -> float:
    """The smallest size a matrix example draws for ``param`` of ``kind``: the larger of the
    declared second-fault size and the declared detectable size (a first fault below
    detection is the latent-then-second claim's), else the search's own range; an
    intermittent sensor fault from the bias's declared size."""
    loc = LOCATABLE.get((plane, kind))
    det = DETECTION.get((plane, kind))
    sizes = [d.min_size for d in (loc, det) if d is not None and d.param == param]
    if plane == "sensor" and kind == "intermittent" and param == "size":
        bias = DETECTION[("sensor", "bias")]
        sizes.append(0.0 if bias is None else bias.min_size)
    return max(sizes, default=0.0)


def _draw_fault(rng: np.random.Generator, plane: str, channel: int, kind: str,
                at: float) -> FaultCase:  # fmt: skip
    """A permanent fault of ``kind`` at ``at``, each size at or above its declared minimum."""
    params = []
    for name, r in SIZES[(plane, kind)].items():
        lo = max(r.lo, _min_size(plane, kind, name))
        params.append((name, draw_value(rng, Range(lo, max(lo, r.hi), r.log, r.signed, r.integer))))
    return FaultCase(plane, channel, kind, at=at, params=tuple(params))


def draw_cell_example(rng: np.random.Generator, plane: str, cell: Cell,
                      dist: DisturbanceCase) -> Example:  # fmt: skip
    """One example of ``cell`` (see the module docstring) in ``dist``."""
    c1, c2 = (int(c) + 1 for c in rng.permutation(3)[:2])
    t1 = round(round(float(rng.uniform(*ONSETS)) / DT) * DT, 4)
    gap = GAPS[cell.gap]
    t2 = round(t1 + int(rng.integers(gap.lo, gap.hi + 1)) * DT, 4)
    a = _draw_fault(rng, plane, c1, cell.first, t1)
    b = _draw_fault(rng, plane, c2, cell.second, t2)
    return Example((a, b), dist, int(rng.integers(0, 2**62)))


Verdict = tuple[str, str]  # ("operative" | "explicit" | "silent", why not operative)


def _fail_passive(m: dict[str, float], ex: Example) -> str:
    if not math.isnan(m["system.failsafe_at"]):
        return f"system fail-passive at {m['system.failsafe_at']:.4f} s"
    dead = {f.channel for f in ex.faults if f.plane == "channel"}
    for c in (1, 2, 3):
        at = m[f"channel.{c}.failsafe_at"]
        if c not in dead and not math.isnan(at):
            return f"channel {c} fail-passive at {at:.4f} s"
    return ""


def _not_operative(m: dict[str, float], ex: Example, duration: float) -> str:
    """Why the run is not operative ("" if it is)."""
    bad = healthy_isolated(m, faulty_units(ex.faults), PLANES) or _fail_passive(m, ex)
    if bad:
        return bad
    for p in PLANES:
        if m[f"{p}.status"] == failed_code(p):
            return f"{p} plane FAILED at {m[f'{p}.failed_at']:.4f} s"
    d = ex.disturbance
    bound = isolation_bound(d, duration - 0.5, duration)
    if not m["isolation_db"] >= bound:
        return f"isolation {m['isolation_db']:.1f} dB at the end (< {bound:g})"
    last = max(
        (m[f"{p}.{c}.isolated_at"] for p in PLANES for c in (1, 2, 3)),
        key=lambda v: -math.inf if math.isnan(v) else v,
    )
    if not math.isnan(last) and last + RECOVERY_WINDOW[1] <= duration:
        rec = m["isolation_db_recovered"]
        w0, w1 = last + RECOVERY_WINDOW[0], last + RECOVERY_WINDOW[1]
        bound = isolation_bound(d, w0, w1)
        if not rec >= bound:
            return f"isolation {rec:.1f} dB 1 s after the last isolation at {last:.4f} s"
    return ""


def classify(m: dict[str, float], violation: str | None, ex: Example, plane: str,
             duration: float) -> Verdict:  # fmt: skip
    """``(verdict, why)`` of one run of a cell of ``plane`` (see the module docstring)."""
    if violation:
        return "silent", f"invariant: {violation}"
    why = _not_operative(m, ex, duration)
    if not why:
        return "operative", ""
    said = any(m[f"{p}.status"] == failed_code(p) for p in PLANES) or bool(_fail_passive(m, ex))
    if plane == "channel":  # two whole channels: each plane by its own rule
        wrong = "".join(explicit_failure(m, ex, p, others=()) for p in PLANES)
    else:
        wrong = explicit_failure(m, ex, plane)
    if said and not wrong:
        return "explicit", why
    return "silent", wrong or why


@dataclass
class CellResult:
    """What the runs of one cell showed."""

    cell: Cell
    claimed: bool
    runs: int = 0
    operative: int = 0
    explicit: int = 0
    silent: int = 0
    first_failure: tuple[Example, str] | None = None
    first_silent: tuple[Example, str] | None = None

    def interval(self) -> tuple[float, float]:
        """The exact two-sided 95 % interval of P(operative)."""
        return clopper_pearson(self.operative, self.runs)

    @property
    def state(self) -> str:
        """``silent`` (a silent run), ``unclaimed`` (otherwise, for a cell not claimed), and for
        a claimed cell ``shown`` (P(operative) >= :data:`MIN_P_OPERATIVE` at the lower end of
        its interval), ``refuted`` (below it at the upper end) or ``open`` (not enough runs to
        say: 8 of 8 reads [0.631, 1])."""
        if self.silent:
            return "silent"
        if not self.claimed:
            return "unclaimed"
        lo, hi = self.interval()
        if lo >= MIN_P_OPERATIVE:
            return "shown"
        return "refuted" if hi < MIN_P_OPERATIVE else "open"

    @property
    def held(self) -> bool:
        """No silent run and, claimed, shown (see :attr:`state`)."""
        return self.state in ("shown", "unclaimed")

    def add(self, verdict: str, why: str, ex: Example) -> None:
        self.runs += 1
        if verdict == "operative":
            self.operative += 1
            return
        if verdict == "silent":
            self.silent += 1
            if self.first_silent is None:
                self.first_silent = (ex, why)
        else:
            self.explicit += 1
        if self.first_failure is None:
            self.first_failure = (ex, why)

    def as_dict(self) -> dict[str, Any]:
        lo, hi = self.interval()
        d: dict[str, Any] = {
            "first": self.cell.first,
            "second": self.cell.second,
            "gap": GAPS[self.cell.gap].name,
            "claimed": self.claimed,
            "runs": self.runs,
            "operative": self.operative,
            "explicit": self.explicit,
            "silent": self.silent,
            "p_operative_95": [lo, hi],
            "held": self.held,
            "state": self.state,
        }
        for key, val in (("first_failure", self.first_failure),
                         ("first_silent", self.first_silent)):  # fmt: skip
            if val is not None:
                ex, why = val
                d[key] = {
                    "text": str(ex),
                    "failure": why,
                    "faults": [f.as_dict() for f in ex.faults],
                    "disturbance": ex.disturbance.as_list(),
                    "entropy": ex.entropy,
                }
        return d


@dataclass
class MatrixResult:
    """What the measurement of one matrix claim found."""

    claim: MatrixClaim
    per_cell: int
    cells: list[CellResult] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def tried(self) -> int:
        return sum(c.runs for c in self.cells)

    @property
    def held(self) -> bool:
        return self.verdict == "held"

    @property
    def verdict(self) -> str:
        """``FAILED`` (a silent run, or a claimed cell refuted), ``held`` (every claimed cell
        shown) or ``open`` (some claimed cell needs more runs to say)."""
        states = {c.state for c in self.cells}
        if states & {"silent", "refuted"}:
            return "FAILED"
        return "open" if "open" in states else "held"

    def min_claimed_lower(self) -> float:
        """The smallest lower bound of P(operative) over the claimed cells (NaN if none)."""
        los = [c.interval()[0] for c in self.cells if c.claimed]
        return min(los) if los else math.nan

    def as_dict(self) -> dict[str, Any]:
        return {
            "claim": self.claim.name,
            "statement": self.claim.statement,
            "verdict": self.verdict,
            "plane": self.claim.plane,
            "runs_per_cell": self.per_cell,
            "examples": self.tried,
            "silent": sum(c.silent for c in self.cells),
            "claimed_cells": sum(c.claimed for c in self.cells),
            **{
                f"claimed_cells_{st}": sum(c.state == st for c in self.cells if c.claimed)
                for st in ("shown", "open", "refuted")
            },
            "min_claimed_p_operative_lower": self.min_claimed_lower(),
            "seconds": round(self.seconds, 2),
            "cells": [c.as_dict() for c in self.cells],
        }


def _statement(plane: str) -> str:
    what = "two whole channels" if plane == "channel" else f"two {plane} faults"
    return (
        f"{what} in two channels, every ordered pair of kinds, the same sample, 0-50 ms or "
        "50-500 ms apart: operative (no healthy unit isolated, no plane FAILED, never "
        f"fail-passive, {MIN_ISOLATION_DB:g} dB at the end and 1 s after the last isolation) "
        f"with P >= {MIN_P_OPERATIVE} (95 % lower bound) where both kinds are declared "
        "locatable, and never silent anywhere"
    )


MATRIX_CLAIMS: tuple[MatrixClaim, ...] = tuple(
    MatrixClaim(f"two-fail-operative-{p}", p, _statement(p)) for p in (*PLANES, "channel")
)
"""The four matrix claims, in the order of the table."""


def matrix_claim_names() -> tuple[str, ...]:
    """The names of every claim in :data:`MATRIX_CLAIMS`."""
    return tuple(c.name for c in MATRIX_CLAIMS)


def get_matrix_claim(name: str) -> MatrixClaim:
    """The matrix claim named ``name`` (a :class:`~triplex.errors.ConfigError` if none)."""
    for c in MATRIX_CLAIMS:
        if c.name == name:
            return c
    raise ConfigError(f"claim: expected one of {', '.join(matrix_claim_names())}, got {name!r}")


def draw_matrix(claim: MatrixClaim, per_cell: int, seed: int) -> list[list[Example]]:
    """``per_cell`` examples of every cell (``out[i][j]``: example ``i`` of cell ``j``), from
    ``SeedSequence(seed, spawn_key=(100 + claim index,))``: its first child draws the
    disturbances (one per example index: example ``i`` of every cell flies the same one),
    child ``1 + j`` the faults of cell ``j``."""
    root = np.random.SeedSequence(seed, spawn_key=(100 + MATRIX_CLAIMS.index(claim),))
    kids = root.spawn(1 + len(claim.cells()))
    drng = np.random.default_rng(kids[0])
    dists = [draw_disturbance(drng) for _ in range(per_cell)]
    rngs = [np.random.default_rng(k) for k in kids[1:]]
    return [
        [draw_cell_example(rng, claim.plane, cell, dists[i])
         for cell, rng in zip(claim.cells(), rngs, strict=True)]
        for i in range(per_cell)
    ]  # fmt: skip


def _run_batch(
    batch: list[Example], system: SystemConfig, duration: float
) -> list[tuple[dict[str, float], str | None]]:
    """One batch's runs (a pool worker's task)."""
    return run_examples(batch, system, duration)


def search_matrix(
    claim: MatrixClaim,
    per_cell: int,
    seed: int = 0,
    *,
    system: SystemConfig | None = None,
    duration: float = 3.0,
    progress: Callable[[int], None] | None = None,
    pool: cf.Executor | None = None,
) -> MatrixResult:
    """Measure every cell of ``claim`` over ``per_cell`` examples (see the module docstring);
    one batch per disturbance (:data:`GROUP` examples of every cell), run in ``pool`` when one
    is given (the same results: a run's bits do not depend on where it runs)."""
    system = reference_system() if system is None else system
    t0 = time.perf_counter()
    cells = claim.cells()
    res = MatrixResult(claim, per_cell, [CellResult(c, claim.claimed(c)) for c in cells])
    rows = draw_matrix(claim, per_cell, seed)
    batches = [
        [ex for row in rows[lo : lo + GROUP] for ex in row] for lo in range(0, per_cell, GROUP)
    ]
    if pool is None:
        done: Iterable[list[tuple[dict[str, float], str | None]]] = (
            _run_batch(b, system, duration) for b in batches
        )
    else:
        done = pool.map(_run_batch, batches, [system] * len(batches), [duration] * len(batches))
    for batch, runs in zip(batches, done, strict=True):
        for i, (ex, (m, v)) in enumerate(zip(batch, runs, strict=True)):
            res.cells[i % len(cells)].add(*classify(m, v, ex, claim.plane, duration), ex)
        if progress is not None:
            progress(len(batch))
    res.seconds = time.perf_counter() - t0
    return res


_MARKS = {"silent": "!", "refuted": "*", "open": "?", "unclaimed": "-", "shown": ""}


def format_matrix(res: MatrixResult) -> str:
    """The matrix as text: a row per first kind, a column per second kind, each cell the runs
    operative per gap class (same sample / 0-50 ms / 50-500 ms) out of ``per_cell``; ``!``
    marks a silent run, ``*`` a claimed cell refuted, ``?`` one still open, ``-`` an unclaimed
    cell (see :attr:`CellResult.state`)."""
    kinds = res.claim.kinds
    by = {(c.cell.first, c.cell.second, c.cell.gap): c for c in res.cells}
    w = max(12, 4 * len(GAPS) + 2)
    head = "first \\ second"
    lines = [f"{head:16s}" + "".join(f"{k[:w]:>{w}s}" for k in kinds)]
    for a in kinds:
        row = f"{a:16s}"
        for b in kinds:
            parts = []
            for g in range(len(GAPS)):
                c = by[(a, b, g)]
                mark = _MARKS[c.state]
                parts.append(f"{c.operative}{mark}")
            row += f"{'/'.join(parts):>{w}s}"
        lines.append(row)
    return "\n".join(lines)


def summary_line(res: MatrixResult) -> str:
    """One line: the verdict, claimed cells shown / open / refuted, the smallest lower bound,
    silent runs, time."""
    claimed = [c for c in res.cells if c.claimed]
    n = {s: sum(c.state == s for c in claimed) for s in ("shown", "open", "refuted")}
    silent = sum(c.silent for c in res.cells)
    lo = res.min_claimed_lower()
    low = "no claimed cell" if math.isnan(lo) else f"P(operative) >= {lo:.3f} (95 % lower)"
    return (
        f"{res.claim.name}: {res.verdict}; of {len(claimed)} claimed cells {n['shown']} shown, "
        f"{n['open']} open, {n['refuted']} refuted, {low}; {silent} silent of {res.tried} "
        f"runs ({res.per_cell} per cell, {res.seconds:.0f} s)"
    )
