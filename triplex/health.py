"""Intermittent-fault accounting: a per-unit count of transient miscompare events.

Each plane confirms a fault by its persistence (plane 2's voter ``voter_persistence`` frames,
plane 3's lane monitor 10 ms, its in-lane current check 2.5 ms), so a unit that misbehaves in
bursts each shorter than that is never confirmed however often it comes back, while every
burst holds the processors' adaptation and disturbs the loop. Avionics health monitoring
counts such events: :class:`EventCounter` gives every unit (a processor, a servo lane; a
sensor through its pairs, :class:`PairEventLocator`) a count
of its **events**, the samples at which its plane's flag on it rises (a miscompare or an
omission beginning, whatever it lasts: one sample is one event), and isolates it at its
``events``-th event if each of them came within ``window`` of the one before. A unit whose
events are further apart than ``window`` starts its count again: the count decays to zero
after ``window`` without an event.

Bounds (:class:`HealthConfig`): a unit flagged in bursts at most ``window`` apart is isolated at
its ``events``-th burst, at most ``(events - 1) window`` after the first; exactly ``window`` apart
still counts, one sample more does not (``tests/test_health.py`` pins both). The defaults, 3 events
each within 2 s of the one before: the search draws bursts 5 ms to 0.5 s apart (isolated at the
third, at most 1 s after the first), the window is five times the longest hold a flag sets
(``SystemConfig.identify_release``, 0.4 s: bursts further apart leave the processors free to adapt,
on their steady windows, at least 80 % of the time), and healthy units raise almost none (``python
benchmarks/health_events.py``, 3 s runs over 24 disturbances drawn as the claims draw them x 2
seeds: fault-free, 0 events of 144 healthy processors, 144 lanes and 144 sensor pairs; with one
fault of any kind elsewhere, 0 of 2064 processors and 2064 lanes, and 6 rising alarms of 1728 pairs
of healthy sensors, at most 2 in one run, none making a chain that locates a sensor; the 1000 runs
of ``scenarios/nominal.yaml``: no flag at all, 0 false alarms in every plane).

State is plain arrays over runs and units, updated in place by :meth:`EventCounter.update`;
one implementation serves one run, a batch and a channel in its own process.

>>> c = EventCounter(HealthConfig(events=3, window=0.01), dt=0.005, batch=1)
>>> [bool(c.update([[f, 0, 0]])[0, 0]) for f in (1, 0, 1, 0, 1)]
[False, False, False, False, True]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import BoolArray, IntArray, as_flags, check_int, check_positive
from triplex._health_kernels import NEVER, event_rows, pair_event_rows
from triplex.errors import ConfigError, DimensionError

__all__ = ["EventCounter", "HealthConfig", "PairEventLocator"]


@dataclass(frozen=True)
class HealthConfig:
    """How many transient events isolate a unit, and how fast they are forgotten.

    ``events`` (>= 2: one event is what a plane's own confirmation judges) events, each at most
    ``window`` seconds after the one before, isolate the unit at the last of them;
    ``enabled=False`` turns the accounting off.
    """

    events: int = 3
    """Events that isolate a unit (each within ``window`` of the one before)."""
    window: float = 2.0
    """Seconds after an event within which the next one still counts; later, the count starts
    again at 1."""
    enabled: bool = True
    """False: nothing is counted and nothing isolated (the planes' confirmations alone)."""

    def __post_init__(self) -> None:
        check_int(self.events, "events", 2)
        check_positive(self.window, "window")
        if not math.isfinite(self.window):
            raise ConfigError(f"window: expected a finite time (s), got {self.window!r}")
        if not isinstance(self.enabled, bool):
            raise ConfigError(f"enabled: expected True or False, got {self.enabled!r}")

    def window_steps(self, dt: float) -> int:
        """``window`` in samples of ``dt`` (rounded to the nearest sample)."""
        return max(1, round(self.window / check_positive(dt, "dt")))

    def bound(self, spacing: float) -> float:
        """Seconds from a unit's first event to its isolation when its events come every
        ``spacing`` s (``inf`` if they are further apart than ``window``: never isolated)."""
        if spacing > self.window:
            return math.inf
        return (self.events - 1) * spacing


class EventCounter:
    """Events per unit of ``batch`` runs and ``units`` units, at one update per sample ``dt``.

    :meth:`update` takes the plane's flags (B, units) of this sample and the units still in
    service, and returns the units isolated by their count now. ``count`` (B, units) holds each
    unit's events in its current chain, ``since`` the samples since its last event.
    """

    def __init__(self, config: HealthConfig, dt: float, batch: int, units: int = 3) -> None:
        if not isinstance(config, HealthConfig):
            raise ConfigError(f"config: expected a HealthConfig, got {type(config).__name__}")
        self.config = config
        self.batch = check_int(batch, "batch", 1)
        self.units = check_int(units, "units", 1)
        self.window = config.window_steps(dt)
        self.count = np.zeros((batch, units), dtype=np.int64)
        self.since = np.full((batch, units), np.iinfo(np.int64).max // 2, dtype=np.int64)
        self.previous = np.zeros((batch, units), dtype=np.bool_)
        self.tripped = np.zeros((batch, units), dtype=np.bool_)
        # the compiled step loaded now, not in the first sample (no rows: nothing changes)
        b = self.previous
        event_rows(0, 0, self.count, self.since, b, self.tripped, 1, 2, True, b, b, b.copy())

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Forget the runs in ``mask`` (B,) (None: every run)."""
        m = np.ones(self.batch, dtype=np.bool_) if mask is None else as_flags(mask, "mask", ndim=1)
        if m.shape != (self.batch,):
            raise DimensionError(f"mask: expected shape ({self.batch},), got {m.shape}")
        self.count[m] = 0
        self.since[m] = np.iinfo(np.int64).max // 2
        self.previous[m] = False
        self.tripped[m] = False

    def update(self, flags: ArrayLike, in_service: ArrayLike | None = None) -> BoolArray:
        """Count this sample's events and return the units isolated by it (B, units).

        ``flags`` (B, units): the plane flags the unit now (a miscompare, an omission);
        ``in_service`` (B, units, default all): units not yet isolated (an isolated unit's
        flags are not events, and it is never isolated again).
        """
        f = as_flags(flags, "flags", ndim=2)
        if f.shape != (self.batch, self.units):
            raise DimensionError(
                f"flags: expected shape ({self.batch}, {self.units}), got {f.shape}"
            )
        ok = np.ones_like(f) if in_service is None else as_flags(in_service, "in_service", ndim=2)
        if ok.shape != f.shape:
            raise DimensionError(f"in_service: expected shape {f.shape}, got {ok.shape}")
        trip = np.empty(f.shape, dtype=np.bool_)
        # one compiled row step (triplex._health_kernels), the state updated in place
        event_rows(
            0, self.batch, self.count, self.since, self.previous, self.tripped, self.window,
            self.config.events, self.config.enabled, np.ascontiguousarray(f),
            np.ascontiguousarray(ok), trip,
        )  # fmt: skip
        return trip

    @property
    def events(self) -> IntArray:
        """Each unit's events in its current chain (B, units) (0 after an isolation)."""
        return self.count.copy()


class PairEventLocator:
    """Plane 1's accounting: eq. 11 over the event window instead of one sample.

    A pair alarm names two sensors, not one, so plane 1 cannot count events per sensor as the
    other planes do. A sensor whose fault comes and goes near the pairs' threshold makes its
    two pairs alarm in turn (each alone: ``DISAGREEMENT_UNRESOLVED``, nothing isolated, the
    adaptation held), while the pair of the two others never alarms. So, per run, each sensor
    keeps a chain of the events of its two pairs (rising alarms of a pair in use, each within
    ``window`` of the one before, as :class:`EventCounter`), and is located at the event that
    makes its chain ``events`` long if both of its pairs are in the chain, the third pair had
    no event within ``window``, and all three pairs are in use (eq. 11 needs three sensors).
    Two faulty sensors make all three pairs alarm: nothing is located. (The third pair's quiet
    is over the window, not since the chain began: a stuck sensor and a bias at the same sample
    set one pair of each in turn, and a chain that began after the third pair's alarm located
    the healthy sensor.)

    :meth:`update` takes the pair alarms (R, 3) of pairs (1,2), (2,3), (3,1) and the pairs in
    use, and returns the sensors (R, 3) located now; the monitor then isolates them as failing
    their own check (``SensorMonitor.update``'s ``proven``).
    """

    _NEVER = NEVER

    def __init__(self, config: HealthConfig, dt: float, batch: int) -> None:
        if not isinstance(config, HealthConfig):
            raise ConfigError(f"config: expected a HealthConfig, got {type(config).__name__}")
        self.config = config
        self.batch = check_int(batch, "batch", 1)
        self.window = config.window_steps(dt)
        self.previous = np.zeros((batch, 3), dtype=np.bool_)
        self.pair_since = np.full((batch, 3), self._NEVER, dtype=np.int64)
        self.count = np.zeros((batch, 3), dtype=np.int64)  # per sensor: its chain's events
        self.since = np.full((batch, 3), self._NEVER, dtype=np.int64)  # since its last event
        self.age = np.zeros((batch, 3), dtype=np.int64)  # since its chain began
        self.pairs = np.zeros((batch, 3), dtype=np.int64)  # bit p: pair p in its chain
        # the compiled step loaded now, not in the first sample (no rows: nothing changes)
        b = self.previous
        pair_event_rows(0, 0, b, self.pair_since, self.count, self.since, self.age, self.pairs,
                        1, 2, True, b, b, b.copy())  # fmt: skip

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Forget the runs in ``mask`` (B,) (None: every run)."""
        m = np.ones(self.batch, dtype=np.bool_) if mask is None else as_flags(mask, "mask", ndim=1)
        if m.shape != (self.batch,):
            raise DimensionError(f"mask: expected shape ({self.batch},), got {m.shape}")
        self.previous[m] = False
        self.pair_since[m] = self._NEVER
        self.count[m] = 0
        self.since[m] = self._NEVER
        self.age[m] = 0
        self.pairs[m] = 0

    def update(self, alarms: ArrayLike, in_use: ArrayLike) -> BoolArray:
        """The sensors located by their pairs' events at this sample (R, 3)."""
        a = as_flags(alarms, "alarms", ndim=2, last=3)
        u = as_flags(in_use, "in_use", ndim=2, last=3)
        if a.shape != (self.batch, 3) or u.shape != a.shape:
            raise DimensionError(f"alarms, in_use: expected shape ({self.batch}, 3)")
        out = np.empty((self.batch, 3), dtype=np.bool_)
        # one compiled row step (triplex._health_kernels), the state updated in place
        pair_event_rows(
            0, self.batch, self.previous, self.pair_since, self.count, self.since, self.age,
            self.pairs, self.window, self.config.events, self.config.enabled,
            np.ascontiguousarray(a), np.ascontiguousarray(u), out,
        )  # fmt: skip
        return out
