"""Search the claims for counterexamples: many examples simulated in one batch, every failure
shrunk to the simplest example that still fails.

:func:`run_examples` runs a list of :class:`~triplex.claims.space.Example` in one batch, each
run in its own disturbance (a fault that is not in a run has its onset at infinity there, so
each run gets exactly what it would alone; a run's bits do not depend on its batch,
``tests/test_claims.py``), checking the per-step invariants (:mod:`triplex.claims.invariants`)
of every run.

:func:`search` draws ``examples`` examples of a claim, each with its own disturbance, from
``SeedSequence(seed, spawn_key=(claim index,))`` and runs them ``group`` per batch;
:func:`shrink` takes a failing example and, round by round, simulates every one-step
simplification of it in one batch and keeps the simplest that still fails (the way hypothesis
shrinks, but batched): no fault that is not needed, the nominal disturbance, a permanent
fault, round onsets and sizes, channel 1 first, the simplest kind, fewer and rounder bursts.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from faults import KINDS, REFERENCE_SIZES, Fault
from triplex.campaign.summary import clopper_pearson
from triplex.claims.claims import CLAIMS, Claim
from triplex.claims.draw import PERMANENT, draw_disturbance, kinds_of
from triplex.claims.invariants import InvariantRecorder
from triplex.claims.space import (
    BYZANTINE,
    DURATION,
    NOMINAL,
    SIZES,
    Example,
    FaultCase,
)
from triplex.system.config import SystemConfig, reference_system
from triplex.system.simulation import Simulation

__all__ = ["ClaimResult", "Outcome", "check_example", "run_examples", "search", "shrink"]


@dataclass(frozen=True)
class Outcome:
    """One example's run: its metrics and why the claim failed there ("" if it held)."""

    example: Example
    metrics: dict[str, float]
    failure: str


def _slots(examples: Sequence[Example]) -> tuple[list[tuple[str, int, str, int]], list[list[int]]]:
    """The fault slots of a batch ((plane, channel, kind, repeat)) and each example's slots."""
    slots: list[tuple[str, int, str, int]] = []
    index: dict[tuple[str, int, str, int], int] = {}
    own: list[list[int]] = []
    for ex in examples:
        seen: dict[str, int] = {}
        mine = []
        for f in ex.faults:
            label = f.label + ("~" if f.every is not None else "")  # bursts: slots of their own
            n = seen.get(label, 0)
            seen[label] = n + 1
            key = (f.plane, f.channel, f.kind + ("~" if f.every is not None else ""), n)
            if key not in index:
                index[key] = len(slots)
                slots.append(key)
            mine.append(index[key])
        own.append(mine)
    return slots, own


def _batch_faults(examples: Sequence[Example]) -> list[Fault]:
    """One :class:`faults.Fault` per slot, with per-run arrays (onset inf where absent)."""
    slots, own = _slots(examples)
    b = len(examples)
    out = []
    for s, (plane, channel, slot_kind, _) in enumerate(slots):
        kind = slot_kind.rstrip("~")
        users = [(i, ex.faults[own[i].index(s)]) for i, ex in enumerate(examples) if s in own[i]]
        first = users[0][1]
        at = np.full(b, np.inf)
        until = np.full(b, np.inf)
        params = {k: np.full(b, v) for k, v in first.params}
        bursts = None
        if first.every is not None:
            bursts = {"every": np.full(b, first.every), "width": np.full(b, first.width)}
        for i, f in users:
            at[i] = f.at
            until[i] = np.inf if f.until is None else f.until
            for k, v in f.params:
                params[k][i] = v
            if bursts is not None:
                bursts["every"][i], bursts["width"][i] = f.every, f.width
        any_until = bool(np.isfinite(until).any())
        end = until if any_until else None
        out.append(Fault(plane, channel, kind, at=at, until=end, **(bursts or {}), **params))
    return out


def run_examples(
    examples: Sequence[Example],
    system: SystemConfig | None = None,
    duration: float = DURATION,
) -> list[tuple[dict[str, float], str | None]]:
    """Simulate ``examples`` in one batch, each in its own disturbance: each one's metrics and
    its first invariant violation (None if none)."""
    system = reference_system() if system is None else system
    if not examples:
        return []
    inv = InvariantRecorder(len(examples), system.loop.controller.dt)
    with Simulation(
        system,
        _batch_faults(examples),
        duration,
        [ex.seed() for ex in examples],
        recorders=[inv],
        disturbances=[ex.disturbance.disturbance() for ex in examples],
    ) as sim:
        sim.run()
        res = sim.result()
    return [
        ({k: float(v[j]) for k, v in res.metrics.items()}, inv.violation(j))
        for j in range(len(examples))
    ]


def check_example(claim: Claim, metrics: dict[str, float], violation: str | None,
                  example: Example) -> str:  # fmt: skip
    """Why ``claim`` failed in this run ("" if it held): an invariant first, then the claim."""
    if violation:
        return violation
    return claim.check(metrics, example)


def _outcomes(claim: Claim, examples: Sequence[Example], system: SystemConfig) -> list[Outcome]:
    runs = run_examples(examples, system)
    return [
        Outcome(ex, m, check_example(claim, m, v, ex))
        for ex, (m, v) in zip(examples, runs, strict=True)
    ]


# -- shrinking ------------------------------------------------------------------------------


def _sig(v: float) -> int:
    """Significant digits of ``v`` (0 for 0)."""
    if v == 0 or not math.isfinite(v):
        return 0
    for d in range(1, 17):
        if float(f"{v:.{d}g}") == v:
            return d
    return 17


def cost(ex: Example) -> tuple[float, ...]:
    """How complex an example is (lexicographic): faults, disturbance, then kinds, channels,
    ends and digits."""
    d = ex.disturbance
    dcost = sum(
        getattr(d, k) != getattr(NOMINAL, k)
        for k in ("amplitude", "speed", "phase", "second", "g", "ramp", "start")
    )
    fcost = 0.0
    digits = 0
    for f in ex.faults:
        fcost += list(KINDS[f.plane]).index(f.kind) + f.channel + (f.until is not None)
        digits += _sig(f.at) + sum(_sig(v) for _, v in f.params)
        digits += 0 if f.until is None else _sig(f.until)
    return (len(ex.faults), dcost, fcost, digits)


def _rounded(v: float) -> Iterator[float]:
    """Simpler values near ``v``: 1 and 2 significant digits, the powers of ten around it."""
    if v == 0 or not math.isfinite(v):
        return
    for d in (1, 2):
        yield float(f"{v:.{d}g}")
    e = math.floor(math.log10(abs(v)))
    for p in (e, e + 1):
        yield math.copysign(10.0**p, v)


def _fault_variants(f: FaultCase, fixed_kind: bool) -> Iterator[FaultCase]:
    if f.until is not None:
        yield replace(f, until=None)
    for k, v in f.params:
        spec = KINDS[f.plane][f.kind][k]
        # candidates stay in the range the search draws
        rng = BYZANTINE if f.kind == "asymmetric" else SIZES[(f.plane, f.kind)][k]
        for r in _rounded(v):
            if spec.integer:
                r = float(round(r))
            lo = -math.inf if spec.lo is None else spec.lo
            hi = math.inf if spec.hi is None else spec.hi
            inside = rng.lo <= (abs(r) if rng.signed else r) <= rng.hi
            if r != v and inside and lo <= r <= hi and not (spec.nonzero and r == 0):
                yield replace(f, params=tuple((n, r if n == k else x) for n, x in f.params))
    if not fixed_kind:
        kinds = kinds_of(f.plane)
        for kind in kinds[: kinds.index(f.kind)]:
            ref = REFERENCE_SIZES.get((f.plane, kind), {})
            until = None if kind in PERMANENT else f.until
            params = tuple((k, float(v)) for k, v in ref.items())
            if kind in PERMANENT:  # a process stays down: no end, no bursts
                yield replace(f, kind=kind, params=params, until=None, every=None, width=None)
            else:
                yield replace(f, kind=kind, params=params, until=until)
    yield from _burst_variants(f)


def _burst_variants(f: FaultCase) -> Iterator[FaultCase]:
    """Simpler bursts: fewer of them (two, or half as many), a rounder period, one sample
    wide."""
    if f.every is None or f.width is None:
        return
    n = f.bursts
    for m in sorted({2, n // 2} if n > 2 else set()):
        if 2 <= m < n:
            yield replace(f, until=round(f.at + (m - 1) * f.every + f.width, 6))
    for e in _rounded(f.every):
        if e != f.every and f.width < e <= 0.5:
            yield replace(f, every=e)
    if f.width != 5e-4:
        yield replace(f, width=5e-4)


def _snap(t: float, step: float) -> float:
    return round(round(t / step) * step, 6)


def candidates(claim: Claim, ex: Example) -> Iterator[Example]:
    """Every one-step simplification of ``ex`` within ``claim``'s domain."""
    if claim.vary_disturbance and ex.disturbance != NOMINAL:
        d = ex.disturbance
        yield replace(ex, disturbance=NOMINAL)
        for change in (
            {"g": 0.0, "ramp": 1.0, "start": 0.0},
            {"second": 0.0},
            {"speed": 1.0},
            {"phase": 0.0},
            {"amplitude": 1000.0},
        ):
            nd = replace(d, **change)
            if nd != d:
                yield replace(ex, disturbance=nd)
    fs = ex.faults
    if len(fs) > claim.min_faults:
        for j in range(len(fs)):
            yield ex.with_faults(fs[:j] + fs[j + 1 :])
    # onsets: the first onset snapped to coarser grids (every fault moved with it), then each
    # later fault's gap to the first snapped
    if fs:
        t0 = fs[0].at
        for step in (0.5, 0.1, 0.01, 0.001):
            t = max(_snap(t0, step), 0.35)
            if t != t0:
                shift = t - t0
                yield ex.with_faults(tuple(_shifted(f, shift) for f in fs))
        for j in range(1, len(fs)):
            gap = fs[j].at - t0
            for new_gap in (0.0, _snap(gap, 0.01), _snap(gap, 0.001)):
                if new_gap != gap and new_gap >= 0:
                    moved = _shifted(fs[j], t0 + new_gap - fs[j].at)
                    yield ex.with_faults((*fs[:j], moved, *fs[j + 1 :]))
    # channels in order of appearance: 1, then 2, then 3
    order: dict[int, int] = {}
    for f in fs:
        order.setdefault(f.channel, len(order) + 1)
    if any(k != v for k, v in order.items()):
        yield ex.with_faults(tuple(replace(f, channel=order[f.channel]) for f in fs))
    for j, f in enumerate(fs):
        for v in _fault_variants(f, claim.fixed_kinds or (claim.tied and j > 0)):
            new: tuple[FaultCase, ...] = (*fs[:j], v, *fs[j + 1 :])
            if claim.tied:  # the identical faults move together
                new = tuple(replace(h, kind=v.kind, params=v.params, until=v.until) for h in new)
            yield ex.with_faults(new)


def _shifted(f: FaultCase, dt: float) -> FaultCase:
    until = None if f.until is None else round(f.until + dt, 6)
    return replace(f, at=round(f.at + dt, 6), until=until)


def shrink(
    claim: Claim,
    failing: Outcome,
    system: SystemConfig | None = None,
    max_rounds: int = 20,
    budget_s: float = 300.0,
    runner: Callable[[Claim, Sequence[Example], SystemConfig], list[Outcome]] | None = None,
) -> tuple[Outcome, int]:
    """The simplest failing example found from ``failing`` (and the examples tried);
    ``runner`` runs a batch of candidates (default: simulate them)."""
    run = _outcomes if runner is None else runner
    system = reference_system() if system is None else system
    best = failing
    tried = 0
    t0 = time.perf_counter()
    for _ in range(max_rounds):
        if time.perf_counter() - t0 > budget_s:
            break
        seen = set()
        cands = []
        for c in candidates(claim, best.example):
            if c not in seen and claim.valid(c.faults) and cost(c) < cost(best.example):
                seen.add(c)
                cands.append(c)
        if not cands:
            break
        tried += len(cands)
        fails = [o for o in run(claim, cands, system) if o.failure]
        if not fails:
            break
        best = min(fails, key=lambda o: cost(o.example))
    return best, tried


# -- the search -----------------------------------------------------------------------------


@dataclass
class ClaimResult:
    """What the search of one claim found."""

    claim: Claim
    tried: int
    failures: int
    first: Outcome | None = None
    shrunk: Outcome | None = None
    shrink_tried: int = 0
    seconds: float = 0.0
    disturbances: int = 0
    examples: list[Outcome] = field(default_factory=list)

    @property
    def held(self) -> bool:
        return self.failures == 0

    @property
    def verdict(self) -> str:
        if self.held:
            return "held"
        return "limit" if self.claim.limit else "FAILED"

    def failure_rate(self) -> tuple[float, float]:
        """The exact two-sided 95 % interval of P(failure) per example."""
        return clopper_pearson(self.failures, self.tried)

    def as_dict(self) -> dict[str, Any]:
        lo, hi = self.failure_rate()
        d: dict[str, Any] = {
            "claim": self.claim.name,
            "statement": self.claim.statement,
            "verdict": self.verdict,
            "examples": self.tried,
            "disturbances": self.disturbances,
            "failures": self.failures,
            "failure_rate_95": [lo, hi],
            "seconds": round(self.seconds, 2),
        }
        if self.claim.limit:
            d["limit"] = self.claim.limit
        if self.shrunk is not None:
            d["counterexample"] = _example_dict(self.shrunk)
            d["shrink_examples"] = self.shrink_tried
        if self.first is not None:
            d["first_failure"] = _example_dict(self.first)
        return d


def _example_dict(o: Outcome) -> dict[str, Any]:
    ex = o.example
    return {
        "text": str(ex),
        "failure": o.failure,
        "faults": [f.as_dict() for f in ex.faults],
        "disturbance": ex.disturbance.as_list(),
        "entropy": ex.entropy,
    }


def draw_examples(claim: Claim, n: int, seed: int, group: int) -> list[Example]:
    """``n`` examples of ``claim``: each its own disturbance, faults and noise entropy, all
    from ``SeedSequence(seed, spawn_key=(claim index,))`` (``group``: examples per batch, which
    does not change them)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(CLAIMS.index(claim),)))
    out: list[Example] = []
    dist = NOMINAL
    for _ in range(n):
        if claim.vary_disturbance:
            dist = draw_disturbance(rng)
        faults = claim.draw(rng)
        out.append(Example(faults, dist, int(rng.integers(0, 2**62))))
    return out


def search(
    claim: Claim,
    examples: int,
    seed: int = 0,
    *,
    group: int = 32,
    system: SystemConfig | None = None,
    shrink_budget_s: float = 300.0,
    shrink_rounds: int = 20,
    progress: Callable[[int], None] | None = None,
) -> ClaimResult:
    """Search ``claim`` over ``examples`` examples (see the module docstring); the first
    failure is shrunk for at most ``shrink_rounds`` rounds (0: kept as found) and
    ``shrink_budget_s`` seconds."""
    system = reference_system() if system is None else system
    t0 = time.perf_counter()
    exs = draw_examples(claim, examples, seed, group)
    outcomes: list[Outcome] = []
    for lo in range(0, len(exs), group):
        outcomes += _outcomes(claim, exs[lo : lo + group], system)
        if progress is not None:
            progress(min(group, len(exs) - lo))
    fails = [o for o in outcomes if o.failure]
    res = ClaimResult(
        claim,
        tried=len(outcomes),
        failures=len(fails),
        disturbances=len({ex.disturbance for ex in exs}),
        examples=outcomes,
    )
    if fails:
        res.first = fails[0]
        res.shrunk, res.shrink_tried = shrink(
            claim, fails[0], system, max_rounds=shrink_rounds, budget_s=shrink_budget_s
        )
    res.seconds = time.perf_counter() - t0
    return res
