"""Two sensor faults the thorough matrix (``triplex claims --thorough --seed 2026``) found
failing plane 1 (FAILED, the system fail-passive within 2-12 ms of the second fault), replayed
from their examples: each now ends with exactly the two faulty sensors isolated, ``SIMPLEX``
on the healthy one, never fail-passive (:mod:`triplex.sensors._monitor_kernels`)."""

from __future__ import annotations

import math

import pytest

from triplex.claims.search import run_examples
from triplex.claims.space import OMEGA_B, DisturbanceCase, Example, FaultCase
from triplex.sensors.monitor import SensorStatus

CASES = {
    # a 19 um bias isolated by comparison, then a 1.37 mm bias 207 ms later: the healthy sensor
    # left, at a peak of Delta, repeated its ADC word 3 samples and was waited for as "flat"
    # while the bias drove the loop; its residual alarmed 4 samples later (model over flat)
    "bias then a large bias": Example(
        (
            FaultCase("sensor", 2, "bias", at=0.399, params=(("size", -1.9238226378906714e-05),)),
            FaultCase("sensor", 1, "bias", at=0.606, params=(("size", 0.0013733064285978273),)),
        ),
        DisturbanceCase(
            amplitude=639.6860613946006,
            speed=135.28623567658872 / OMEGA_B,
            phase=1.3934579638649423,
            second=233.33655127942458,
        ),
        3135698509210327619,
    ),
    # a zero and a 1.6 mm bias at the same sample: the mid value of the three was the zero,
    # the loop ran on it until its flat line 10 ms later (the model's quiet one used alone)
    "zero and bias at the same sample": Example(
        (
            FaultCase("sensor", 3, "zero", at=0.358),
            FaultCase("sensor", 1, "bias", at=0.358, params=(("size", -0.0016350618597872854),)),
        ),
        DisturbanceCase(
            amplitude=565.4755279960337,
            speed=135.5724366005496 / OMEGA_B,
            phase=4.83381252011686,
            second=71.15410634631559,
        ),
        1369236458678004347,
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_two_sensor_faults_end_simplex_on_the_healthy_one(name: str) -> None:
    ex = CASES[name]
    ((m, violation),) = run_examples([ex], duration=1.1)
    assert violation is None
    faulty = {f.channel for f in ex.faults}
    assert {c for c in (1, 2, 3) if m[f"sensor.{c}.isolated"] == 1.0} == faulty
    assert m["sensor.status"] == SensorStatus.SIMPLEX
    assert math.isnan(m["sensor.failed_at"]) and math.isnan(m["system.failsafe_at"])
    assert all(math.isnan(m[f"channel.{c}.failsafe_at"]) for c in (1, 2, 3))
