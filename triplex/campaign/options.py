"""How a campaign's summary states its figures: confidence level, sidedness, detectability.

:class:`SummaryOptions` is the ``summary:`` block of a campaign file (checked at the YAML edge by
:mod:`triplex.campaign.schema`) as a frozen dataclass; :func:`triplex.campaign.summary.summarize`
reads it from :attr:`triplex.campaign.plan.Plan.summary`. The defaults reproduce what a campaign
without the block has always given: exact two-sided 95 % intervals, and a size called detectable
when the lower end of that interval on P(detect) is at least 0.9.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from triplex.errors import ConfigError

__all__ = ["SIDES", "SummaryOptions"]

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
