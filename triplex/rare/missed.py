"""The tilt of a sensor fault's missed detection, chosen by cross-entropy on the system's own
sensor monitor (issue 21, point 2: a campaign's ``sampling: {tilt: cross-entropy}``).

The event: a sensor fault (a ``bias`` of ``size`` m or a ``drift`` of ``rate`` m/s on sensor
``c``) is not flagged within its declared delay. Plane 1 flags sensor ``c`` when both pairs that
hold it alarm, so the score of a run is minus the largest, over the frames of the delay window,
of the smaller of those two pairs' mean GLR statistics over their threshold
(:class:`~triplex.sensors.monitor.SensorMonitorResult`'s ``pair_statistic``, >= 1 alarms). The
fault is missed when the score is above -1; :func:`~triplex.rare.cross_entropy.cross_entropy`
raises its level in stages to -1 and takes the event as ``score >= -1``, which differs from it
only where a statistic equals its threshold exactly (probability zero). The family is a constant
shift of the three sensors' noise (in standard deviations) over the frames of the window on
which the fault is present (a fault that ends inside the window, ``until``, is shifted against
only while it lasts: a shift past its end would be a jump of its own).

A run misses the fault when either of the sensor's two pairs stays quiet, and the other two
sensors play the same part in that, so the likeliest misses lie near two images of one shift,
with those two sensors exchanged: the tilt draws from both, half each
(``CrossEntropy.exchange``). On the reference monitor, a 2-sigma bias on sensor 1 for 50 ms fits
about ``(-0.5, 0, +0.55)`` sigma: sensor 1 against its fault and sensor 3 with it, which quiets
the pair (3, 1) alone; a fit without the exchange found that image and left the other, pair (1,
2) quiet, as likely, to the defensive runs. On a monitor of window 50 the estimate then came out
6.5e-13 with 9.2 effective event runs against 1.09e-12 with 22.6 with the exchange, and on two
half-spaces of one probability each it was half the exact value, with an interval that excluded
it (``tests/test_rare_missed.py``).

Why the monitor alone, not the whole system: the pairs test the differences of the three
readings, in which the common displacement cancels. What is left is the three sensors' noise
plus the fault, which is what :func:`~triplex.rare.glr.monitor_trace` feeds a fresh monitor.
Left out: the 12-bit converter, the variance test's own alarms in the system, and the
analytical check (it acts only once a sensor is out), so the tilt found is near the best of its
family for the system, not at it. That costs only variance: the campaign weighs every run by its
exact likelihood ratio under the tilt it ran with, and its effective sample size says how good
the tilt was. The stages run on pilot seeds of their own, never the campaign's runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from triplex._arrays import FloatArray
from triplex.errors import ConfigError
from triplex.rare.cross_entropy import CrossEntropy, CrossEntropyResult, cross_entropy
from triplex.rare.glr import monitor_trace
from triplex.rare.sampling import Score
from triplex.sensors.monitor import PAIRS, SensorMonitorConfig

__all__ = ["MISSED_LEVEL", "SensorMiss", "miss_score", "missed_detection_tilt"]

MISSED_LEVEL = -1.0
"""The score's level: a missed detection is a score above it (no frame of the window with both
of the sensor's pairs at their threshold); the cross-entropy event ``score >= MISSED_LEVEL``
adds only the runs exactly at the threshold (probability zero)."""


@dataclass(frozen=True)
class SensorMiss:
    """A sensor fault and the window in which its detection counts.

    Sensor ``channel`` (1-3) reads ``kind`` ``bias`` (``amount`` m) or ``drift`` (``amount``
    m/s, from zero at the onset) from time ``at`` s to ``until`` s (None: the rest of the run),
    at ``rate_hz`` samples a second (frame ``k`` at ``k / rate_hz`` s); it is missed when not
    flagged on frames ``onset .. stop - 1``, ``onset`` the first frame with the fault present
    and ``stop`` the frame ``delay`` s after it (or ``frames``, the run's end, if sooner).
    """

    channel: int
    kind: Literal["bias", "drift"]
    amount: float
    at: float
    until: float | None
    delay: float
    rate_hz: float
    frames: int

    def __post_init__(self) -> None:
        if self.channel not in (1, 2, 3):
            raise ConfigError(f"channel: expected 1, 2 or 3, got {self.channel!r}")
        if self.kind not in ("bias", "drift"):
            raise ConfigError(f"kind: expected bias or drift, got {self.kind!r}")
        if not (math.isfinite(self.amount) and self.amount != 0.0):
            raise ConfigError(f"amount: expected a non-zero number, got {self.amount!r}")
        if not self.delay > 0.0:
            raise ConfigError(f"delay: expected a delay > 0 s, got {self.delay!r}")
        if not self.onset < self.frames:
            raise ConfigError(
                f"at: expected an onset at or before the run's last frame "
                f"({(self.frames - 1) / self.rate_hz:g} s at {self.rate_hz:g} Hz), got "
                f"{self.at:g} s"
            )
        if self.until is not None and not self.until > self.at:
            raise ConfigError(f"until: expected an end after the onset {self.at:g} s, got "
                              f"{self.until:g} s")  # fmt: skip

    @property
    def onset(self) -> int:
        """The first frame with the fault present."""
        return max(0, math.ceil(self.at * self.rate_hz - 1e-9))

    @property
    def stop(self) -> int:
        """One past the last frame of the window."""
        last = math.floor((self.at + self.delay) * self.rate_hz + 1e-9)
        return max(self.onset + 1, min(self.frames, last + 1))

    @property
    def shift_stop(self) -> int:
        """One past the last frame of the window with the fault present (``stop`` for a fault
        that lasts the window): the tilt shifts the noise on ``onset .. shift_stop - 1``."""
        if self.until is None:
            return self.stop
        end = math.ceil(self.until * self.rate_hz - 1e-9)  # the first frame without it
        return max(self.onset + 1, min(self.stop, end))

    def offsets(self) -> FloatArray:
        """The fault's addition to the sensor's reading (m) on frames ``0 .. stop - 1``."""
        t = np.arange(self.stop) / self.rate_hz
        on = t >= self.at - 1e-12
        if self.until is not None:
            on &= t < self.until
        size = np.full(t.shape, self.amount) if self.kind == "bias" else self.amount * (t - self.at)
        return np.where(on, size, 0.0)


def miss_score(config: SensorMonitorConfig, miss: SensorMiss) -> Score:
    """Minus the largest, over the window, of the smaller statistic of the sensor's two pairs
    (over their threshold) of a fresh monitor reading ``noise_std z`` plus the fault on the
    faulted sensor: the fault is missed when the score is at or above :data:`MISSED_LEVEL`."""
    c = miss.channel - 1
    pairs = [p for p, (a, b) in enumerate(PAIRS) if c in (a, b)]
    add = miss.offsets() / config.noise_std
    lo, hi = miss.onset, miss.stop

    def score(z: FloatArray) -> FloatArray:
        x = np.array(np.asarray(z)[:, :hi], dtype=np.float64)  # frames past the window: unread
        x[:, :, c] += add
        stat = monitor_trace(config, x).pair_statistic[:, lo:hi][:, :, pairs]
        out: FloatArray = -stat.min(axis=2).max(axis=1)
        return out

    return score


@lru_cache(maxsize=64)
def missed_detection_tilt(
    config: SensorMonitorConfig, miss: SensorMiss, *, runs: int = 2000, entropy: int = 0
) -> CrossEntropyResult:
    """The cross-entropy shift of the three sensors' noise over ``miss``'s window (the frames
    ``onset .. shift_stop - 1``) toward its missed detection (module docstring), from ``runs``
    pilot runs a stage (seeds ``run_seeds(entropy, runs, stage)``, stages 1, 2, ...). Cached: a
    campaign asks for its case's tilt once per batch and once per summary, and gets the same
    bits each time."""
    others = tuple(k for k in range(3) if k != miss.channel - 1)
    settings = CrossEntropy(runs=runs, chunk=512, exchange=(others[0], others[1]))
    return cross_entropy(miss_score(config, miss), MISSED_LEVEL, miss.stop, miss.onset,
                         miss.shift_stop, width=3, settings=settings, entropy=entropy)  # fmt: skip
