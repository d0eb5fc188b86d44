"""``Simulation``: the system advanced frame by frame, with the caller's own recorders."""

from __future__ import annotations

import numpy as np
import pytest

from faults import Fault
from triplex.errors import ConfigError
from triplex.system import Simulation, SimulationError, reference_system, simulate
from triplex.system.recorders import Frame

FAULTS = [Fault("sensor", 2, "bias", at=0.02, size=5e-5)]


class _Count:
    def __init__(self) -> None:
        self.frames: list[int] = []
        self.isolated_seen: list[bool] = []

    def record(self, frame: Frame) -> None:
        self.frames.append(frame.k)
        self.isolated_seen.append(bool(frame.channels.sensor_isolated[0, :, 1].all()))


def test_stepping_gives_the_numbers_of_simulate_and_feeds_own_recorders() -> None:
    mine = _Count()
    with Simulation(
        reference_system(), FAULTS, duration=0.05, seeds=[4, 5], traces=True, recorders=[mine]
    ) as sim:
        first = sim.step()
        assert (sim.k, sim.t, first.k) == (1, sim.dt, 0)
        sim.run()
        assert sim.done
        stepped = sim.result()
    whole = simulate(reference_system(), FAULTS, duration=0.05, seeds=[4, 5], traces=True)
    for k, v in whole.metrics.items():
        assert np.array_equal(v, stepped.metrics[k], equal_nan=True), k
    for k, v in whole.traces.items():
        assert np.array_equal(v, stepped.traces[k]), k
    assert mine.frames == list(range(100))
    # Every channel's own monitor isolates sensor 2 in the frame the metrics give, and it
    # latches.
    k_iso = round(whole.metrics["sensor.2.isolated_at"][0] / sim.dt)
    assert 40 <= k_iso <= 45
    assert mine.isolated_seen.index(True) == k_iso and all(mine.isolated_seen[k_iso:])


def test_a_simulation_refuses_what_it_cannot_do() -> None:
    sim = Simulation(reference_system(), duration=0.001, seeds=[1])
    with pytest.raises(SimulationError, match="2 of 2 frames are still to run"):
        sim.result()
    sim.run()
    with pytest.raises(SimulationError, match="all 2 frames have been run"):
        sim.step()
    sim.result()
    with pytest.raises(SimulationError, match="closed"):
        sim.step()
    with pytest.raises(ConfigError, match=r"recorders\[0\]: expected an object with record"):
        Simulation(reference_system(), duration=0.01, recorders=[object()])  # type: ignore[list-item]
