"""The engines: three OS processes give the bits of the batched engine; process faults.

The process engine runs each channel in a spawned interpreter that exchanges only framed
12-bit words; the batched engine stacks the three channels in this process and emulates the
channel faults at the ports. Every fault kind of every plane, on every channel, must give the
same metrics and traces in both.
"""

from __future__ import annotations

import dataclasses
import functools
import multiprocessing as mp
import os
import time

import numpy as np
import pytest

from faults import REFERENCE_SIZES, Fault, FaultError
from triplex.actuators.servovalve import ServoStatus
from triplex.errors import ConfigError, ThresholdError
from triplex.processors.voting import VoterStatus
from triplex.sensors.monitor import SensorStatus
from triplex.system import SimulationResult, reference_system, simulate
from triplex.system import simulation as simulate_module
from triplex.system.compiled_channel import CompiledChannel
from triplex.system.processes import EngineError, EngineWarning, ProcessChannels

# Identification from 20 ms on, so that short runs exercise the processors' gain words too.
SYSTEM = dataclasses.replace(reference_system(), identify_after=0.02)
DT = SYSTEM.loop.controller.dt
ONSET = 0.1
DURATION = 0.3


def _same(a: SimulationResult, b: SimulationResult) -> None:
    assert a.metrics.keys() == b.metrics.keys()
    for k, v in a.metrics.items():
        assert np.array_equal(v, b.metrics[k], equal_nan=True), k
    # Only the batched engine has the sensor readings and the monitors' statistics: the
    # channels in processes send their words alone (triplex.system.engines.ChannelBank).
    only_batched = {"sensors", "pair_statistic"}
    assert a.traces.keys() - b.traces.keys() <= only_batched
    assert b.traces.keys() - a.traces.keys() <= only_batched
    assert a.traces.keys() - only_batched == b.traces.keys() - only_batched
    for k in a.traces.keys() & b.traces.keys():
        assert np.array_equal(a.traces[k], b.traces[k]), k


def _one_per_run(specs: list[tuple[str, int, str, float, dict[str, float]]]) -> list[Fault]:
    """One fault per run (the others never happen in that run), plus one fault-free run."""
    n = len(specs) + 1
    out = []
    for i, (plane, ch, kind, at, params) in enumerate(specs):
        t = np.full(n, np.inf)
        t[i] = at
        out.append(Fault(plane, ch, kind, at=t, **params))
    return out


def _both(faults: list[Fault], n: int, **kw: float) -> tuple[SimulationResult, SimulationResult]:
    args = {"duration": DURATION, "seeds": range(100, 100 + n), "traces": True, **kw}
    batched = simulate(SYSTEM, faults, **args)  # type: ignore[arg-type]
    procs = simulate(SYSTEM, faults, engine="processes", **args)  # type: ignore[arg-type]
    return batched, procs


ASYMMETRIC = [
    ("sensor", 1, "asymmetric", ONSET, {"to3": 20}),
    ("sensor", 2, "asymmetric", ONSET, {"to1": 20, "to3": -20}),
    ("sensor", 3, "asymmetric", ONSET, {"to1": 2, "to2": -3, "to3": 40}),
]


def test_every_fault_kind_gives_the_same_bits_in_both_engines() -> None:
    """Every reference fault on every channel, a garbled burst on each channel, and a
    two-faced sensor word of each sensor (each channel runs its own monitor on the words it
    received), one per run, and a fault-free run."""
    specs = []
    for (plane, kind), params in REFERENCE_SIZES.items():
        at = 0.05 if (plane, kind) == ("controller", "stuck") else ONSET
        for ch in (1, 2, 3):
            specs.append((plane, ch, kind, at, dict(params)))
    for ch in (1, 2, 3):
        specs.append(("channel", ch, "garble", ONSET, {}))
    specs += ASYMMETRIC
    faults = _one_per_run(specs)
    for i, f in enumerate(faults):  # garble transient: 5 frames
        if f.kind == "garble":
            until = np.full(len(specs) + 1, np.inf)
            until[i] = ONSET + 5 * DT
            faults[i] = Fault("channel", f.channel, "garble", at=f.at, until=until)
    batched, procs = _both(faults, len(specs) + 1)
    _same(batched, procs)
    assert batched.engine == "batched" and procs.engine == "processes"
    assert [p.reason for p in procs.processes] == ["ok", "ok", "ok"]
    assert [p.exit_code for p in procs.processes] == [0, 0, 0]
    assert [p.compiled for p in procs.processes] == [True, True, True]  # the channel's step
    # The faults did act: most kinds are detected within the 0.2 s after their onset.
    det = [
        np.isfinite(batched.metrics[f"{p}.{c}.detected_at"][i])
        for i, (p, c, kind, *_) in enumerate(specs)
        if p != "channel" and kind != "asymmetric"
    ]
    assert sum(det) >= 36, sum(det)
    m = batched.metrics
    assert m["channel.1.omitted_frames"][len(specs) - 6] == 5
    # SM(1): every channel proves each two-faced sender at its onset frame and isolates it
    first = len(specs) - 3
    for i in range(3):
        assert m[f"sensor.{i + 1}.proven_at"][first + i] == ONSET
        assert m[f"sensor.{i + 1}.proven_by"][first + i] == 3
        assert m[f"sensor.{i + 1}.isolated_by"][first + i] == 3
    assert np.isnan(m["sensor.1.proven_at"][-1])  # the fault-free run proves nothing
    assert (m["sensor.proof_split_frames"] == 0).all()


@pytest.mark.slow  # about 11 s (three channel processes)
def test_without_the_agreement_asymmetric_words_still_give_the_same_bits() -> None:
    system = dataclasses.replace(SYSTEM, agreement=False)
    faults = _one_per_run([("sensor", 1, "asymmetric", ONSET, {"to3": 20})])
    args = {"duration": DURATION, "seeds": [100, 101]}
    batched = simulate(system, faults, **args)  # type: ignore[arg-type]
    procs = simulate(system, faults, engine="processes", **args)  # type: ignore[arg-type]
    _same(batched, procs)
    assert batched.metrics["sensor.1.isolated_by"][0] == 1  # only channel 3 isolated it
    assert np.isnan(batched.metrics["sensor.1.proven_at"][0])


def test_a_processor_withholding_stuck_gain_words_gives_the_same_bits_in_both_engines() -> None:
    """Run 0: processor 3's gain words stuck; run 1: processors 1 and 2 stuck at the same
    frame; run 2 fault-free. Each stuck processor withholds its gain frame at the identifier's
    next update (its report's ``gain_withheld``, carried as bytes in the process engine), the
    node isolates it by omission ``voter_persistence`` frames on: the same bits either way.
    The words are stuck at the values the gains already have, so the fault is latent until
    the identifier first adapts: every processor adapts only on a steady ``Delta`` window,
    and from rest the first is at 0.438 s (frame 876), so the runs are 0.5 s."""
    at = [0.07, np.inf, np.inf]
    both = [np.inf, 0.07, np.inf]
    faults = [
        Fault("controller", 3, "stuck", at=at),
        Fault("controller", 1, "stuck", at=both),
        Fault("controller", 2, "stuck", at=both),
    ]
    batched, procs = _both(faults, 3, duration=0.5)
    _same(batched, procs)
    m = batched.metrics
    p = SYSTEM.voter_persistence
    assert m["controller.3.isolated"].tolist() == [1.0, 0.0, 0.0]
    assert m["controller.3.isolated_at"][0] == pytest.approx(
        m["controller.3.detected_at"][0] + (p - 1) * DT, abs=1e-12
    )
    # the first update after the onset: the first steady window from rest, frame 876
    assert m["controller.3.detected_at"][0] == pytest.approx(876 * DT, abs=1e-12)
    assert m["controller.1.isolated"].tolist() == m["controller.2.isolated"].tolist() == [0, 1, 0]
    assert m["controller.status"].tolist() == [
        VoterStatus.DEGRADED,
        VoterStatus.SIMPLEX,
        VoterStatus.NOMINAL,
    ]


@pytest.fixture(scope="module")
def killed() -> tuple[SimulationResult, SimulationResult]:
    return _both([Fault("channel", 2, "kill", at=ONSET)], 2)


def test_a_killed_channel_gives_the_same_bits_in_both_engines(
    killed: tuple[SimulationResult, SimulationResult],
) -> None:
    _same(*killed)


def test_a_killed_channel_process_exits_with_minus_nine(
    killed: tuple[SimulationResult, SimulationResult],
) -> None:
    procs = killed[1].processes
    assert [p.channel for p in procs] == [1, 2, 3]
    assert [p.exit_code for p in procs] == [0, -9, 0]
    assert [p.reason for p in procs] == ["ok", "killed", "ok"]
    assert procs[1].down_at == pytest.approx(ONSET, abs=DT / 2)
    assert procs[0].down_at is None and procs[2].down_at is None
    assert len({p.pid for p in procs}) == 3 and all(p.pid > 0 for p in procs)


def test_a_hung_channel_costs_a_deadline_per_frame_until_dropped() -> None:
    deadline = 0.5
    # Channel 3 hangs; channel 1 has two kill faults (the earlier one counts, in both engines).
    faults = [
        Fault("channel", 3, "hang", at=0.15),
        Fault("channel", 1, "kill", at=0.12),
        Fault("channel", 1, "kill", at=ONSET),
    ]
    batched, procs = _both(faults, 2, deadline=deadline)
    # The hung channel's frames are omissions from the frame it stopped answering: a channel
    # that sends nothing, as the batched engine emulates it (and as a killed one).
    _same(batched, procs)
    one, two, three = procs.processes
    assert (one.reason, one.exit_code) == ("killed", -9)
    assert one.down_at == pytest.approx(ONSET, abs=DT / 2)
    assert batched.metrics["channel.1.down_at"][0] == pytest.approx(ONSET, abs=DT / 2)
    assert (two.reason, two.exit_code, two.missed_frames) == ("ok", 0, 0)
    assert (three.reason, three.exit_code) == ("hung", -9)
    assert three.down_at == pytest.approx(0.15, abs=DT / 2)
    assert three.missed_frames == 3  # dropped after 3 frames in a row
    # It cost one deadline in each of those 3 frames, then nothing (per frame for the 300
    # frames left it would have been 150 s).
    assert 3 * deadline <= procs.timing["frames"] < 3 * deadline + 30.0


def test_a_channel_that_hangs_in_the_last_frame_is_reported_hung() -> None:
    r = simulate(
        SYSTEM, [Fault("channel", 3, "hang", at=0.0095)], duration=0.01, engine="processes",
        deadline=0.3,
    )  # fmt: skip
    three = r.processes[2]
    assert (three.reason, three.missed_frames, three.exit_code) == ("hung", 1, -9)
    assert three.down_at == pytest.approx(0.0095, abs=DT / 2)
    assert r.metrics["channel.3.down_at"][0] == pytest.approx(0.0095, abs=DT / 2)


def _forked(monkeypatch: pytest.MonkeyPatch) -> None:
    """Run the process engine's children with ``fork`` so that they inherit a monkeypatch of
    :class:`CompiledChannel` (the children are then this test's code, which ``spawn`` cannot
    show)."""
    monkeypatch.setattr(
        simulate_module, "ProcessChannels", functools.partial(ProcessChannels, start_method="fork")
    )


def test_an_error_in_a_channel_process_is_one_clear_error_and_leaves_no_process(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    real = CompiledChannel.process  # what a channel process runs (the channel's compiled step)

    def boom(self: CompiledChannel, k: int, *a: object) -> object:
        if self.channel.ids == (1,) and k == 3:
            raise ValueError("boom in frame 3")
        return real(self, k, *a)  # type: ignore[arg-type]

    monkeypatch.setattr(CompiledChannel, "process", boom)
    _forked(monkeypatch)
    with pytest.raises(EngineError) as e:
        simulate(SYSTEM, [], duration=0.01, engine="processes")
    assert str(e.value) == "channel 2 raised: ValueError: boom in frame 3"  # one line
    assert "Traceback" in "".join(e.value.__notes__)  # the child's, kept as a note
    assert mp.active_children() == []


def test_a_channel_process_that_exits_is_dropped_and_the_others_carry_on(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    real = CompiledChannel.command  # what a channel process runs (the channel's compiled step)

    def leave(self: CompiledChannel, k: int, voted: object) -> object:
        if self.channel.ids == (0,) and k == 5:
            os._exit(3)
        return real(self, k, voted)  # type: ignore[arg-type]

    monkeypatch.setattr(CompiledChannel, "command", leave)
    _forked(monkeypatch)
    r = simulate(SYSTEM, [], duration=0.05, engine="processes")
    one, two, three = r.processes
    assert (one.reason, one.exit_code) == ("exited", 3)
    assert one.down_at == pytest.approx(5 * DT, abs=DT / 2)
    assert (two.reason, three.reason) == ("ok", "ok")
    assert r.metrics["channel.1.omitted_frames"][0] == 100 - 5
    assert r.metrics["sensor.1.isolated_at"][0] == pytest.approx(6 * DT, abs=DT / 2)
    assert mp.active_children() == []


def test_a_slow_healthy_channel_misses_one_frame_is_not_dropped_and_is_warned_of(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    real = CompiledChannel.process  # what a channel process runs (the channel's compiled step)

    def slow(self: CompiledChannel, k: int, *a: object) -> object:
        if self.channel.ids == (1,) and k == 4:
            # the deadline is 1 s: late, but answers within the next one (1 s, not 0.3: on a
            # machine loaded 3-fold a healthy frame took over 0.3 s and the count was 2)
            time.sleep(1.5)
        return real(self, k, *a)  # type: ignore[arg-type]

    monkeypatch.setattr(CompiledChannel, "process", slow)
    _forked(monkeypatch)
    with pytest.warns(EngineWarning, match=r"channel 2 .* missed its 1.0 s deadline in 1 frames"):
        r = simulate(SYSTEM, [], duration=0.02, engine="processes", deadline=1.0)
    two = r.processes[1]
    assert (two.reason, two.exit_code, two.missed_frames, two.down_at) == ("ok", 0, 1, None)
    # Its gain and command words of frame 4 were omissions for every receiver.
    assert r.metrics["channel.2.omitted_frames"][0] == 1


@pytest.fixture(scope="module")
def kill_each() -> SimulationResult:
    at = np.full((3, 3), np.inf)
    np.fill_diagonal(at, 1.0)
    faults = [Fault("channel", c + 1, "kill", at=at[c]) for c in range(3)]
    return simulate(reference_system(), faults, duration=2.0, seeds=range(3))


@pytest.mark.parametrize("c", [1, 2, 3])
def test_a_killed_channel_is_isolated_in_every_plane_and_the_others_carry_on(
    kill_each: SimulationResult, c: int
) -> None:
    system = reference_system()
    m = kill_each.run(c - 1)
    at = 1.0
    # Its sensor word reads 0x000 at once; its gain words after the voter's persistence; its
    # servo lane, with no command, after the lane monitor's confirmation time: to the sample.
    assert m[f"sensor.{c}.isolated_at"] == at
    assert m[f"controller.{c}.isolated_at"] == pytest.approx(
        at + (system.voter_persistence - 1) * DT, abs=1e-12
    )
    assert m[f"actuator.{c}.isolated_at"] == pytest.approx(
        at + (system.servo.confirmation_steps - 1) * DT, abs=1e-12
    )
    assert m[f"channel.{c}.down_at"] == at
    assert m[f"channel.{c}.omitted_frames"] == round((2.0 - at) / DT)
    # The planes' response to the channel fault is not a false alarm, in any plane.
    assert all(
        m[f"{p}.{o}.false_alarms"] == 0
        for p in ("sensor", "controller", "actuator")
        for o in (1, 2, 3)
    )
    others = [o for o in (1, 2, 3) if o != c]
    assert all(
        m[f"{p}.{o}.isolated"] == 0 for p in ("sensor", "controller", "actuator") for o in others
    )
    assert SensorStatus(int(m["sensor.status"])) is SensorStatus.ONE_ISOLATED
    assert VoterStatus(int(m["controller.status"])) is VoterStatus.DEGRADED
    assert ServoStatus(int(m["actuator.status"])) is ServoStatus.ONE_LANE_DOWN
    assert np.isnan(m["system.failsafe_at"])
    # The other two keep active isolation (71.4-72.1 dB measured with the lanes selecting among
    # the words that arrived, issue 18; this comment said 75.3-75.7 dB before that change, and
    # 82.4-83.6 dB before an earlier one).
    assert m[f"channel.{c}.kill.isolation_db_after"] > 70.0
    assert m[f"channel.{c}.kill.peak_force_n"] < 100.0


@pytest.mark.parametrize(("frames", "voter_isolates"), [(3, False), (4, True)])
def test_a_garbled_burst_is_isolated_by_the_voter_from_its_persistence_on(
    frames: int, voter_isolates: bool
) -> None:
    # persistence = 4 frames: a burst of 3 garbled frames does not isolate the processor, a
    # burst of 4 does; the sensor word reads 0x000 at once (isolated, latched); the servo lane
    # needs 20 frames without a command, so a short burst leaves it in service.
    assert reference_system().voter_persistence == 4
    at = 0.5
    r = simulate(
        reference_system(),
        [Fault("channel", 1, "garble", at=at, until=at + (frames - 0.5) * DT)],
        duration=0.7,
        seeds=[3],
    )
    m = r.run(0)
    assert m["channel.1.omitted_frames"] == frames
    assert m["sensor.1.isolated_at"] == at
    assert m["controller.1.isolated"] == float(voter_isolates)
    assert m["actuator.1.isolated"] == 0.0
    assert np.isnan(m["channel.1.down_at"])
    assert m["sensor.1.false_alarms"] == 0 and m["controller.1.false_alarms"] == 0


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: simulate(SYSTEM, [], duration=0.01, engine="threads"), ConfigError, "engine"),
        (lambda: simulate(SYSTEM, [], duration=0.01, deadline=0.0), ThresholdError, "deadline"),
        (
            lambda: simulate(
                SYSTEM,
                [Fault("channel", 1, "kill", at=[0.1, 0.2])],
                duration=0.01,
                seeds=[1, 2],
                engine="processes",
            ),
            EngineError,
            "same in every run",
        ),
        (lambda: Fault("channel", 1, "kill", at=0.1, until=0.2), FaultError, "stays down"),
        (lambda: Fault("channel", 4, "garble", at=0.1), FaultError, "channel expected 1, 2 or 3"),
        (lambda: Fault("sensor", 1, "asymmetric", at=0.1, to2=0.5), FaultError, "integer"),
    ],
)
def test_bad_engine_arguments(call: object, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        call()  # type: ignore[operator]


def test_per_run_kill_times_work_in_the_batched_engine() -> None:
    r = simulate(
        SYSTEM, [Fault("channel", 3, "kill", at=[0.05, np.inf])], duration=0.1, seeds=[1, 2]
    )
    assert r.metrics["channel.3.down_at"][0] == 0.05
    assert np.isnan(r.metrics["channel.3.down_at"][1])
    assert r.metrics["channel.3.omitted_frames"].tolist() == [100.0, 0.0]


def test_two_channels_lost_give_the_same_bits_and_the_third_drives_the_actuator() -> None:
    """Channel 1 killed (its process really dies) and channel 2 garbled 20 ms later: the same
    bits in both engines, and channel 3's command word alone drives the actuator (the lanes'
    select over the words that arrived; before, the mid value of two ``0x000`` words and
    channel 3's made the actuator output zero)."""
    faults = [Fault("channel", 1, "kill", at=ONSET), Fault("channel", 2, "garble", at=ONSET + 0.02)]
    batched, procs = _both(faults, 2)
    _same(batched, procs)
    assert [p.reason for p in procs.processes] == ["killed", "ok", "ok"]
    m = batched.metrics
    assert m["actuator.1.isolated"].tolist() == m["actuator.2.isolated"].tolist() == [1.0, 1.0]
    assert m["actuator.3.isolated"].tolist() == [0.0, 0.0]
    last = batched.traces["t"] >= DURATION - 0.1
    u = batched.traces["u"][:, last]
    assert np.abs(u).max(axis=1).min() > 50.0, np.abs(u).max(axis=1)


def test_a_channel_the_compiled_step_cannot_take_runs_its_python_methods() -> None:
    """Without the identification the channel's compiled step does not apply: each process
    runs the channel's Python methods (the same parts' steps), with the batched bits."""
    system = dataclasses.replace(SYSTEM, identify=False)
    faults = _one_per_run([("sensor", 2, "bias", ONSET, dict(REFERENCE_SIZES[("sensor", "bias")]))])
    args = {"duration": 0.15, "seeds": [4, 5]}
    batched = simulate(system, faults, **args)  # type: ignore[arg-type]
    procs = simulate(system, faults, engine="processes", **args)  # type: ignore[arg-type]
    _same(batched, procs)
    assert [p.compiled for p in procs.processes] == [False, False, False]
