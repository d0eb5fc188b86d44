"""Hypothesis strategies over the claims' space (:mod:`triplex.claims.space`): faults, fault
pairs and disturbances, for users' own property-based tests.

>>> from hypothesis import given
>>> import triplex.testing.strategies as tst
>>> @given(tst.fault_cases(plane="sensor"))
... def test_sensor_faults(f):
...     assert f.plane == "sensor"

Each strategy draws what the batched search (:mod:`triplex.claims.draw`) draws, from the same
ranges, and shrinks the way hypothesis does: toward the first kind of a plane, the low end of
a range, channel 1, a permanent fault and the earliest onset.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from hypothesis import strategies as st

from faults import PLANES
from triplex.claims.draw import PERMANENT, kinds_of
from triplex.claims.space import (
    BURSTS,
    BYZANTINE,
    CONFIRMATION,
    DISTURBANCES,
    ONSETS,
    SIZES,
    DisturbanceCase,
    Example,
    FaultCase,
    Range,
)

__all__ = [
    "asymmetric_cases",
    "burst_cases",
    "disturbances",
    "examples",
    "fault_cases",
    "fault_pairs",
    "faults",
    "onsets",
    "values",
]

_DT = 5e-4


def values(r: Range) -> st.SearchStrategy[float]:
    """One value of ``r`` (log-uniform ranges are drawn as their exponent)."""
    if r.integer:
        base: st.SearchStrategy[float] = st.integers(int(r.lo), int(r.hi)).map(float)
    elif r.log:
        base = st.floats(math.log(r.lo), math.log(r.hi)).map(math.exp)
    else:
        base = st.floats(r.lo, r.hi)
    if r.signed:
        return st.tuples(base, st.sampled_from((1.0, -1.0))).map(lambda p: p[0] * p[1])
    return base


def onsets(lo: float = ONSETS[0], hi: float = ONSETS[1]) -> st.SearchStrategy[float]:
    """An onset (s) on the controller's 0.5 ms grid in ``[lo, hi]``."""
    return st.integers(math.ceil(lo / _DT), math.floor(hi / _DT)).map(lambda k: round(k * _DT, 4))


@st.composite
def fault_cases(
    draw: st.DrawFn,
    plane: str | None = None,
    channel: int | None = None,
    kinds: Sequence[str] | None = None,
    at: st.SearchStrategy[float] | None = None,
    transient: bool = True,
) -> FaultCase:
    """A :class:`~triplex.claims.space.FaultCase`: of ``plane`` (any of the three planes and
    ``channel`` by default), in ``channel`` (1-3), of one of ``kinds``, at an onset from ``at``,
    permanent or (``transient``) ending 1 ms to 0.5 s later."""
    p = draw(st.sampled_from((*PLANES, "channel"))) if plane is None else plane
    ks = tuple(kinds) if kinds is not None else kinds_of(p)
    kind = draw(st.sampled_from(ks))
    c = draw(st.integers(1, 3)) if channel is None else channel
    t = draw(onsets() if at is None else at)
    params = tuple((name, draw(values(r))) for name, r in SIZES[(p, kind)].items())
    until = None
    if transient and kind not in PERMANENT and draw(st.booleans()):
        until = round(t + draw(st.floats(math.log(1e-3), math.log(0.5)).map(math.exp)), 6)
    return FaultCase(p, c, kind, at=t, until=until, params=params)


def faults(plane: str | None = None, **kw: object) -> st.SearchStrategy[object]:
    """A :class:`faults.Fault` (:func:`fault_cases` turned into a fault)."""
    return fault_cases(plane, **kw).map(lambda f: f.fault())  # type: ignore[arg-type]


@st.composite
def burst_cases(draw: st.DrawFn, plane: str | None = None, channel: int | None = None) -> FaultCase:
    """A fault that comes back in bursts (claims ``intermittent-*``,
    :data:`~triplex.claims.space.BURSTS`): of ``plane`` (any by default), a kind that can end,
    2-50 bursts 5 ms to 0.5 s apart, each one sample up to the plane's confirmation time
    (:data:`~triplex.claims.space.CONFIRMATION`) long, on the 0.5 ms grid."""
    p = draw(st.sampled_from((*PLANES, "channel"))) if plane is None else plane
    kind = draw(st.sampled_from(tuple(k for k in kinds_of(p) if k not in PERMANENT)))
    c = draw(st.integers(1, 3)) if channel is None else channel
    t = draw(onsets())
    params = tuple((name, draw(values(r))) for name, r in SIZES[(p, kind)].items())
    n = draw(st.integers(int(BURSTS["count"].lo), int(BURSTS["count"].hi)))
    every_k = draw(st.integers(round(BURSTS["every"].lo / _DT), round(BURSTS["every"].hi / _DT)))
    width_k = draw(st.integers(1, max(1, min(round(CONFIRMATION[p] / _DT), every_k - 1))))
    every, width = round(every_k * _DT, 6), round(width_k * _DT, 6)
    until = round(t + (n - 1) * every + width, 6)
    return FaultCase(p, c, kind, at=t, until=until, params=params, every=every, width=width)


@st.composite
def asymmetric_cases(draw: st.DrawFn, channel: int | None = None) -> FaultCase:
    """A Byzantine sensor interface (claim ``byzantine-sensor``): sensor ``channel``'s word
    offset by 1-1000 LSB (:data:`~triplex.claims.space.BYZANTINE`) to one or two receivers."""
    c = draw(st.integers(1, 3)) if channel is None else channel
    receivers = draw(st.sets(st.integers(1, 3), min_size=1, max_size=2))
    params = tuple(
        (f"to{j}", draw(values(BYZANTINE)) if j in receivers else 0.0) for j in (1, 2, 3)
    )
    return FaultCase("sensor", c, "asymmetric", at=draw(onsets()), params=params)


@st.composite
def fault_pairs(
    draw: st.DrawFn, plane: str | None = None, max_gap: float = 0.5
) -> tuple[FaultCase, FaultCase]:
    """Two faults of one plane in two channels, the second 0 to ``max_gap`` s after the first
    (the same sample included)."""
    p = draw(st.sampled_from(PLANES)) if plane is None else plane
    c1, c2 = draw(st.permutations((1, 2, 3)))[:2]
    first = draw(fault_cases(p, c1))
    gap = draw(st.integers(0, round(max_gap / _DT))) * _DT
    second = draw(fault_cases(p, c2, at=st.just(round(first.at + gap, 4))))
    return first, second


@st.composite
def disturbances(draw: st.DrawFn, manoeuvre: bool = True) -> DisturbanceCase:
    """A disturbance users fly: 200-2000 N at a rotor speed within +-0.5 %, maybe a second
    harmonic, maybe (``manoeuvre``) a manoeuvre of up to 3 g starting at any time."""
    d = DISTURBANCES
    amp = draw(values(d["amplitude"]))
    second = amp * draw(values(d["second"])) if draw(st.booleans()) else 0.0
    g = draw(values(d["g"])) if manoeuvre and draw(st.booleans()) else 0.0
    return DisturbanceCase(
        amplitude=amp,
        speed=draw(values(d["speed"])),
        phase=draw(values(d["phase"])),
        second=second,
        g=g,
        ramp=draw(values(d["ramp"])) if g else 1.0,
        start=draw(values(d["start"])) if g else 0.0,
    )


@st.composite
def examples(draw: st.DrawFn, n_faults: int = 1, plane: str | None = None) -> Example:
    """An :class:`~triplex.claims.space.Example`: ``n_faults`` faults (0, 1, or 2 in one plane),
    a disturbance and a noise entropy."""
    if n_faults == 0:
        fs: tuple[FaultCase, ...] = ()
    elif n_faults == 1:
        fs = (draw(fault_cases(plane)),)
    elif n_faults == 2:
        fs = draw(fault_pairs(plane))
    else:
        raise ValueError(f"n_faults: expected 0, 1 or 2, got {n_faults}")
    return Example(fs, draw(disturbances()), draw(st.integers(0, 2**62)))
