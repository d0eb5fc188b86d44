"""Byzantine (asymmetric) sensor faults: what the paper's scheme catches and what it cannot.

Each channel runs its own sensor monitor on the three sensor words it receives. An
``asymmetric`` fault makes one sensor's channel send a different word to each receiver (here
20 LSB = 49 um, about 10 sigma of one sensor, to some receivers and the true word to the
others). Plane 1 has no exchange of the monitors' decisions, so the channels can disagree on
which sensor is isolated, and nothing downstream sees it: the controller plane votes gain words
and the servo lanes take the mid value of the commands, both of which mask one channel that
differs. With three channels, comparison alone cannot settle such a disagreement (agreement
despite one arbitrarily faulty source needs four, Lamport-Shostak-Pease); these tests state what
happens in each case, including the one where a later genuine fault leaves one channel
fail-passive without any plane flagging it (a fault that moves with the signal: a zero-output
sensor fails its own flat-line check, and the channel carries on, SIMPLEX).
"""

from __future__ import annotations

import numpy as np
import pytest

from faults import Fault
from triplex.sensors.monitor import SensorStatus
from triplex.system import SimulationResult, reference_system, simulate

AT = 1.0
SCENARIOS: list[list[tuple[int, str, float, dict[str, float]]]] = [
    [(1, "asymmetric", AT, {"to3": 20})],  # A: one receiver sees the offset
    [(1, "asymmetric", AT, {"to2": 20, "to3": -20})],  # B: two receivers, opposite offsets
    [(1, "asymmetric", AT, {"to2": 20}), (2, "bias", 1.5, {"size": 1e-4})],  # C: then a bias
    [(1, "asymmetric", AT, {"to3": 2})],  # D: 2 LSB (about 1 sigma) to one receiver
    [(1, "bias", AT, {"size": 20 * 2.44140625e-6})],  # E: the same 20 LSB, symmetric
    # F: C, then channel 3 is killed; G: the same kill alone.
    [(1, "asymmetric", AT, {"to2": 20}), (2, "bias", 1.5, {"size": 1e-4}), (3, "kill", 1.8, {})],
    [(3, "kill", 1.8, {})],
    [(1, "asymmetric", AT, {"to2": 20}), (2, "zero", 1.5, {})],  # H: C with a zero output
]


@pytest.fixture(scope="module")
def byz() -> SimulationResult:
    n = len(SCENARIOS)
    faults = []
    for i, sc in enumerate(SCENARIOS):
        for ch, kind, t, params in sc:
            at = np.full(n, np.inf)
            at[i] = t
            plane = "channel" if kind == "kill" else "sensor"
            faults.append(Fault(plane, ch, kind, at=at, **params))
    return simulate(reference_system(), faults, duration=2.6, seeds=range(n))


def _status(m: dict[str, float], key: str) -> SensorStatus:
    return SensorStatus(int(m[key]))


def _nothing_flagged_downstream(m: dict[str, float]) -> None:
    for p in ("controller", "actuator"):
        for c in (1, 2, 3):
            assert np.isnan(m[f"{p}.{c}.detected_at"]), (p, c)
            assert m[f"{p}.{c}.isolated"] == 0


def test_one_receiver_isolates_alone_and_nothing_downstream_sees_it(byz: SimulationResult) -> None:
    m = byz.run(0)
    # Channel 3 isolates sensor 1 at once; channels 1 and 2 keep it.
    assert _status(m, "channel.3.sensor_status") is SensorStatus.ONE_ISOLATED
    assert _status(m, "channel.1.sensor_status") is SensorStatus.ALL_GOOD
    assert _status(m, "channel.2.sensor_status") is SensorStatus.ALL_GOOD
    assert m["sensor.1.isolated_by"] == 1
    assert m["sensor.disagreement_at"] == AT
    # Plane 1's majority keeps sensor 1: the plane's metrics show no isolation at all.
    assert m["sensor.1.isolated"] == 0 and np.isnan(m["sensor.1.detected_at"])
    assert _status(m, "sensor.status") is SensorStatus.ALL_GOOD
    assert _status(m, "sensor.worst_status") is SensorStatus.ONE_ISOLATED
    # Masked: channel 3 selects the mean of sensors 2 and 3, the others the mid value; the
    # gain words and the commands agree within the voter's and the lanes' tolerances.
    _nothing_flagged_downstream(m)
    assert m["isolation_db"] > 90.0  # over the last 0.5 s


def test_two_receivers_isolate_and_the_majority_follows_them(byz: SimulationResult) -> None:
    m = byz.run(1)
    assert m["sensor.1.isolated_by"] == 2
    assert m["sensor.1.isolated"] == 1 and m["sensor.1.isolated_at"] == AT
    assert _status(m, "channel.1.sensor_status") is SensorStatus.ALL_GOOD  # still disagrees
    assert m["sensor.disagreement_at"] == AT
    _nothing_flagged_downstream(m)
    assert m["isolation_db"] > 90.0  # over the last 0.5 s


def test_a_second_fault_after_a_byzantine_one_leaves_one_channel_fail_passive_unseen(
    byz: SimulationResult,
) -> None:
    m = byz.run(2)
    # Channel 2 had isolated sensor 1 (the offset was sent to it only); when sensor 2 fails (a
    # bias: its word still moves, no in-lane check sees it) it has no good pair left: FAILED,
    # fail-passive, commands zero force from then on.
    assert _status(m, "channel.2.sensor_status") is SensorStatus.FAILED
    # not before 1.5 s + 4 samples (failed_persistence = 4 exceeding samples of the remaining
    # pair, the fail-passive one sample later), and with the analytical check not before both
    # residuals alarm (sensor 2's alone first: it is out of use meanwhile), so within
    # analytical_wait (200 samples) of the onset at the latest
    assert 1.502 <= m["channel.2.failsafe_at"] < 1.5 + 200 * 5e-4
    # Channels 1 and 3 isolate sensor 2 and carry on: the plane's majority.
    assert _status(m, "channel.1.sensor_status") is SensorStatus.ONE_ISOLATED
    assert _status(m, "channel.3.sensor_status") is SensorStatus.ONE_ISOLATED
    assert m["sensor.2.isolated"] == 1 and m["sensor.2.isolated_by"] == 2
    assert np.isnan(m["system.failsafe_at"])
    # The lanes' mid value masks the zero command: isolation stays active...
    assert m["isolation_db"] > 85.0
    # ...but no plane flags channel 2's lost control authority. Only the recorder sees it.
    _nothing_flagged_downstream(m)


def test_after_the_unseen_loss_one_more_channel_fault_costs_the_isolation(
    byz: SimulationResult,
) -> None:
    # The same kill of channel 3: alone, the other two carry on (70.6 dB measured). After the
    # Byzantine fault and the second sensor fault, channel 1 is left with sensor 2 isolated
    # and sensor 3 reading 0x000: the remaining pair disagrees, sensor 3 is out of range since
    # it began to, and fails its range check 30 samples on (1.8 s + 29 samples): channel 1
    # carries on alone on sensor 1 (SIMPLEX), right. But it is the last channel commanding
    # force, and with channel 3's command missing the servo lanes no longer mask channel 2's
    # unseen zero: the isolation is passive, and the system's fail-passive flag (two channels
    # that are up, fail-passive) stays down. Plane 1's status (the worse of the two channels
    # up: channel 2's FAILED) is what says it.
    after, alone = byz.run(5), byz.run(6)
    assert np.isnan(alone["system.failsafe_at"]) and alone["isolation_db"] > 65.0
    assert _status(after, "channel.1.sensor_status") is SensorStatus.SIMPLEX
    assert after["sensor.3.isolated_by"] == 1 and after["sensor.2.isolated_by"] == 1
    assert np.isnan(after["channel.1.failsafe_at"])
    assert 1.502 <= after["channel.2.failsafe_at"] < 1.5 + 200 * 5e-4  # as in run 2
    assert np.isnan(after["system.failsafe_at"])
    assert _status(after, "sensor.status") is SensorStatus.FAILED
    assert after["sensor.failed_at"] == 1.8
    # the lanes select among the two words that arrive: the mean of channel 1's command and
    # channel 2's zero, half the force (it was passive, the mid value of 0, 0 and the command):
    # still far below the 40 dB the claims ask for, and only plane 1's status says so
    assert 10.0 < after["isolation_db"] < 30.0


def test_a_zero_output_second_fault_is_located_by_the_flat_line_check(
    byz: SimulationResult,
) -> None:
    # C with sensor 2 reading zero: channel 2's remaining pair disagrees, sensor 2's word stops
    # changing and fails its flat-line check 20 samples on; channel 2 carries on alone on
    # sensor 3 (SIMPLEX): no channel is lost, seen or unseen.
    m = byz.run(7)
    assert _status(m, "channel.2.sensor_status") is SensorStatus.SIMPLEX
    assert _status(m, "channel.1.sensor_status") is SensorStatus.ONE_ISOLATED
    assert _status(m, "channel.3.sensor_status") is SensorStatus.ONE_ISOLATED
    assert m["sensor.2.isolated_by"] == 3 and m["sensor.2.isolated_at"] == 1.5
    assert all(np.isnan(m[f"channel.{c}.failsafe_at"]) for c in (1, 2, 3))
    assert m["isolation_db"] > 85.0
    _nothing_flagged_downstream(m)


def test_an_offset_of_one_sigma_to_one_receiver_is_isolated_by_it_later(
    byz: SimulationResult,
) -> None:
    m = byz.run(3)
    assert m["sensor.1.isolated_by"] == 1
    assert AT < m["sensor.disagreement_at"] < AT + 0.2  # the GLR integrates a small bias
    assert m["sensor.1.isolated"] == 0
    _nothing_flagged_downstream(m)


def test_the_same_offset_sent_to_everyone_is_isolated_by_everyone(byz: SimulationResult) -> None:
    m = byz.run(4)
    assert m["sensor.1.isolated_by"] == 3
    assert m["sensor.1.isolated_at"] == AT
    assert np.isnan(m["sensor.disagreement_at"])
    assert _status(m, "sensor.status") is SensorStatus.ONE_ISOLATED
