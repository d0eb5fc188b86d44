"""The claims, as code: what triplex says the system survives, each a named predicate over one
run's metrics (and, through :class:`~triplex.claims.invariants.InvariantRecorder`, over every
step of it) with the random draw of the examples it is searched over.

A :class:`Claim` has a ``name``, a ``statement`` (what a reviewer reads), a ``draw`` (the faults
of one example from a numpy generator; the disturbance is drawn per batch) and a ``check``
(``None`` if the claim held in that run, else why not). ``limit`` is set for a claim that states
what comparison alone cannot do: its search is expected to find counterexamples, which the table
lists as the limit they show, with a replay.

What "handled" means, everywhere below:

- **no healthy channel isolated**: a channel with no fault of that plane (a channel fault
  counts in every plane) is never isolated;
- **active**: no channel goes fail-passive, no plane declares ``FAILED``, and isolation stays at
  least :data:`MIN_ISOLATION_DB` dB at the end and 0.3 s after every onset (the ring-down);
- **detected**: a fault at or above its kind's declared size (:data:`~triplex.claims.space.
  DETECTION`) that lasts its declared delay is detected within it and, if permanent, isolated;
- **explicit**: with two faults in a plane, the plane may run out of what it can vouch for, but
  then it says so: at the end of the run, a healthy channel is isolated only if the faulty
  ones still faulty are too (a transient that has ended leaves its channel good to use), or the
  plane is ``FAILED`` or the system fail-passive; a detectable permanent fault left in use is
  never silent.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from faults import PLANES
from triplex.actuators.servovalve import ServoStatus
from triplex.claims.draw import (
    draw_asymmetric,
    draw_bursts,
    draw_fault,
    draw_gap,
    draw_onset,
)
from triplex.claims.space import DURATION, DisturbanceCase, Example, FaultCase, declared_delay
from triplex.errors import ConfigError
from triplex.processors.voting import VoterStatus
from triplex.sensors.monitor import SensorStatus
from triplex.system.recorders import fault_labels

__all__ = [
    "CLAIMS",
    "MANOEUVRE_DB",
    "MANOEUVRE_SETTLE",
    "MIN_ISOLATION_DB",
    "MIN_RINGDOWN_DB",
    "Claim",
    "claim_names",
    "get_claim",
    "identical_class",
    "isolation_bound",
]

MIN_ISOLATION_DB = 40.0
"""The active isolation (dB at the excitation's frequency) kept at the end of a run (its last
0.5 s, at least 1.1 s after the last onset); passive isolation (both servo commands zero) is
13.6 dB, fault-free about 90 dB."""

MIN_RINGDOWN_DB = 20.0
"""The isolation kept from 0.3 s after each onset to the next (or the end), the ring-down
included: well above passive (13.6 dB). A servo hardover at 260 N rings down for about 1 s
(29.7 dB over that window, 86-94 dB after it)."""

MANOEUVRE_DB = 13.6
"""The bound instead of :data:`MIN_ISOLATION_DB` over a window in which a manoeuvre's load
ramps or has just stopped ramping (:func:`isolation_bound`): the passive mount's isolation at
``omega_b`` (13.599 dB, :func:`triplex.loop.plant.passive_transmissibility`), rounded up to
0.1 dB. While the load ramps the loop is no worse than its fail-passive state. The harmonic
residual during a ramp and just after it is real and the system's own, not a fault's: the
window's fit leaks the ramp's corner and the slow mode it rings (44 dB at 3 g and 1000 N, 22 dB
at 369.9 N and 2.59 g over 0.23 s fault-free; 19.8 dB fault-free within 0.33 s after 2.65 g
over 0.25 s at 227.3 N: ``python benchmarks/manoeuvre_settle.py --disturbances 24``). The
former 20 dB was inside that fault-free spread, so a fault costing 0.1 dB there read as silent
(two channels garbled, 19.9 dB in a 2.59 g ramp at 369.9 N whose fault-free twin had 22.2 dB)."""

MANOEUVRE_SETTLE = 0.43
"""s: how long after a manoeuvre's ramp ends :data:`MANOEUVRE_DB` still applies. The ramp's
end excites the loop's slowest closed-loop mode (the isolator mode, 10.4 Hz, ``sigma`` =
7.17 /s with the design gains: :func:`triplex.loop.closed_loop.closed_loop_poles`); taking its
residual from :data:`MANOEUVRE_DB` to :data:`MIN_ISOLATION_DB` (26.4 dB) needs
``ln(10 ** (26.4 / 20)) / sigma`` = 0.424 s, rounded up to 10 ms. Fault-free, the first window
after the ramp that reaches 40 dB starts 0.07-0.16 s after it in the thorough matrices' runs
below 40 dB (every silent run of issue 18's first thorough run was inside it, its fault-free
twin as low: 39.5 dB at 322.6 N, 33.3 dB at 444.7 N, 27.7 dB at 369.9 N). Over 24 drawn
manoeuvres x 2 seeds (``python benchmarks/manoeuvre_settle.py --disturbances 24``, measured on
the code before every processor adapted on steady windows only; the matrices hold on it), every
window starting 0.32 s or more after the ramp reached 40 dB (the slowest: 227 N, 2.65 g over
0.25 s), the lowest from 0.33 s on 44.6 dB."""

_MARGIN = 0.01  # s: a detection is claimed only if it fits in the run this much before its end

Metrics = Mapping[str, float]


def failed_code(plane: str) -> int:
    """The code of the plane's FAILED status."""
    codes = {"sensor": SensorStatus.FAILED, "controller": VoterStatus.FAILED}
    return int(codes.get(plane, ServoStatus.FAILED))


def _iso(m: Metrics, plane: str, c: int) -> bool:
    return m[f"{plane}.{c}.isolated"] == 1.0


def faulty_units(faults: tuple[FaultCase, ...]) -> set[tuple[str, int]]:
    out = set()
    for f in faults:
        planes = PLANES if f.plane == "channel" else (f.plane,)
        out |= {(p, f.channel) for p in planes}
    return out


def healthy_isolated(m: Metrics, faulty: set[tuple[str, int]], planes: tuple[str, ...]) -> str:
    for p in planes:
        for c in (1, 2, 3):
            if (p, c) not in faulty and _iso(m, p, c):
                return f"healthy {p} {c} isolated at {m[f'{p}.{c}.isolated_at']:.4f} s"
    return ""


def isolation_bound(d: DisturbanceCase, t0: float, t1: float) -> float:
    """The isolation a run must keep over the window ``[t0, t1]`` (s) in disturbance ``d``:
    :data:`MANOEUVRE_DB` where a manoeuvre's load ramps in the window or stopped ramping less
    than :data:`MANOEUVRE_SETTLE` before it starts, else :data:`MIN_ISOLATION_DB`.

    >>> ramp = DisturbanceCase(g=3.0, ramp=0.5, start=1.0)  # ramps 1.0-1.5 s
    >>> isolation_bound(ramp, 1.5 + MANOEUVRE_SETTLE - 0.01, 2.0), isolation_bound(ramp, 2.0, 2.25)
    (13.6, 40.0)
    """
    if d.g != 0 and d.start < t1 and d.start + d.ramp + MANOEUVRE_SETTLE > t0:
        return MANOEUVRE_DB
    return MIN_ISOLATION_DB


def _active(m: Metrics, ex: Example, planes: tuple[str, ...]) -> str:
    faults = ex.faults
    if not math.isnan(m["system.failsafe_at"]):
        return f"system fail-passive at {m['system.failsafe_at']:.4f} s"
    for c in (1, 2, 3):
        at = m[f"channel.{c}.failsafe_at"]
        if not math.isnan(at):
            return f"channel {c} fail-passive at {at:.4f} s"
    for p in planes:
        if m[f"{p}.status"] == failed_code(p):
            return f"{p} plane FAILED at {m[f'{p}.failed_at']:.4f} s"
    db = m["isolation_db"]
    bound = isolation_bound(ex.disturbance, DURATION - 0.5, DURATION)
    if not db >= bound:
        return f"isolation {db:.1f} dB at the end (< {bound:g})"
    for label in fault_labels(faults):
        after = m.get(f"{label}.isolation_db_after", math.nan)
        if not math.isnan(after) and after < MIN_RINGDOWN_DB:
            return f"isolation {after:.1f} dB after {label} (< {MIN_RINGDOWN_DB:g})"
    return ""


def _detected(m: Metrics, ex: Example, require_isolation: bool = True) -> str:
    faults = ex.faults
    for f, label in zip(faults, fault_labels(faults), strict=True):
        d = declared_delay(f, ex.disturbance)
        if d is None or f.at + d > DURATION - _MARGIN:
            continue
        if f.until is not None and f.until - f.at < d:
            continue
        delay = m[f"{label}.detection_delay"]
        if not delay <= d:
            return (
                f"{label} detected after {delay * 1e3:.1f} ms (declared {d * 1e3:.1f} ms)"
                if not math.isnan(delay)
                else f"{label} not detected (declared within {d * 1e3:.1f} ms)"
            )
        if require_isolation and f.until is None and f.plane != "channel":
            if not _iso(m, f.plane, f.channel):
                return f"{label} detected but never isolated"
    return ""


def _handled_alone(m: Metrics, ex: Example) -> str:
    """Each fault handled as if it were alone (one fault per plane)."""
    return (
        healthy_isolated(m, faulty_units(ex.faults), PLANES)
        or _active(m, ex, PLANES)
        or _detected(m, ex)
    )


def explicit_failure(
    m: Metrics, ex: Example, plane: str, others: tuple[str, ...] | None = None
) -> str:
    """Two faults in ``plane``: operative or an explicit status, never the healthy channel
    isolated while a faulty one is in use, never a detectable fault left silent; and no
    healthy channel isolated in the ``others`` planes (default: every other plane; two whole
    channels lost judge each plane by its own rule, ``others=()``)."""
    faults = ex.faults
    faulty = faulty_units(faults)
    if others is None:
        others = tuple(p for p in PLANES if p != plane)
    bad = healthy_isolated(m, faulty, others)
    if bad:
        return bad
    explicit = m[f"{plane}.status"] == failed_code(plane) or not math.isnan(m["system.failsafe_at"])
    # faulty at the end: a channel whose transient fault has ended reads right again, and
    # using it then is right (the per-step rule of triplex.testing.machine covers the while)
    lasting = faulty_units(tuple(f for f in faults if f.until is None or f.until >= DURATION))
    in_use = [c for (p, c) in sorted(lasting) if p == plane and not _iso(m, p, c)]
    for c in (1, 2, 3):
        if (plane, c) not in faulty and _iso(m, plane, c) and in_use and not explicit:
            return (
                f"healthy {plane} {c} isolated at {m[f'{plane}.{c}.isolated_at']:.4f} s while "
                f"faulty {plane} {in_use[0]} stays in use, status {m[f'{plane}.status']:g}"
            )
    if not explicit:
        for f, label in zip(faults, fault_labels(faults), strict=True):
            d = declared_delay(f, ex.disturbance)
            if d is None or f.until is not None or f.at + d > DURATION - _MARGIN:
                continue
            if f.plane == plane and not _iso(m, plane, f.channel):
                return f"{label} in use and silent: not isolated, status {m[f'{plane}.status']:g}"
    return ""


@dataclass(frozen=True)
class Claim:
    """A claim: see the module docstring."""

    name: str
    statement: str
    draw: Callable[[np.random.Generator], tuple[FaultCase, ...]]
    check: Callable[[Metrics, Example], str]
    limit: str | None = None
    vary_disturbance: bool = True
    min_faults: int = 0
    """The fewest faults an example of the claim has (the shrinker keeps at least these)."""
    tied: bool = False
    """The faults are one fault repeated (the shrinker changes them together)."""
    fixed_kinds: bool = False
    valid: Callable[[tuple[FaultCase, ...]], bool] = lambda faults: True
    """Whether faults are an example of the claim (the shrinker's candidates must be)."""


def _channels(rng: np.random.Generator, n: int) -> list[int]:
    return [int(c) + 1 for c in rng.permutation(3)[:n]]


def _one(plane: str) -> Callable[[np.random.Generator], tuple[FaultCase, ...]]:
    def draw(rng: np.random.Generator) -> tuple[FaultCase, ...]:
        (c,) = _channels(rng, 1)
        return (draw_fault(rng, plane, c, draw_onset(rng)),)

    return draw


def identical_class(a: FaultCase, b: FaultCase) -> bool:
    """Two faults of one plane that comparison cannot tell from one fault of the third channel:
    the same kind, sizes within the plane's threshold, at the same sample (claim
    ``two-identical-faults``, a limit)."""
    if a.kind != b.kind or a.at != b.at:
        return False
    if a.plane == "controller" and a.kind == "offset":
        return abs(a.param("size") - b.param("size")) <= 24
    if a.plane == "controller" and a.kind == "bitflip":
        return a.param("bit") == b.param("bit")
    if a.plane == "sensor" and a.kind in ("bias", "drift"):
        p = "size" if a.kind == "bias" else "rate"
        return abs(a.param(p) - b.param(p)) <= 0.2 * abs(a.param(p))
    return False


def _two(plane: str) -> Callable[[np.random.Generator], tuple[FaultCase, ...]]:
    def draw(rng: np.random.Generator) -> tuple[FaultCase, ...]:
        c1, c2 = _channels(rng, 2)
        t1 = draw_onset(rng)
        while True:
            a = draw_fault(rng, plane, c1, t1)
            b = draw_fault(rng, plane, c2, round(t1 + draw_gap(rng), 4))
            if not identical_class(a, b):
                return (a, b)

    return draw


def _identical(rng: np.random.Generator) -> tuple[FaultCase, ...]:
    c1, c2 = _channels(rng, 2)
    t = draw_onset(rng)
    if rng.random() < 0.5:
        size = float(rng.choice([-1, 1]) * math.exp(rng.uniform(math.log(1e-5), math.log(1e-3))))
        a = FaultCase("sensor", c1, "bias", at=t, params=(("size", size),))
        b = FaultCase("sensor", c2, "bias", at=t, params=(("size", size),))
    else:
        size = float(rng.choice([-1, 1]) * int(rng.integers(40, 2000)))
        a = FaultCase("controller", c1, "offset", at=t, params=(("size", size),))
        b = FaultCase("controller", c2, "offset", at=t, params=(("size", size),))
    return (a, b)


def _different_planes(rng: np.random.Generator) -> tuple[FaultCase, ...]:
    n = int(rng.integers(2, 4))
    planes = [PLANES[i] for i in rng.permutation(3)[:n]]
    return tuple(draw_fault(rng, p, int(rng.integers(1, 4)), draw_onset(rng)) for p in planes)


LATENT = {
    "sensor": (("bias", "size", 1e-7, 2e-6), ("noise", "std", 1e-7, 3e-6)),
    "controller": (("stuck", "", 0, 0),),
    "actuator": (("open_coil", "", 0, 0),),
}
"""The latent faults drawn first by ``latent-then-second``: far below detection (a sensor bias
or extra noise under 2-3 um), or invisible where it is (a gain word stuck while the gains do not
move, an open coil at the demand flown). A gain word a few LSB off is no longer latent: the
processor's wrap-around withholds it at its onset (:mod:`triplex.processors.output_check`)."""


def _latent(rng: np.random.Generator) -> tuple[FaultCase, ...]:
    plane = PLANES[int(rng.integers(3))]
    c1, c2 = _channels(rng, 2)
    kinds = LATENT[plane]
    kind, param, lo, hi = kinds[int(rng.integers(len(kinds)))]
    t1 = draw_onset(rng)
    params: tuple[tuple[str, float], ...] = ()
    if param:
        if kind in ("bitflip", "offset"):
            v = float(rng.integers(int(lo), int(hi) + 1))
        else:
            v = math.exp(rng.uniform(math.log(lo), math.log(hi)))
        if kind in ("bias", "offset") and rng.random() < 0.5:
            v = -v
        params = ((param, v),)
    first = FaultCase(plane, c1, kind, at=t1, params=params)
    t2 = round(round((t1 + float(rng.uniform(0.0, 0.6))) / 5e-4) * 5e-4, 4)
    return (first, draw_fault(rng, plane, c2, t2, transient=0.0))


def _valid_two(plane: str) -> Callable[[tuple[FaultCase, ...]], bool]:
    def valid(fs: tuple[FaultCase, ...]) -> bool:
        return (
            len(fs) == 2
            and all(f.plane == plane for f in fs)
            and fs[0].channel != fs[1].channel
            and fs[1].at >= fs[0].at
            and not identical_class(fs[0], fs[1])
        )

    return valid


def _valid_one(plane: str) -> Callable[[tuple[FaultCase, ...]], bool]:
    return lambda fs: len(fs) == 1 and fs[0].plane == plane


def _valid_planes(fs: tuple[FaultCase, ...]) -> bool:
    return len(fs) >= 2 and len({f.plane for f in fs}) == len(fs)


def _is_latent(f: FaultCase) -> bool:
    for kind, param, lo, hi in LATENT.get(f.plane, ()):
        if f.kind == kind and (not param or lo <= abs(f.param(param)) <= hi):
            return f.until is None
    return False


def _valid_latent(fs: tuple[FaultCase, ...]) -> bool:
    return (
        len(fs) == 2
        and _is_latent(fs[0])
        and fs[1].plane == fs[0].plane
        and fs[1].channel != fs[0].channel
        and fs[1].at >= fs[0].at
    )


def _valid_identical(fs: tuple[FaultCase, ...]) -> bool:
    return len(fs) == 2 and fs[0].channel != fs[1].channel and identical_class(*fs)


def _open_coil_draw(rng: np.random.Generator) -> tuple[FaultCase, ...]:
    (c,) = _channels(rng, 1)
    return (FaultCase("actuator", c, "open_coil", at=draw_onset(rng)),)


def _fault_free_check(m: Metrics, ex: Example) -> str:
    for p in PLANES:
        for c in (1, 2, 3):
            if m[f"{p}.{c}.false_alarms"] > 0:
                return f"{p} {c}: {m[f'{p}.{c}.false_alarms']:g} false alarms"
            if _iso(m, p, c):
                return f"{p} {c} isolated at {m[f'{p}.{c}.isolated_at']:.4f} s"
        if m[f"{p}.status"] != 0:
            return f"{p} status {m[f'{p}.status']:g}"
    return _active(m, ex, PLANES)


def _plane_check(plane: str) -> Callable[[Metrics, Example], str]:
    def check(m: Metrics, ex: Example) -> str:
        return explicit_failure(m, ex, plane)

    return check


def _latent_check(m: Metrics, ex: Example) -> str:
    return explicit_failure(m, ex, ex.faults[0].plane)


def _bursts_draw(plane: str) -> Callable[[np.random.Generator], tuple[FaultCase, ...]]:
    def draw(rng: np.random.Generator) -> tuple[FaultCase, ...]:
        (c,) = _channels(rng, 1)
        return (draw_bursts(rng, plane, c, draw_onset(rng)),)

    return draw


def _valid_bursts(plane: str) -> Callable[[tuple[FaultCase, ...]], bool]:
    return lambda fs: (
        len(fs) == 1 and fs[0].plane == plane and fs[0].every is not None and fs[0].bursts != 1
    )


def _intermittent_check(m: Metrics, ex: Example) -> str:
    """A unit in bursts: no healthy unit isolated in any plane, and operative (never
    fail-passive or FAILED, active isolation kept): the unit isolated by its count, or its
    bursts too rare or too small to cost the loop."""
    return healthy_isolated(m, faulty_units(ex.faults), PLANES) or _active(m, ex, PLANES)


def _byzantine_draw(rng: np.random.Generator) -> tuple[FaultCase, ...]:
    c1, c2 = _channels(rng, 2)
    first = draw_asymmetric(rng, c1, draw_onset(rng))
    if rng.random() < 0.5:
        return (first,)
    # a genuine fault of another plane later: the one the Byzantine sender once set up
    plane = ("controller", "actuator")[int(rng.integers(2))]
    return (first, draw_fault(rng, plane, c2, round(first.at + draw_gap(rng), 4)))


def _valid_byzantine(fs: tuple[FaultCase, ...]) -> bool:
    return (
        1 <= len(fs) <= 2
        and fs[0].kind == "asymmetric"
        and all(f.plane in ("controller", "actuator") for f in fs[1:])
    )


def _byzantine_check(m: Metrics, ex: Example) -> str:
    """SM(1) settles a Byzantine sender: every channel up proves it two-faced at its onset
    frame (the same frame for all, no split verdict) and isolates its sensor; then as if it
    were a sensor fault alone (with any later fault of another plane handled alone too)."""
    f = ex.faults[0]
    c = f.channel
    if any(f.param(f"to{j}") != 0 for j in (1, 2, 3)):
        at = m[f"sensor.{c}.proven_at"]
        if not abs(at - f.at) < 0.25e-3:  # its onset frame (times on the 0.5 ms grid)
            return f"sender {c} proven at {at:.4f} s (onset {f.at:.4f} s)"
        if m[f"sensor.{c}.proven_by"] != 3:
            return f"sender {c} proven by {m[f'sensor.{c}.proven_by']:g} of 3 channels"
        if m["sensor.proof_split_frames"] != 0:
            return f"the channels' verdicts split in {m['sensor.proof_split_frames']:g} frames"
        if m[f"sensor.{c}.isolated_by"] != 3:
            return f"sensor {c} isolated by {m[f'sensor.{c}.isolated_by']:g} of 3 channels"
    return _handled_alone(m, ex)


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "fault-free",
        "no alarm and no isolation in any plane, and active isolation, across the disturbances "
        "flown (200-2000 N, rotor speed +-0.5 %, a second harmonic, a manoeuvre up to 3 g "
        "starting at any time)",
        lambda rng: (),
        _fault_free_check,
        valid=lambda fs: not fs,
    ),
    *(
        Claim(
            f"one-{plane}-fault",
            f"one {plane} fault of any kind, size, onset and duration: no healthy channel "
            "isolated, never fail-passive or FAILED, active isolation kept, detected within "
            "its kind's declared delay at or above its declared size",
            _one(plane),
            _handled_alone,
            min_faults=1,
            valid=_valid_one(plane),
        )
        for plane in (*PLANES, "channel")
    ),
    *(
        Claim(
            f"two-{plane}-faults",
            f"two {plane} faults in two channels, of any kinds, 0 to 500 ms apart (the same "
            "sample included): operative or an explicit status; the healthy channel never "
            "isolated while a faulty one is in use; no detectable fault silent",
            _two(plane),
            _plane_check(plane),
            min_faults=2,
            valid=_valid_two(plane),
        )
        for plane in PLANES
    ),
    Claim(
        "faults-in-different-planes",
        "one fault in each of two or three planes, any kinds and times: each handled as if it "
        "were alone",
        _different_planes,
        _handled_alone,
        min_faults=2,
        valid=_valid_planes,
    ),
    Claim(
        "latent-then-second",
        "a latent fault (below detection, or an open coil) then a second fault of the same "
        "plane in another channel: as two faults in that plane",
        _latent,
        _latent_check,
        min_faults=2,
        valid=_valid_latent,
    ),
    Claim(
        "open-coil",
        "a servo lane whose coil opens (it delivers nothing), at every demand flown: active "
        "isolation kept (40 dB); near the lane monitor's threshold (about 1400 N) its "
        "miscompare flickers at the peaks of each cycle and must still be confirmed",
        _open_coil_draw,
        _handled_alone,
        min_faults=1,
        fixed_kinds=True,
        valid=lambda fs: len(fs) == 1 and fs[0].kind == "open_coil",
    ),
    Claim(
        "two-identical-faults",
        "two identical faults at the same sample (two sensors with the same bias, two gain "
        "words with the same offset): never silent; comparison alone is outvoted (the two "
        "agree, the healthy one is the odd one out), the analytical sensor and the "
        "processors' wrap-around tell them apart",
        _identical,
        _latent_check,
        min_faults=2,
        tied=True,
        fixed_kinds=True,
        valid=_valid_identical,
    ),
    *(
        Claim(
            f"intermittent-{plane}",
            f"one {plane} unit faulty in bursts (any kind that can end, any size; 2-50 bursts "
            "5 ms to 0.5 s apart, each one sample up to the plane's confirmation time long): "
            "no healthy unit isolated in any plane, never fail-passive or FAILED, active "
            "isolation kept (the unit isolated by its count of transient events)",
            _bursts_draw(plane),
            _intermittent_check,
            min_faults=1,
            valid=_valid_bursts(plane),
        )
        for plane in (*PLANES, "channel")
    ),
    Claim(
        "byzantine-sensor",
        "a sensor interface that sends different words to different receivers (1-1000 LSB to "
        "one or two of them), alone or before a fault of another plane: every channel proves "
        "the sender two-faced in the same frame (signed messages, SM(1)) and isolates its "
        "sensor; no healthy unit isolated in any plane, never fail-passive",
        _byzantine_draw,
        _byzantine_check,
        min_faults=1,
        fixed_kinds=True,
        valid=_valid_byzantine,
    ),
)
"""Every claim, in the order of the table."""


def claim_names() -> tuple[str, ...]:
    """The names of every claim in :data:`CLAIMS`, in their order."""
    return tuple(c.name for c in CLAIMS)


def get_claim(name: str) -> Claim:
    """The claim named ``name``; a :class:`~triplex.errors.ConfigError` naming the claims if
    there is none."""
    for c in CLAIMS:
        if c.name == name:
            return c
    raise ConfigError(f"claim: expected one of {', '.join(claim_names())}, got {name!r}")
