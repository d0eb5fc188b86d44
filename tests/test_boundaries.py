"""The boundaries the mutation check of issue 17 found unpinned, each at, just below and just
above its threshold, with the exact outcome on each side (``tools/mutants.py`` names the
mutants these tests kill: a ``>`` that becomes ``>=`` or the reverse, a threshold doubled, the
sweep's seed child changed).

Where a statistic meets a threshold exactly, the threshold is taken equal to the statistic the
same code computed on the same input (the statistic does not depend on the threshold before the
first alarm), so the comparison is exact without depending on any floating-point library's
last bits.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from faults import FaultInjector
from triplex.actuators._servovalve_kernels import _lane_checks
from triplex.actuators.servovalve import LaneFaults, ServovalveConfig, TriplexServovalve
from triplex.campaign.plan import plan_from_text, run_inputs
from triplex.errors import ConfigError
from triplex.processors.parity import parity_flags
from triplex.processors.voting import MajorityVoter, VoterStatus
from triplex.sensors.glrt import GLRDetector
from triplex.sensors.monitor import SensorMonitor, SensorMonitorConfig, SensorStatus
from triplex.system import reference_system
from triplex.system.channel import Channel

DT, OMEGA = 5e-4, 135.72
UP, DOWN = math.inf, -math.inf


# -- plane 2: the voter and the parity equations (eq. 12-15: a flag when |P| > threshold) ----
@pytest.mark.parametrize(
    ("threshold", "third", "flagged"),
    [
        (10.0, 110, False),  # a difference of exactly the threshold: no flag (eq. 15 is >)
        (10.0, 111, True),  # one LSB more: both pairs of channel 3 flag
        (float(np.nextafter(10.0, DOWN)), 110, True),  # the threshold just below the difference
        (float(np.nextafter(10.0, UP)), 110, False),
    ],
)
def test_the_voter_flags_a_pair_only_beyond_the_threshold(
    threshold: float, third: int, flagged: bool
) -> None:
    """Channel 3 differs from channels 1 and 2 by ``third - 100`` LSB: the pairs (2,3) and
    (3,1) flag when that difference is strictly beyond the threshold (the paper's eq. 15, ``>``,
    with ``|P|``); with persistence 1 channel 3 is then isolated in that frame and the output is
    the mean of the other two, else all three are in service and the output is the mid value."""
    r = MajorityVoter(threshold, persistence=1).vote([[100, 100, third]])
    assert r.flags[0].tolist() == [False, flagged, flagged]
    assert r.isolated[0].tolist() == [False, False, flagged]
    status = VoterStatus.DEGRADED if flagged else VoterStatus.NOMINAL
    assert VoterStatus(int(r.status[0])) is status
    assert r.output[0] == 100.0 and r.valid[0]


def test_the_parity_flags_are_strictly_beyond_the_threshold() -> None:
    """``parity_flags``: ``|P| > threshold`` (eq. 15 with the magnitude), so a residual of
    exactly +-threshold is not flagged and one float beyond it is, on either sign."""
    th = 10.0
    above, below = float(np.nextafter(th, UP)), float(np.nextafter(th, DOWN))
    flags = parity_flags([[th, -th, below], [above, -above, -below]], th)
    assert flags.tolist() == [[False, False, False], [True, True, False]]


# -- plane 1: the GLR alarm (eq. 11: alarm when l >= epsilon) and the monitor's pairs ---------
def _statistics(e: np.ndarray) -> np.ndarray:
    det = GLRDetector(window=10, threshold=2.0**60, innovation_cov=1.0)
    return np.array([det.update([x]).statistic[0] for x in e])


def test_the_glr_alarms_at_a_statistic_equal_to_its_threshold() -> None:
    """Eq. 11 alarms when ``l(t, theta_hat) >= epsilon``. A jump of 3 from step 5 in a
    deterministic noise: with ``epsilon`` equal to the statistic at step 8 (a strict record:
    every earlier statistic is below it), the alarm is at step 8; one float above, not at 8
    (later or never); one float below, at 8 too."""
    rng = np.random.default_rng(17)
    e = 0.3 * rng.standard_normal(20) + np.where(np.arange(20) >= 5, 3.0, 0.0)
    s = _statistics(e)
    t = 8
    assert s[:t].max() < float(np.nextafter(s[t], DOWN))  # a strict record at t
    for eps, at in [(s[t], t), (np.nextafter(s[t], DOWN), t), (np.nextafter(s[t], UP), None)]:
        det = GLRDetector(window=10, threshold=float(eps), innovation_cov=1.0)
        out = [det.update([x]) for x in e]
        assert [bool(r.alarm[0]) for r in out[: t + 1]] == [at is not None and k >= t
                                                             for k in range(t + 1)]  # fmt: skip
        if at is not None:
            assert out[-1].alarm_time[0] == t
        else:
            assert out[-1].alarm_time[0] == -1 or out[-1].alarm_time[0] > t


def _biased_readings(steps: int, onset: int) -> np.ndarray:
    rng = np.random.default_rng(23)
    t = np.arange(steps) * DT
    y = 1.8e-3 * np.sin(OMEGA * t + 0.4)[None, :, None] + 5e-6 * rng.standard_normal((1, steps, 3))
    y[0, onset:, 0] += 30e-6
    return np.asarray(y)


def test_a_monitor_pair_exceeds_at_a_statistic_equal_to_its_threshold() -> None:
    """The monitor's pair test exceeds when its mean GLR statistic is ``>= threshold`` (eq. 11,
    persistence 1). With threshold ``2**60`` nothing alarms and ``pair_statistic * 2**60`` is
    the statistic exactly (a power of two); the first sample ``k`` at which pair (1,2) reaches
    a strict record over every pair's earlier statistics, its value taken as the threshold,
    alarms exactly at ``k``; one float above, pair (1,2) does not alarm at ``k``."""
    y = _biased_readings(200, 100)
    big = 2.0**60
    cfg: dict[str, Any] = {"variance_threshold": big, "range_limit": 0.0, "flatline_samples": 0}
    mon = SensorMonitor(SensorMonitorConfig(threshold=big, **cfg))
    stat = np.array([mon.update(y[:, k]).pair_statistic[0] * big for k in range(200)])
    record = np.maximum.accumulate(stat.max(axis=1))
    k = next(k for k in range(101, 200) if stat[k, 0] > record[k - 1])
    th = float(stat[k, 0])
    assert record[k - 1] < float(np.nextafter(th, DOWN))
    for threshold, alarms in [(th, True), (float(np.nextafter(th, UP)), False)]:
        mon = SensorMonitor(SensorMonitorConfig(threshold=threshold, **cfg))
        out = [mon.update(y[:, j]) for j in range(k + 1)]
        assert not any(r.pair_alarm.any() for r in out[:k])
        assert bool(out[k].pair_alarm[0, 0]) is alarms


def _one_flat(s0: int) -> np.ndarray:
    """Sensor 1 biased 200 um from sample 100; sensor 2 flat (its reading held) from ``s0``."""
    rng = np.random.default_rng(5)
    t = np.arange(200) * DT
    y = 1.8e-3 * np.sin(OMEGA * t + 1.1)[None, :, None] + 5e-6 * rng.standard_normal((1, 200, 3))
    y[0, 100:, 0] += 200e-6
    y[0, s0:, 1] = y[0, s0, 1]
    return np.asarray(y)


@pytest.mark.parametrize("s0", [100, 101])
def test_an_isolation_at_the_sample_another_sensor_began_to_fail_cannot_stand(s0: int) -> None:
    """Sensor 1 is isolated by comparison at sample 100. Sensor 2 holds its reading from
    ``s0`` (its failing run begins at ``s0``) and fails its flat-line check 20 samples on, at
    ``s0 + 19``, onset ``s0``. The monitor's rule (its kernel): a sensor isolated by comparison
    *at or after* the sample another began to fail its own check was outvoted with that one's
    help, and the plane declares FAILED. At ``s0 = 100`` (the same sample) that is the case:
    FAILED at 119; at ``s0 = 101`` (one sample later) the isolation stands: SIMPLEX on sensor 3
    at 120, never FAILED."""
    mon = SensorMonitor()
    out = [mon.update(_one_flat(s0)[:, k]) for k in range(200)]
    k = s0 + 19
    assert out[-1].isolated_at[0].tolist() == [100, k, -1]
    assert out[-1].fault_onset[0, 1] == s0
    assert out[k - 1].status[0] == SensorStatus.ONE_ISOLATED
    if s0 == 100:
        assert mon.failed_at.tolist() == [k]
        assert out[k].status[0] == SensorStatus.FAILED and not out[k].valid[0]
    else:
        assert mon.failed_at.tolist() == [-1]
        assert out[k].status[0] == SensorStatus.SIMPLEX and out[k].valid[0]
        assert out[-1].selected[0] == _one_flat(s0)[0, -1, 2]


# -- the servovalve's in-lane checks (strictly beyond their thresholds) -------------------------
def _checks(
    current: float, c_mid: float, *, current_monitor: bool, command_monitor: bool
) -> list[bool]:
    """Lane 1's coil current ``current`` against a demand of exactly 0 (command and output 0,
    no bias), lanes 2 and 3 at their demand; every lane's command read back as ``0`` against a
    mid-value select of ``c_mid``; no flow (the starved-lane check is off: ``|qm| = 0``).
    Flow threshold 1.0 mA, current threshold 0.1 mA, command threshold 5.0 N."""
    in_lane = np.zeros(3, dtype=np.bool_)
    miss = np.zeros(3, dtype=np.bool_)
    _lane_checks(
        np.array([current, 0.0, 0.0]), np.zeros(3), c_mid, np.ones(3), np.zeros(3), np.zeros(3),
        np.ones(3, dtype=np.bool_), 0.0, 0.0, 10.0, 1.0, current_monitor, command_monitor, 5.0,
        0.1, in_lane, miss,
    )  # fmt: skip
    # the current check alone is flagged for its shorter confirmation
    assert miss.tolist() == [current_monitor and abs(current) > 0.1, False, False]
    return [bool(x) for x in in_lane]


@pytest.mark.parametrize(
    ("current", "trips"),
    [(0.1, False), (float(np.nextafter(0.1, DOWN)), False), (float(np.nextafter(0.1, UP)), True),
     (0.15, True), (-0.15, True), (-0.1, False), (0.5, True)],
)  # fmt: skip
def test_the_coil_current_check_trips_just_beyond_its_threshold(
    current: float, trips: bool
) -> None:
    """The in-lane check: ``|i_k - demand| > current_threshold`` (the servovalve's
    ``current_monitor`` docstring), so exactly the threshold passes, one float more and 1.5x
    (between it and twice it) trip, of either sign, and half the flows' threshold too (it does
    not enter); only lane 1 is judged."""
    assert _checks(current, 0.0, current_monitor=True, command_monitor=False) == [
        trips,
        False,
        False,
    ]
    assert _checks(current, 0.0, current_monitor=False, command_monitor=False) == [False] * 3


@pytest.mark.parametrize(
    ("c_mid", "trips"),
    [(5.0, False), (float(np.nextafter(5.0, DOWN)), False), (float(np.nextafter(5.0, UP)), True),
     (7.5, True), (-7.5, True)],
)  # fmt: skip
def test_the_command_wrap_around_trips_just_beyond_its_threshold(c_mid: float, trips: bool) -> None:
    """The wrap-around: ``|c_k - c| > command_threshold`` (every lane's command read back as 0,
    the mid-value select at ``c_mid``): all three lanes trip strictly beyond 5 N (at 7.5 N,
    between it and twice it, too), none at exactly 5 N."""
    assert _checks(0.0, c_mid, current_monitor=False, command_monitor=True) == [trips] * 3


# -- the stuck read-back of the gain words -------------------------------------------------------
def test_a_stuck_word_is_judged_once_the_intended_one_moved_stuck_lsb() -> None:
    """The processor's read-back (``Channel`` docstring): a sent word unchanged for
    ``stuck_frames`` frames while the intended one moved ``stuck_lsb`` LSB *or more* since the
    sent word took its value is stuck; a word at a rail (0 or 4095) is not judged. Fed directly
    to the check (stuck_frames 4, stuck_lsb 3): every sent word 2000 from frame 0, the intended
    2000 at frame 0 then 2000 + d. d = 3 (run 0): withheld from frame 4 exactly (4 frames
    unchanged), not at 3; d = 2 (run 1): never; run 2 sends 0 (the rail) with d = 3: never.
    The wrap-around (``wrap_frames``) is off: it would withhold every run at frame 1."""
    system = dataclasses.replace(reference_system(), stuck_frames=4, stuck_lsb=3, wrap_frames=0)
    ch = Channel(system, 3, FaultInjector([], 3))
    shape = (3, ch.n_words, ch.n)
    sent = np.full(shape, 2000, dtype=np.int64)
    sent[2] = 0
    none = np.zeros((3, ch.n), dtype=np.bool_)
    withheld = []
    for k in range(10):
        intended = np.full(shape, 2000, dtype=np.int64)
        if k >= 1:
            intended[0] += 3
            intended[1] += 2
            intended[2] = 3
        ch._check_gain_output(intended, sent, none)
        withheld.append(ch._withheld.reshape(3, ch.n).copy())
    w = np.array(withheld)  # (frames, runs, channels)
    assert w[:, 0].tolist() == [[k >= 4] * ch.n for k in range(10)]
    assert not w[:, 1:].any()


# -- the campaign: random sweep values from the run's third SeedSequence child ------------------
SWEEP = """\
name: draws
duration: 1.0
faults:
  - {plane: sensor, channel: 2, kind: bias, at: 0.5, size: 5.0e-5}
  - {plane: actuator, channel: 3, kind: hardover, at: 0.7, polarity: 1}
  - {plane: controller, channel: 1, kind: bitflip, at: 0.6, bit: 3}
sweep:
  seeds: 8
  grid: {faults.1.at: [0.6, 0.7]}
  random:
    faults.0.at: {uniform: [0.2, 0.3]}
    faults.0.size: {loguniform: [-1.0e-4, -1.0e-5]}
    faults.1.polarity: {choice: [-1, 1]}
    faults.2.bit: {integers: [0, 11]}
"""


def _explicit(rng: np.random.Generator, path: str) -> float:
    """The documented draw of each field, written out (not through ``RandomField.draw``)."""
    if path == "faults.0.at":
        return float(rng.uniform(0.2, 0.3))
    if path == "faults.0.size":
        return -math.exp(float(rng.uniform(math.log(1e-5), math.log(1e-4))))
    if path == "faults.1.polarity":
        return float([-1, 1][int(rng.integers(2))])
    return float(rng.integers(0, 11, endpoint=True))


def test_the_sweep_draws_are_the_third_child_of_the_run_seed(tmp_path: Path) -> None:
    """Run ``r`` of case ``c`` draws its random sweep values, in the file's order, from
    ``SeedSequence(entropy, spawn_key=(c, r, 2))`` (``triplex.campaign.plan``): every value of
    all 16 runs equals that explicit draw, a loguniform over a negative range stays negative,
    and the integers reach both ends of ``[0, 11]`` (endpoint included)."""
    plan = plan_from_text(SWEEP, str(tmp_path / "draws.yaml"))
    paths = [rf.path for rf in plan.random]
    assert sorted(paths) == sorted(["faults.0.at", "faults.0.size", "faults.1.polarity",
                                    "faults.2.bit"])  # fmt: skip
    ids = [plan.run_id(c, r) for c in range(2) for r in range(8)]
    _, _, drawn = run_inputs(plan, ids)
    for i, run_id in enumerate(ids):
        c, r = plan.locate(run_id)
        rng = np.random.default_rng(np.random.SeedSequence(plan.entropy, spawn_key=(c, r, 2)))
        want = {p: _explicit(rng, p) for p in paths}
        assert {p: float(drawn[p][i]) for p in paths} == want, (c, r)
    assert (drawn["faults.0.size"] < 0).all()
    assert {0.0, 11.0} <= set(drawn["faults.2.bit"].tolist())


def _confirm(pattern: list[bool], leak: int, steps: int) -> tuple[list[int], int]:
    """The docstring's rule: up ``leak`` per miscompare, down 1 per pass (floor 0), shut at
    ``leak * steps``; with ``leak = 0`` consecutive samples, shut at ``steps``. The count after
    each sample (0 from the shutdown on) and the shutdown sample."""
    cnt, counts, shut = 0, [], -1
    for k, mc in enumerate(pattern):
        if shut < 0:
            if leak:
                cnt = cnt + leak if mc else max(cnt - 1, 0)
                trip = cnt >= leak * steps
            else:
                cnt = cnt + 1 if mc else 0
                trip = cnt >= steps
            if trip:
                shut, cnt = k, 0
        counts.append(cnt)
    return counts, shut


@pytest.mark.parametrize(
    ("leak", "pattern"),
    [
        (32, [True] * 20 + [False] * 5),  # 20 x 32 = 640 exactly at sample 19
        (32, [k % 2 == 0 for k in range(60)]),  # every other sample: 31 per pair, 652 at 40
        (0, [True] * 19 + [False] + [True] * 20 + [False] * 3),  # consecutive: 20 at 39
    ],
)
def test_the_lane_confirmation_count_to_the_sample(leak: int, pattern: list[bool]) -> None:
    """Lane 1 loses its supply in the samples ``pattern`` marks (the supply switch makes each
    such sample a miscompare, and nothing else miscompares at a zero command): the count after
    each sample and the shutdown sample are exactly the rule's (``confirmation_leak``
    docstring; 20 confirmation samples of 0.5 ms)."""
    cfg = ServovalveConfig(confirmation_leak=leak)
    assert cfg.confirmation_steps == 20
    counts, shut = _confirm(pattern, leak, 20)
    assert shut > 0
    sv = TriplexServovalve(cfg)
    state = sv.initial_state(batch=1)
    got, mcs = [], []
    for mc in pattern:
        faults = LaneFaults.none(1, loss_of_supply=[[mc, False, False]])
        state, out = sv.step(state, [[0.0, 0.0, 0.0]], faults)
        got.append(int(state.miscompare_count[0, 0]))
        mcs.append(bool(out.miscompare[0, 0]) or not bool(state.active[0, 0]))
    assert mcs[: shut + 1] == pattern[: shut + 1]
    assert got == counts
    assert state.shut_down_at[0].tolist() == [shut, -1, -1]


@pytest.mark.parametrize(
    ("flow1", "qm", "starved"),
    [
        (0.75, 3.0, False),  # exactly a quarter of the model's flow: delivers enough
        (float(np.nextafter(0.75, DOWN)), 3.0, True),
        (0.0, 1.0, False),  # the model's flow at exactly the threshold: the check is off
        (0.0, float(np.nextafter(1.0, UP)), True),
        (0.0, -3.0, True),  # of either sign
    ],
)
def test_a_starved_lane_delivers_less_than_a_quarter_of_the_model(
    flow1: float, qm: float, starved: bool
) -> None:
    """The starved-lane check (``current_monitor`` docstring): while the healthy-lane model's
    flow is beyond the threshold (``|qm| > 1.0``), a lane that delivers less than a quarter of
    it (``|q_k| < |qm| / 4``, strictly) fails its own check; lanes 2 and 3 deliver ``qm``. The
    flows are then compared with the model (a lane failing its own check), not the mid value."""
    in_lane = np.zeros(3, dtype=np.bool_)
    miss = np.zeros(3, dtype=np.bool_)
    ref = _lane_checks(
        np.zeros(3), np.zeros(3), 0.0, np.ones(3), np.zeros(3), np.array([flow1, qm, qm]),
        np.ones(3, dtype=np.bool_), qm, 0.0, 10.0, 1.0, True, False, 5.0, 0.1, in_lane, miss,
    )  # fmt: skip
    assert in_lane.tolist() == [starved, False, False]
    assert not miss.any()  # starved is not the current check: the flows' confirmation
    assert ref == (qm if starved else float(np.median([flow1, qm, qm])))


# -- plane 1's scalar Kalman filters (the monitor's pair filters: the kernel's n = m = 1 path) --
def test_a_scalar_filter_matches_filterpy() -> None:
    """The written-out scalar path of the Kalman kernels (``n = m = 1``, no input), per-run
    models, against filterpy's predict and update (Joseph form) to 1e-12."""
    from filterpy.kalman import KalmanFilter as FPKalmanFilter

    from triplex.sensors.kalman import KalmanFilter

    rng = np.random.default_rng(3)
    b, steps = 3, 20
    f, h = rng.uniform(0.5, 1.0, (b, 1, 1)), rng.uniform(0.5, 2.0, (b, 1, 1))
    q, r = rng.uniform(0.1, 1.0, (b, 1, 1)), rng.uniform(0.1, 1.0, (b, 1, 1))
    x0, p0 = rng.standard_normal((b, 1)), rng.uniform(0.5, 2.0, (b, 1, 1))
    kf = KalmanFilter(f, h, q, r, x0, p0, batch=b)
    refs = []
    for i in range(b):
        ref = FPKalmanFilter(dim_x=1, dim_z=1)
        ref.F, ref.H, ref.Q, ref.R = f[i], h[i], q[i], r[i]
        ref.x, ref.P = x0[i].reshape(1, 1).copy(), p0[i].copy()
        refs.append(ref)
    z = rng.standard_normal((steps, b, 1))
    for t in range(steps):
        pred = kf.predict()
        out = kf.update(z[t])
        for i, ref in enumerate(refs):
            ref.predict()
            np.testing.assert_allclose(pred.P[i], ref.P, rtol=1e-12)
            ref.update(z[t, i].reshape(1, 1))
            np.testing.assert_allclose(out.x[i], ref.x[:, 0], rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(out.P[i], ref.P, rtol=1e-12)


@pytest.mark.parametrize(
    ("leak", "current_time", "shut"),
    [(32, 2.5e-3, 4), (0, 2.5e-3, 4), (32, 2e-3, 3), (32, 10e-3, 19)],
)
def test_the_current_check_confirms_in_its_own_samples(
    leak: int, current_time: float, shut: int
) -> None:
    """A hardover in lane 1 from sample 0 fails the in-lane current check in every sample, each
    counting ``confirmation_steps / current_confirmation_steps`` miscompares
    (``current_confirmation_time`` docstring): the count after each sample is exactly that many
    times the flows' and the lane is shut down at sample ``current_confirmation_steps - 1``
    (10 ms: the flows' 20 samples)."""
    cfg = ServovalveConfig(confirmation_leak=leak, current_confirmation_time=current_time)
    w = cfg.confirmation_steps // cfg.current_confirmation_steps
    assert cfg.current_confirmation_steps == shut + 1
    sv = TriplexServovalve(cfg)
    state = sv.initial_state(batch=1)
    got = []
    for _ in range(shut + 2):
        faults = LaneFaults.none(1, hardover=[[1, 0, 0]])
        state, _out = sv.step(state, [[0.0, 0.0, 0.0]], faults)
        got.append(int(state.miscompare_count[0, 0]))
    up = (leak or 1) * w
    assert got == [up * (k + 1) for k in range(shut)] + [0, 0]
    assert state.shut_down_at[0].tolist() == [shut, -1, -1]


@pytest.mark.parametrize(
    ("current_time", "ok"),
    [
        (2.5e-3, True),  # 5 samples divide 20
        (float(np.nextafter(2.5e-3, DOWN)), True),  # still 5
        (float(np.nextafter(2.5e-3 + 1e-9 * 5e-4, UP)), False),  # 6 samples do not divide 20
        (3e-3, False),
        (10e-3, True),
        (20e-3, False),  # 40 samples: longer than the flows' confirmation
    ],
)
def test_the_current_confirmation_divides_the_flows(current_time: float, ok: bool) -> None:
    """``current_confirmation_steps`` must divide ``confirmation_steps`` (so a lane failing only
    the current check is shut down after exactly that many samples); otherwise a one-line
    :class:`ConfigError` names the field."""
    if ok:
        assert (
            20 % ServovalveConfig(current_confirmation_time=current_time).current_confirmation_steps
            == 0
        )
    else:
        with pytest.raises(
            ConfigError, match="current_confirmation_time: expected a whole divisor"
        ):
            ServovalveConfig(current_confirmation_time=current_time)
