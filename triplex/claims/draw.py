"""Random draws over the claims' space (:mod:`triplex.claims.space`) with a numpy generator:
what the batched search tries. :mod:`triplex.testing.strategies` draws the same space with
hypothesis."""

from __future__ import annotations

import math

import numpy as np

from triplex.claims.space import (
    BURSTS,
    BYZANTINE,
    CONFIRMATION,
    DISTURBANCES,
    ONSETS,
    SIZES,
    DisturbanceCase,
    FaultCase,
    Range,
)

__all__ = [
    "draw_asymmetric",
    "draw_bursts",
    "draw_disturbance",
    "draw_fault",
    "draw_value",
    "kinds_of",
]

PERMANENT = ("kill", "hang")
"""Kinds that cannot end (a killed or hung process stays down)."""

TRANSIENT = 0.2
"""Share of drawn faults that end (``until``), after 1 ms to 0.5 s."""


def kinds_of(plane: str) -> tuple[str, ...]:
    """The kinds the search draws in ``plane``."""
    return tuple(k for (p, k) in SIZES if p == plane)


def draw_value(rng: np.random.Generator, r: Range) -> float:
    """One value of ``r``."""
    if r.log:
        v = math.exp(rng.uniform(math.log(r.lo), math.log(r.hi)))
    else:
        v = float(rng.uniform(r.lo, r.hi))
    if r.integer:
        v = float(min(max(round(v), r.lo), r.hi))
    if r.signed and rng.random() < 0.5:
        v = -v
    return float(v)


def draw_fault(
    rng: np.random.Generator,
    plane: str,
    channel: int,
    at: float,
    kind: str | None = None,
    transient: float = TRANSIENT,
) -> FaultCase:
    """A fault of ``plane`` in ``channel`` at ``at``: a random kind (or ``kind``), parameters
    from :data:`~triplex.claims.space.SIZES`, and an end with probability ``transient``."""
    kinds = kinds_of(plane)
    k = kinds[int(rng.integers(len(kinds)))] if kind is None else kind
    params = tuple((name, draw_value(rng, r)) for name, r in SIZES[(plane, k)].items())
    until = None
    if rng.random() < transient and k not in PERMANENT:
        until = at + math.exp(rng.uniform(math.log(1e-3), math.log(0.5)))
    return FaultCase(plane, channel, k, at=at, until=until, params=params)


def draw_onset(rng: np.random.Generator) -> float:
    """A first fault's onset, on the controller's 0.5 ms grid."""
    return round(round(float(rng.uniform(*ONSETS)) / 5e-4) * 5e-4, 4)


def draw_gap(rng: np.random.Generator) -> float:
    """The time (s) from a first fault to a second: 0 (the same sample) a quarter of the time,
    0 to 50 ms half of it, 50 ms to 0.5 s the rest; on the 0.5 ms grid."""
    u = rng.random()
    if u < 0.25:
        return 0.0
    g = rng.uniform(0.0, 0.05) if u < 0.75 else rng.uniform(0.05, 0.5)
    return round(round(float(g) / 5e-4) * 5e-4, 4)


def draw_disturbance(rng: np.random.Generator) -> DisturbanceCase:
    """A disturbance users fly (:data:`~triplex.claims.space.DISTURBANCES`): a second harmonic
    half the time, a manoeuvre half the time."""
    d = DISTURBANCES
    amp = draw_value(rng, d["amplitude"])
    second = amp * draw_value(rng, d["second"]) if rng.random() < 0.5 else 0.0
    g = draw_value(rng, d["g"]) if rng.random() < 0.5 else 0.0
    return DisturbanceCase(
        amplitude=amp,
        speed=draw_value(rng, d["speed"]),
        phase=draw_value(rng, d["phase"]),
        second=second,
        g=g,
        ramp=draw_value(rng, d["ramp"]) if g else 1.0,
        start=draw_value(rng, d["start"]) if g else 0.0,
    )


DT = 5e-4
"""The controller's period: burst times are drawn on its grid."""


def _grid(t: float) -> float:
    return round(round(t / DT) * DT, 6)


def draw_bursts(rng: np.random.Generator, plane: str, channel: int, at: float) -> FaultCase:
    """A fault of ``plane`` that comes back in bursts (:data:`~triplex.claims.space.BURSTS`):
    a kind that can end (not ``kill`` or ``hang``) with its parameters drawn as
    :func:`draw_fault` draws them, 2-50 bursts 5 ms to 0.5 s apart, each one sample up to the
    plane's confirmation time (:data:`~triplex.claims.space.CONFIRMATION`) long."""
    kinds = tuple(k for k in kinds_of(plane) if k not in PERMANENT)
    kind = kinds[int(rng.integers(len(kinds)))]
    params = tuple((name, draw_value(rng, r)) for name, r in SIZES[(plane, kind)].items())
    n = int(draw_value(rng, BURSTS["count"]))
    every = max(_grid(draw_value(rng, BURSTS["every"])), 2 * DT)
    longest = min(CONFIRMATION[plane], every - DT)
    width = max(_grid(math.exp(rng.uniform(math.log(DT), math.log(max(longest, DT))))), DT)
    until = _grid(at + (n - 1) * every + width)
    return FaultCase(plane, channel, kind, at=at, until=until, params=params, every=every,
                     width=width)  # fmt: skip


def draw_asymmetric(rng: np.random.Generator, channel: int, at: float) -> FaultCase:
    """A Byzantine sensor interface: sensor ``channel``'s word offset by
    :data:`~triplex.claims.space.BYZANTINE` LSB to one or two receivers (the others get the
    true word), permanent or, a fifth of the time, ending after 1 ms to 0.5 s."""
    n = 1 + int(rng.random() < 0.5)
    receivers = [int(j) + 1 for j in rng.permutation(3)[:n]]
    params = tuple(
        (f"to{j}", draw_value(rng, BYZANTINE) if j in receivers else 0.0) for j in (1, 2, 3)
    )
    until = None
    if rng.random() < TRANSIENT:
        until = _grid(at + math.exp(rng.uniform(math.log(1e-3), math.log(0.5))))
    return FaultCase("sensor", channel, "asymmetric", at=at, until=until, params=params)
