"""Byzantine (asymmetric) sensor faults: what signed messages settle, and what the paper's
scheme alone could not.

Each channel runs its own sensor monitor on the three sensor words it receives. An
``asymmetric`` fault makes one sensor's channel send a different word to each receiver (here
20 LSB = 49 um, about 10 sigma of one sensor, to some receivers and the true word to the
others).

**With the agreement** (the default, ``SystemConfig.agreement``: signed messages, SM(1),
:mod:`triplex.system.agreement`), every channel relays the signed words it received; the copies
of a two-faced sender's word differ, and each channel holds the same copies, so all three prove
it faulty in its onset frame and isolate its sensor: the same verdict, the same frame, even at
2 LSB (about 1 sigma); downstream nothing is ever flagged. A genuine second sensor fault is then
plane 1's second fault (the analytical sensor locates it), and a channel lost after that is the
third fault of plane 1: the system says so (fail-passive, ``FAILED``), never silently.

**Without it** (``agreement=False``, the paper's oral exchange), the channels can disagree on
which sensor is isolated and nothing downstream sees it: with three channels, comparison alone
cannot settle such a disagreement (agreement despite one arbitrarily faulty source needs four
with oral messages, Lamport-Shostak-Pease); the ``oral`` tests state what happens then,
including a later genuine fault leaving one channel fail-passive without any plane flagging it.
"""

from __future__ import annotations

import dataclasses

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


def _scenarios(agreement: bool) -> SimulationResult:
    n = len(SCENARIOS)
    faults = []
    for i, sc in enumerate(SCENARIOS):
        for ch, kind, t, params in sc:
            at = np.full(n, np.inf)
            at[i] = t
            plane = "channel" if kind == "kill" else "sensor"
            faults.append(Fault(plane, ch, kind, at=at, **params))
    system = dataclasses.replace(reference_system(), agreement=agreement)
    return simulate(system, faults, duration=2.6, seeds=range(n))


@pytest.fixture(scope="module")
def byz() -> SimulationResult:
    """The paper's oral exchange (no agreement)."""
    return _scenarios(agreement=False)


@pytest.fixture(scope="module")
def signed() -> SimulationResult:
    """The reference system: signed sensor words, SM(1)."""
    return _scenarios(agreement=True)


def _status(m: dict[str, float], key: str) -> SensorStatus:
    return SensorStatus(int(m[key]))


def _nothing_flagged_downstream(m: dict[str, float]) -> None:
    for p in ("controller", "actuator"):
        for c in (1, 2, 3):
            assert np.isnan(m[f"{p}.{c}.detected_at"]), (p, c)
            assert m[f"{p}.{c}.isolated"] == 0


@pytest.mark.slow  # the paper's oral exchange: about 15 s (its own fixture)
def test_oral_one_receiver_isolates_alone_and_nothing_downstream_sees_it(
    byz: SimulationResult,
) -> None:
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


@pytest.mark.slow  # the paper's oral exchange: about 15 s (its own fixture)
def test_oral_two_receivers_isolate_and_the_majority_follows_them(byz: SimulationResult) -> None:
    m = byz.run(1)
    assert m["sensor.1.isolated_by"] == 2
    assert m["sensor.1.isolated"] == 1 and m["sensor.1.isolated_at"] == AT
    assert _status(m, "channel.1.sensor_status") is SensorStatus.ALL_GOOD  # still disagrees
    assert m["sensor.disagreement_at"] == AT
    _nothing_flagged_downstream(m)
    assert m["isolation_db"] > 90.0  # over the last 0.5 s


@pytest.mark.slow  # the paper's oral exchange: about 15 s (its own fixture)
def test_oral_a_second_fault_after_a_byzantine_one_leaves_one_channel_fail_passive_unseen(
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


@pytest.mark.slow  # the paper's oral exchange: about 15 s (its own fixture)
def test_oral_after_the_unseen_loss_one_more_channel_fault_costs_the_isolation(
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


@pytest.mark.slow  # the paper's oral exchange: about 15 s (its own fixture)
def test_oral_a_zero_output_second_fault_is_located_by_the_flat_line_check(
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


@pytest.mark.slow  # the paper's oral exchange: about 15 s (its own fixture)
def test_oral_an_offset_of_one_sigma_to_one_receiver_is_isolated_by_it_later(
    byz: SimulationResult,
) -> None:
    m = byz.run(3)
    assert m["sensor.1.isolated_by"] == 1
    assert AT < m["sensor.disagreement_at"] < AT + 0.2  # the GLR integrates a small bias
    assert m["sensor.1.isolated"] == 0
    _nothing_flagged_downstream(m)


@pytest.mark.slow  # the paper's oral exchange: about 15 s (its own fixture)
def test_oral_the_same_offset_sent_to_everyone_is_isolated_by_everyone(
    byz: SimulationResult,
) -> None:
    m = byz.run(4)
    assert m["sensor.1.isolated_by"] == 3
    assert m["sensor.1.isolated_at"] == AT
    assert np.isnan(m["sensor.disagreement_at"])
    assert _status(m, "sensor.status") is SensorStatus.ONE_ISOLATED


# -- with the agreement (signed messages, SM(1)) --------------------------------------------


@pytest.mark.parametrize("run", [0, 1, 3])
def test_every_channel_proves_the_sender_in_its_onset_frame_and_isolates_it(
    signed: SimulationResult, run: int
) -> None:
    # one receiver, two receivers with opposite offsets, and 2 LSB (about 1 sigma) to one
    m = signed.run(run)
    assert m["sensor.1.proven_at"] == AT and m["sensor.1.proven_by"] == 3
    assert m["sensor.proof_split_frames"] == 0
    assert m["sensor.1.isolated_by"] == 3 and m["sensor.1.isolated_at"] == AT
    assert np.isnan(m["sensor.disagreement_at"])  # the channels never disagree
    for c in (1, 2, 3):
        assert _status(m, f"channel.{c}.sensor_status") is SensorStatus.ONE_ISOLATED
    _nothing_flagged_downstream(m)
    assert m["isolation_db"] > 90.0


def test_a_second_sensor_fault_after_a_proven_sender_is_plane_ones_second_fault(
    signed: SimulationResult,
) -> None:
    # C and H: every channel isolated sensor 1 at 1.0 s; the bias (or the zero) of sensor 2
    # at 1.5 s is then the second fault of plane 1, located by the analytical sensor (or the
    # flat-line check): every channel SIMPLEX on sensor 3, none fail-passive
    for run in (2, 7):
        m = signed.run(run)
        assert m["sensor.2.isolated_by"] == 3 and m["sensor.2.isolated_at"] >= 1.5
        for c in (1, 2, 3):
            assert _status(m, f"channel.{c}.sensor_status") is SensorStatus.SIMPLEX
            assert np.isnan(m[f"channel.{c}.failsafe_at"])
        _nothing_flagged_downstream(m)
        assert m["isolation_db"] > 85.0


def test_a_channel_lost_after_that_is_a_third_fault_and_says_so(
    signed: SimulationResult,
) -> None:
    # F: sensor 1 proven, sensor 2 biased, then channel 3 killed: its sensor word reads 0x000,
    # the third sensor lost. Plane 1 says FAILED and the system goes fail-passive: explicit
    # (without the agreement the same run lost its isolation with the system flag down)
    m = signed.run(5)
    assert _status(m, "sensor.status") is SensorStatus.FAILED
    assert m["system.failsafe_at"] >= 1.8
    assert m["isolation_db"] < 20.0
    assert m["sensor.1.proven_by"] == 3  # proven while channel 3 was still up


def test_the_same_offset_sent_to_everyone_proves_nothing(signed: SimulationResult) -> None:
    m = signed.run(4)  # E: a sensor fault, not a Byzantine one: the monitors locate it
    assert np.isnan(m["sensor.1.proven_at"]) and m["sensor.1.proven_by"] == 0
    assert m["sensor.1.isolated_by"] == 3 and m["sensor.1.isolated_at"] == AT
