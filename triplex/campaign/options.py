"""How a campaign's summary states its figures: confidence level, sidedness, detectability.

:class:`SummaryOptions` is the ``summary:`` block of a campaign file (checked at the YAML edge by
:mod:`triplex.campaign.schema`) as a frozen dataclass; :func:`triplex.campaign.summary.summarize`
reads it from :attr:`triplex.campaign.plan.Plan.summary`. The defaults reproduce what a campaign
without the block has always given: exact two-sided 95 % intervals, and a size called detectable
when the lower end of that interval on P(detect) is at least 0.9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from triplex.errors import ConfigError
from triplex.rare.cross_entropy import CrossEntropyResult
from triplex.rare.missed import SensorMiss, missed_detection_tilt
from triplex.rare.signature import SignatureTilt
from triplex.rare.tilt import Tilt
from triplex.sensors.monitor import SensorMonitorConfig

__all__ = ["SIDES", "SamplingOptions", "SummaryOptions"]

SIDES = ("two-sided", "lower", "upper")
"""``two-sided``: ``[lo, hi]`` with ``(1 - confidence) / 2`` in each tail; ``lower``: a one-sided
lower bound ``[lo, 1]``; ``upper``: a one-sided upper bound ``[0, hi]``."""


@dataclass(frozen=True)
class SummaryOptions:
    """The summary's statistics.

    ``confidence``: the intervals' confidence level, in (0, 1); ``sided``: one of :data:`SIDES`;
    ``detect_target``: a size is detectable when the interval's lower end on P(detect) is at
    least this; ``max_delay``: if set (s), a detection counts toward the minimum detectable size
    only when it came within this delay of the onset.
    """

    confidence: float = 0.95
    sided: Literal["two-sided", "lower", "upper"] = "two-sided"
    detect_target: float = 0.9
    max_delay: float | None = None

    def __post_init__(self) -> None:
        if not 0.0 < self.confidence < 1.0:
            raise ConfigError(f"confidence: expected a value in (0, 1), got {self.confidence!r}")
        if self.sided not in SIDES:
            raise ConfigError(f"sided: expected one of {', '.join(SIDES)}, got {self.sided!r}")
        if not 0.0 < self.detect_target < 1.0:
            raise ConfigError(
                f"detect_target: expected a value in (0, 1), got {self.detect_target!r}"
            )
        if self.max_delay is not None and not self.max_delay > 0.0:
            raise ConfigError(f"max_delay: expected a delay > 0 s, got {self.max_delay!r}")


@dataclass(frozen=True)
class SamplingOptions:
    """Importance sampling of a campaign's runs (the ``sampling:`` block; :mod:`triplex.rare`).

    ``method``: ``importance``; the noise of ``sensors`` (1-3) is shifted by ``shift`` standard
    deviations over ``window`` seconds from ``start`` (s into the run; None: the run's last
    ``window`` seconds), ``mirrored`` (both signs, half the runs each), with a fraction
    ``defensive`` of the runs untilted (their weight bounds every
    run's by ``1 / defensive``, Hesterberg 1995). A shift over a window is the jump a GLR test
    looks for, so the tilt pushes the runs toward the pairs' alarms; every run is weighted by
    its exact likelihood ratio, so the estimate is unbiased whatever the tilt, and the tilt
    only decides its variance (its effective sample size says how well it was chosen).

    ``tilt: signature`` draws the runs from :class:`triplex.rare.SignatureTilt` built for the
    system's sensor monitor instead (every GLR candidate's sphere of dominating points, the
    tilt for plane 1's false alarms at the reference rate, :mod:`triplex.rare.signature`); of
    the fields above only ``defensive`` applies (in (0, 1)). The simple shift estimates the
    reference system's false alarms nine orders of magnitude low
    (``benchmarks/rare_system.py --tilt shift``): it is for raised rates and missed detections.

    ``tilt: cross-entropy`` is for a missed detection: each case's one sensor ``bias`` or
    ``drift`` fault (fixed, no bursts), missed when not flagged within the summary's
    ``max_delay`` (the rest of the run without one). The shift of the three sensors' noise over
    that window is fitted by multilevel cross-entropy on the system's own sensor monitor,
    ``pilot_runs`` runs a stage on pilot seeds of the campaign's entropy
    (:func:`triplex.rare.missed.missed_detection_tilt`); of the fields above only ``defensive``
    applies (a campaign file that sets another is refused). Each case is fitted, and batched,
    on its own, and the summary's ``max_delay`` is part of the campaign's hash.

    By hand, for false alarms, a shift at the end, mirrored: a jump the pairs' GLR looks for.
    For a missed detection, a shift against the fault from its onset over its declared delay,
    not mirrored (a bias of ``+b`` on sensor ``c``: ``sensors: [c]``, ``shift: -b /
    noise_std``): the summary weighs each fault's misses too.
    """

    method: Literal["importance"] = "importance"
    tilt: Literal["shift", "signature", "cross-entropy"] = "shift"
    sensors: tuple[int, ...] = (1,)
    shift: float = 0.3
    window: float = 0.03
    start: float | None = None
    mirrored: bool = True
    defensive: float = 0.2
    pilot_runs: int = 2000

    def __post_init__(self) -> None:
        if self.method != "importance":
            raise ConfigError(f"method: expected importance, got {self.method!r}")
        if self.tilt not in ("shift", "signature", "cross-entropy"):
            raise ConfigError(
                f"tilt: expected shift, signature or cross-entropy, got {self.tilt!r}"
            )
        if isinstance(self.pilot_runs, bool) or not (
            isinstance(self.pilot_runs, int) and self.pilot_runs >= 100
        ):
            raise ConfigError(
                f"pilot_runs: expected a whole number of runs >= 100, got {self.pilot_runs!r}"
            )
        if self.tilt == "signature" and not 0.0 < self.defensive < 1.0:
            raise ConfigError(
                f"defensive: expected a fraction in (0, 1) with tilt signature, got "
                f"{self.defensive!r}"
            )
        if not self.sensors or any(s not in (1, 2, 3) for s in self.sensors):
            raise ConfigError(f"sensors: expected sensors among 1, 2, 3, got {self.sensors!r}")
        if not (math.isfinite(self.shift) and self.shift != 0.0):
            raise ConfigError(
                f"shift: expected a non-zero number of standard deviations, got {self.shift!r}"
            )
        if not self.window > 0.0:
            raise ConfigError(f"window: expected a window > 0 s, got {self.window!r}")
        if self.start is not None and not self.start >= 0.0:
            raise ConfigError(f"start: expected a time >= 0 s, got {self.start!r}")
        if not 0.0 <= self.defensive < 1.0:
            raise ConfigError(f"defensive: expected a fraction in [0, 1), got {self.defensive!r}")

    def fit(
        self, monitor: SensorMonitorConfig, miss: SensorMiss, entropy: int
    ) -> CrossEntropyResult:
        """With ``tilt: cross-entropy``: the fit toward ``miss`` (cached: the same bits each
        call), its pilot seeds ``run_seeds(entropy, pilot_runs, stage)``."""
        return missed_detection_tilt(monitor, miss, runs=self.pilot_runs, entropy=entropy)

    def tilt_for(
        self, frames: int, rate_hz: float, monitor: SensorMonitorConfig,
        miss: SensorMiss | None = None, entropy: int = 0,
    ) -> Tilt | SignatureTilt:  # fmt: skip
        """The tilt of a run of ``frames`` frames at ``rate_hz`` of a system whose sensor
        monitor is ``monitor`` (with ``tilt: cross-entropy``, toward the missed detection
        ``miss``, its pilot runs seeded by ``entropy``)."""
        if self.tilt == "signature":
            return SignatureTilt.for_monitor(monitor, frames, defensive=self.defensive)
        if self.tilt == "cross-entropy":
            if miss is None:
                raise ConfigError("tilt: cross-entropy needs the case's sensor fault")
            t = self.fit(monitor, miss, entropy).tilt
            return t.defensive(self.defensive) if self.defensive > 0.0 else t
        w = max(1, round(self.window * rate_hz))
        if w > frames:
            raise ConfigError(
                f"window: expected at most the run's {frames / rate_hz:g} s, got {self.window:g} s"
            )
        k0 = frames - w if self.start is None else round(self.start * rate_hz)
        if k0 + w > frames:
            raise ConfigError(
                f"start: expected the {self.window:g} s window to end within the run's "
                f"{frames / rate_hz:g} s, got a start at {self.start:g} s"
            )
        shift = [self.shift if s in self.sensors else 0.0 for s in (1, 2, 3)]
        t = Tilt.shift_over(k0, k0 + w, shift)
        if self.mirrored:
            t = t.mirrored()
        return t.defensive(self.defensive) if self.defensive > 0.0 else t
