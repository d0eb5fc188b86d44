"""The cost estimate of a campaign (``--dry-run``): counts exact, the time and memory models as
documented, and a batch past the memory limit refused in one line at the file's ``sweep:``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from triplex.campaign import estimate as est
from triplex.campaign.plan import Plan, plan_from_text
from triplex.errors import ScenarioError

TEXT = """\
name: est
duration: 0.5
faults:
  - {plane: sensor, channel: 2, kind: bias, at: 0.2, size: 5.0e-5}
sweep:
  seeds: 10
  grid:
    faults.0.size: [5.0e-5, 1.0e-4, 2.0e-4]
    duration: [0.5, 1.0]
"""


def _plan(text: str = TEXT) -> Plan:
    return plan_from_text(text, "c.yaml")


def test_counts_are_exact_and_time_follows_the_documented_rate() -> None:
    plan = _plan()
    e = est.estimate(plan, workers=1, batch_size=7)
    assert (e.cases, e.runs) == (6, 60)
    # 3 sizes x 10 seeds at 0.5 s (1000 steps) and at 1.0 s (2000 steps)
    assert (
        e.run_steps
        == 30 * 1000 + 30 * 2000
        == sum(plan.seeds * plan.steps(c) for c in range(len(plan.cases)))
    )
    # two groups (one per duration) of 30 runs: ceil(30 / 7) = 5 batches each, each batch
    # T * (FRAME_SECONDS + B * RUN_STEP_SECONDS)
    assert e.batches == 10 and e.batch_size == 7
    per_group = [
        steps * (5 * est.FRAME_SECONDS + 30 * est.RUN_STEP_SECONDS) for steps in (1000, 2000)
    ]
    assert e.seconds_per_core == pytest.approx(sum(per_group), rel=1e-12)
    assert e.seconds == e.seconds_per_core  # one worker
    two = est.estimate(plan, workers=2, batch_size=7)
    assert two.seconds == e.seconds_per_core / 2
    # more workers than batches: 10 work, and none can beat its own longest batch
    assert e.seconds_per_core / 10 < est.batch_seconds(7, 2000)
    many = est.estimate(plan, workers=64, batch_size=7)
    assert many.seconds == est.batch_seconds(7, 2000)
    # the largest batch is 7 runs of the 2000-step cases
    assert e.peak_bytes == est.batch_bytes(7, 2000)


def test_the_default_batch_is_the_runners_rule_capped_by_memory() -> None:
    plan = _plan()
    assert est.default_batch_size(plan, workers=1) == 60  # 60 runs: all in one batch
    assert est.default_batch_size(plan, workers=2) == 30
    assert est.default_batch_size(plan, workers=60) == 8  # at least 8
    big = _plan(TEXT.replace("seeds: 10", "seeds: 1000"))
    assert est.default_batch_size(big, workers=1) == est.DEFAULT_BATCH
    long = _plan(TEXT.replace("seeds: 10", "seeds: 1000").replace("[0.5, 1.0]", "[3600.0]"))
    fit = est.largest_batch(long.steps(0))
    assert 1 <= fit < est.DEFAULT_BATCH
    assert est.default_batch_size(long, workers=1) == fit
    assert est.estimate(long).fits


@pytest.mark.parametrize("steps", [1000, 7_200_000])
def test_largest_batch_is_the_last_that_fits(steps: int) -> None:
    b = est.largest_batch(steps)
    assert est.batch_bytes(b, steps) <= est.MEMORY_LIMIT < est.batch_bytes(b + 1, steps)
    # at, just below and just above a limit set to exactly b runs
    limit = est.batch_bytes(b, steps)
    assert est.largest_batch(steps, limit) == b
    assert est.largest_batch(steps, limit - 1) == b - 1
    assert est.largest_batch(steps, limit + 1) == b


def test_a_batch_past_the_memory_limit_is_refused_in_one_line() -> None:
    plan = _plan(TEXT.replace("seeds: 10", "seeds: 1000").replace("[0.5, 1.0]", "[3600.0]"))
    fit = est.largest_batch(plan.steps(0))
    ok = est.estimate(plan, batch_size=fit)
    assert ok.peak_bytes <= est.MEMORY_LIMIT
    est.check_fits(plan, ok)  # at the largest batch that fits: accepted
    over = est.estimate(plan, batch_size=fit + 1)
    assert over.peak_bytes > est.MEMORY_LIMIT and not over.fits
    with pytest.raises(ScenarioError) as info:
        est.check_fits(plan, over)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith("c.yaml:5: 3,000 runs in batches of ")
    assert f"use a batch size of at most {fit}" in msg


def test_format_estimate_names_every_figure() -> None:
    e = est.estimate(_plan(), workers=2, batch_size=7)
    text = est.format_estimate(e)
    assert "cases:      6" in text
    assert "runs:       60 in 10 batches of at most 7" in text
    assert "run-steps:  90,000" in text
    assert "on 2 cores" in text and "peak per worker" in text
    assert f"{est.RUN_STEPS_PER_S:,.0f} run-steps/s per core" in text
    assert est.format_estimate(est.estimate(_plan(), batch_size=1)).count("more than") == 0
    assert len(text.splitlines()) == 6


def test_bad_workers_or_batch_size_are_refused() -> None:
    plan = _plan()
    with pytest.raises(ScenarioError, match="workers: expected an integer >= 1, got 0"):
        est.estimate(plan, workers=0)
    with pytest.raises(ScenarioError, match="batch size: expected an integer >= 1, got 0"):
        est.estimate(plan, batch_size=0)
    assert est.estimate(plan, workers=1, batch_size=1).batches == 60
    assert math.isfinite(est.estimate(plan, batch_size=1).seconds)


def test_durations_read_in_their_unit_and_a_tiny_one_is_not_zero() -> None:
    from triplex.campaign.estimate import duration_text

    assert duration_text(np.nextafter(0.1, 0.0)) == "under 0.1 s"
    assert duration_text(0.1) == "0.1 s"
    assert duration_text(np.nextafter(60.0, 0.0)) == "60.0 s"
    assert duration_text(60.0) == "1.0 min"
    assert duration_text(3600.0) == "1.0 h"
    assert duration_text(86400.0) == "1.0 days"
