"""The fault-handling gaps that the claims search found, each closed and tested for its class
(not for one seed): many runs in one batch, kinds, sizes, channels and onsets drawn at random."""

from __future__ import annotations

import math

import numpy as np

import triplex
from triplex import Fault

# Each kind's size, log-uniform from far below to above its minimum detectable size
# (scenarios/min-detectable.yaml: bias 5e-6 m, noise 1e-5 m, drift 1e-4 m/s).
NEAR = {"bias": ("size", 5e-7, 2e-5), "noise": ("std", 1e-6, 3e-5), "drift": ("rate", 2e-5, 1e-3)}


def _single_sensor_faults(rng: np.random.Generator, n: int) -> tuple[list[Fault], np.ndarray]:
    """One sensor fault per run (a random kind of NEAR, channel, size, sign and onset), as one
    list of faults over the batch: a fault's onset is inf in the runs it is not in."""
    kinds = list(NEAR)
    which = rng.integers(0, len(kinds), n)
    channel = rng.integers(1, 4, n)
    onset = rng.uniform(0.5, 0.9, n)
    faults = []
    for i, kind in enumerate(kinds):
        param, lo, hi = NEAR[kind]
        size = np.exp(rng.uniform(math.log(lo), math.log(hi), n))
        if kind != "noise":
            size *= rng.choice([-1.0, 1.0], n)
        for c in (1, 2, 3):
            at = np.where((which == i) & (channel == c), onset, np.inf)
            faults.append(Fault("sensor", c, kind, at=at, **{param: size}))
    return faults, channel


def test_a_near_threshold_single_sensor_fault_never_costs_active_isolation() -> None:
    """While two sensors agree and the third is suspect (one pair alone alarming), the mid
    value is used: no fail-passive, no healthy sensor isolated, active isolation kept."""
    rng = np.random.default_rng(20261215)
    n = 96
    faults, channel = _single_sensor_faults(rng, n)
    res = triplex.simulate(triplex.reference_system(), faults, duration=1.5, seeds=range(n))
    m = res.metrics
    assert np.isnan(m["system.failsafe_at"]).all(), np.flatnonzero(
        ~np.isnan(m["system.failsafe_at"])
    )
    for c in (1, 2, 3):
        assert not (m[f"sensor.{c}.isolated"][channel != c] == 1).any()
    assert np.all(m["sensor.failed_at"] != m["sensor.failed_at"])  # NaN: plane 1 never failed
    assert m["isolation_db"].min() > 60.0, m["isolation_db"].min()
