"""Random draws over the claims' space (:mod:`triplex.claims.space`) with a numpy generator:
what the batched search tries. :mod:`triplex.testing.strategies` draws the same space with
hypothesis."""

from __future__ import annotations

import math

import numpy as np

from triplex.claims.space import (
    DISTURBANCES,
    ONSETS,
    SIZES,
    DisturbanceCase,
    FaultCase,
    Range,
)

__all__ = ["draw_disturbance", "draw_fault", "draw_value", "kinds_of"]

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
