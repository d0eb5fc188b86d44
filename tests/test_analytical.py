"""Plane 1's analytical sensor: the estimate (A1), its residual tests, and the monitor's logic
with it (two sensors left, the two-identical-faults tie, a common shift)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from triplex.errors import ConfigError, DimensionError
from triplex.loop.config import PlantConfig
from triplex.loop.plant import TwoMassPlant
from triplex.quantizer import Quantizer
from triplex.sensors.analytical import AnalyticalCheck, AnalyticalModel, AnalyticalSensor
from triplex.sensors.monitor import (
    SensorMonitor,
    SensorMonitorConfig,
    SensorMonitorResult,
    SensorStatus,
)

DT, OMEGA = 5e-4, 135.72
PLANT = PlantConfig()


def model(tau_fast: float = 0.0) -> AnalyticalModel:
    return AnalyticalModel(
        PLANT.k_p, PLANT.c_p, PLANT.measurement_filter_hz, PLANT.tau, tau_fast, DT
    )


Arrays = tuple[np.ndarray, np.ndarray, np.ndarray]


def plant_run(steps: int, runs: int = 1, command: float = 100.0, seed: int = 0) -> Arrays:
    """``Delta``, ``f_meas`` and the commands (runs, steps) of the exact plant of eq. 1-2
    (``TwoMassPlant``: servo ``1/(tau s + 1)``) under a 300 N harmonic and a command of
    ``command`` N at ``omega_b`` with a random phase per run; ``commands[:, k]`` is the one
    held over frame ``k``."""
    rng = np.random.default_rng(seed)
    p = TwoMassPlant(PLANT, dt=DT, substeps=4)
    x = p.initial_state(runs)
    ph = rng.uniform(0.0, 2.0 * np.pi, runs)
    delta, f_meas, cmd = (np.zeros((runs, steps)) for _ in range(3))
    for k in range(steps):
        out = p.output(0.0, x)
        delta[:, k], f_meas[:, k] = out.delta, out.f_t_filtered
        t_sub = (k + (np.arange(4) + 0.5) / 4) * DT
        fd = np.broadcast_to(300.0 * np.sin(OMEGA * t_sub), (runs, 4))
        cmd[:, k] = command * np.sin(OMEGA * k * DT + ph)
        x, _ = p.step(x, cmd[:, k], np.ascontiguousarray(fd))
    return delta, f_meas, cmd


def previous(cmd: np.ndarray, k: int) -> np.ndarray:
    return cmd[:, k - 1] if k > 0 else np.zeros(cmd.shape[0])


def test_model_errors_name_the_field() -> None:
    with pytest.raises(ConfigError, match="k_p"):
        dataclasses.replace(model(), k_p=0.0)
    with pytest.raises(ConfigError, match="tau_fast"):
        dataclasses.replace(model(), tau_fast=-1e-4)
    with pytest.raises(ConfigError, match="filter_hz"):
        dataclasses.replace(model(), filter_hz=1000.0)
    with pytest.raises(ConfigError, match="model"):
        AnalyticalSensor("plant")  # type: ignore[arg-type]
    s = AnalyticalSensor(model())
    with pytest.raises(DimensionError, match="f_meas, command"):
        s.update(np.zeros((2, 3)), np.zeros(3), np.zeros(2))


def test_estimate_needs_no_sensor_and_no_disturbance_model() -> None:
    """(A1) on the exact plant, ``F_d`` never given: the residual of the true ``Delta`` stays
    within 1 um after 0.2 s (measured 0.42 um, 0.02 % of the 2.5 mm peak: the first-order
    hold's error) and within 5 um from rest (3.9 um: the command starts with a step); a
    reading 20 um off reads 20 um. The servo's dynamics matter: a spool lag the plant does not
    have (0.23 ms) costs 34 um at this 100 N command, the command left out 1.1 mm."""
    delta, f_meas, cmd = plant_run(1200, runs=2)
    off = np.array([0.0, 20e-6, -20e-6])
    res = np.zeros((3, 2, 1200, 3))
    for i, (tf, gain) in enumerate(((0.0, 1.0), (2.3e-4, 1.0), (0.0, 0.0))):
        s = AnalyticalSensor(model(tf))
        for k in range(1200):
            res[i, :, k] = s.update(delta[:, k, None] + off, f_meas[:, k], gain * previous(cmd, k))
    assert np.abs(delta).max() > 1e-3
    assert np.abs(res[0, :, :, 0]).max() < 5e-6
    assert np.abs(res[0, :, 400:, 0]).max() < 1e-6
    assert np.abs(res[0, :, 400:, 1:] - off[1:]).max() < 1e-6
    assert np.abs(res[1, :, 400:, 0]).max() > 20e-6
    assert np.abs(res[2, :, 400:, 0]).max() > 1e-3


def test_a_run_alone_gives_the_residual_of_its_row_in_a_batch_bit_for_bit() -> None:
    """The analytical sensor's filters sum each row in order (no BLAS, which chose another
    kernel for one run than for a batch): run 1 alone and in a batch of 5 give the same bits at
    every sample; and the filters are the state-space systems of the model (against numpy's
    products to 1e-12 of the residual's scale, not bit for bit: BLAS orders by CPU)."""
    delta, f_meas, cmd = plant_run(400, runs=5)
    rng = np.random.default_rng(2)
    noise = 1e-6 * rng.standard_normal((5, 400, 3))
    batch, alone = AnalyticalSensor(model(2.3e-4)), AnalyticalSensor(model(2.3e-4))
    (a, b, c, d), (af, bf, cf, df), (ac, bc, cc, _) = batch.model.matrices()
    xy, xf, xc = (
        np.zeros((5, 3, a.shape[0])),
        np.zeros((5, af.shape[0])),
        np.zeros((5, ac.shape[0])),
    )
    for k in range(400):
        y, u = delta[:, k, None] + noise[:, k], previous(cmd, k)
        rb = batch.update(y, f_meas[:, k], u)
        ra = alone.update(y[1:2], f_meas[1:2, k], u[1:2])
        assert rb[1:2].tobytes() == ra.tobytes()
        xc = xc @ ac.T + u[:, None] * bc
        est = xf @ cf + df * f_meas[:, k] - xc @ cc
        xf = xf @ af.T + f_meas[:, k, None] * bf
        want = xy @ c + d * y - est[:, None]
        xy = xy @ a.T + y[:, :, None] * b
        np.testing.assert_allclose(rb, want, rtol=0.0, atol=1e-12 * np.abs(want).max())
    assert np.abs(rb).max() > 0.0


def test_reset_restarts_only_the_masked_runs() -> None:
    delta, f_meas, cmd = plant_run(300, runs=2)
    s = AnalyticalSensor(model())
    for k in range(200):
        s.update(delta[:, k, None] * np.ones(3), f_meas[:, k], previous(cmd, k))
    kept = s._xc[1].copy()
    s.reset(np.array([True, False]))
    assert np.all(s._xc[0] == 0.0) and np.all(s._xy[0] == 0.0) and np.all(s._xf[0] == 0.0)
    assert np.array_equal(s._xc[1], kept)
    with pytest.raises(DimensionError, match="mask"):
        s.reset(np.array([True, False, True]))


def _check(**kw: object) -> AnalyticalCheck:
    args: dict[str, object] = dict(
        window=100, threshold=60.0, variance_threshold=160.0, variance_test=True,
        noise_var=25e-12, offset_noise=0.0, range_limit=5e-3, settle=20, after=600, hold=100,
        min_age=40, quiet=0.6,
    )  # fmt: skip
    args.update(kw)
    return AnalyticalCheck(model(), **args)  # type: ignore[arg-type]


def test_testable_from_after_and_settle_and_hold_exactly() -> None:
    """``after``, ``settle`` and ``hold`` to the sample: testable at update ``after`` (not
    before), ``settle + 1`` in-range readings after two sensors at the rail together, ``hold +
    1`` updates after an inhibit; one sensor at the rail alone stays testable."""
    c = _check(after=5, settle=3, hold=2)
    y = np.zeros((1, 3))
    ok = []
    for k in range(24):
        yk = y.copy()
        if k == 8:
            yk[0, 1] = yk[0, 2] = 5e-3  # two at the rail
        if k == 18:
            yk[0, 1] = 5e-3  # one alone
        inhibit = np.array([k == 12])
        ok.append(c.update(yk, np.zeros(1), np.zeros(1), inhibit, np.array([k])).testable[0])
    ok_a = np.array(ok)
    assert ok_a[:5].sum() == 0 and ok_a[5:8].all()
    assert ok_a[8:12, 0].all()  # sensor 1 in range: only the inhibit stops it
    assert not ok_a[12:15].any()  # inhibit at 12, hold 2: untestable 12, 13, 14
    assert ok_a[15:].all()  # sensor 2 alone at the rail at 18: still testable
    # sensors 2 and 3 at the rail at 8: untestable 8 (out), 9, 10, 11 (settle 3), 12-14 held
    assert not ok_a[8:12, 1:].any()


def test_alarm_at_the_threshold_exactly() -> None:
    """The mean test alarms at ``statistic >= threshold``: a threshold equal to the statistic
    a bias produces alarms, the next float above it does not."""
    y = np.zeros((1, 3))
    y[0, 2] = 10e-6
    stats = []
    c = _check(after=0, settle=0, hold=0, variance_test=False)
    for k in range(30):
        stats.append(c.update(y, np.zeros(1), np.zeros(1), None, np.array([k])).statistic)
    raw = float(stats[-1][0, 2]) * 60.0
    for thr, expect in ((raw, True), (np.nextafter(raw, np.inf), False)):
        c = _check(after=0, settle=0, hold=0, variance_test=False, threshold=thr)
        for k in range(30):
            r = c.update(y, np.zeros(1), np.zeros(1), None, np.array([k]))
        assert bool(r.alarm[0, 2]) is expect
        assert not r.alarm[0, :2].any()


def signals(steps: int, runs: int, seed: int = 1) -> Arrays:
    """Consistent readings (three quantised sensors), ``f_meas`` and commands of the plant."""
    delta, f_meas, cmd = plant_run(steps, runs, seed=seed)
    rng = np.random.default_rng(seed + 7)
    y = delta[:, :, None] + 5e-6 * rng.standard_normal((runs, steps, 3))
    return Quantizer(12, 5e-3).quantize(y), f_meas, cmd


def run_monitor(
    y: np.ndarray, f_meas: np.ndarray, cmd: np.ndarray, config: SensorMonitorConfig | None = None
) -> tuple[SensorMonitor, SensorMonitorResult]:
    mon = SensorMonitor(config or SensorMonitorConfig(), model())
    for k in range(y.shape[1]):
        r = mon.update(y[:, k], f_meas[:, k], previous(cmd, k))
    return mon, r


CFG = SensorMonitorConfig(analytical_after=200)
STEPS = 700


def test_two_left_the_alarming_one_is_isolated_simplex_on_the_other() -> None:
    """Sensor 1 zero at 250 (its flat-line check), then a 20 um bias on sensor 2 (run 0) or
    sensor 3 (run 1) at 400: the analytical check locates it, SIMPLEX on the other."""
    y, f, c = signals(STEPS, 2)
    y[:, 250:, 0] = 0.0
    y[0, 400:, 1] += 20e-6
    y[1, 400:, 2] += 20e-6
    _, r = run_monitor(y, f, c, CFG)
    assert r.isolated.tolist() == [[True, True, False], [True, False, True]]
    assert r.isolated_by_model.tolist() == [[False, True, False], [False, False, True]]
    assert r.status.tolist() == [SensorStatus.SIMPLEX] * 2
    assert np.array_equal(r.selected, y[[0, 1], -1, [2, 1]])
    assert (r.isolated_at[[0, 1], [1, 2]] >= 400).all()


def test_two_left_without_the_model_fails_as_before() -> None:
    y, f, c = signals(STEPS, 1)
    y[:, 250:, 0] = 0.0
    y[0, 400:, 1] += 20e-6
    _, r = run_monitor(y, f, c, dataclasses.replace(CFG, analytical=False))
    assert r.status.tolist() == [SensorStatus.FAILED]
    assert not r.isolated_by_model.any()


def test_a_common_shift_isolates_no_healthy_sensor() -> None:
    """The model off by 30 um for every sensor (a wrong ``U``) while sensor 2 is biased by
    20 um: both residuals alarm, FAILED (explicit), the healthy sensor 3 never isolated."""
    y, f, c = signals(STEPS, 1)
    y[:, 250:, 0] = 0.0
    y[0, 400:, 1] += 20e-6
    f = f.copy()
    f[:, 400:] += 30e-6 * PLANT.k_p  # the model reads Delta 30 um higher
    _, r = run_monitor(y, f, c, CFG)
    assert r.status.tolist() == [SensorStatus.FAILED]
    assert not r.isolated[0, 2]
    # what analytical_min_age is for: judged 2 samples after the jump, the larger residual
    # (the healthy sensor's, 30 um) alarms while the faulty one's (10 um) still reads quiet
    _, r2 = run_monitor(y, f, c, dataclasses.replace(CFG, analytical_min_age=2))
    assert r2.isolated[0, 2] and r2.status.tolist() == [SensorStatus.SIMPLEX]


def test_wait_then_failed_to_the_sample() -> None:
    """A disagreement the model does not see (sensor 3 untestable: always inhibited from 300)
    fails the plane after exactly ``analytical_wait`` exceeding steps, not one before."""
    y, f, c = signals(STEPS, 1)
    y[:, 250:, 0] = 0.0
    y[0, 400:, 1] += 200e-6
    for wait in (40, 41):
        mon = SensorMonitor(dataclasses.replace(CFG, analytical_wait=wait), model())
        first = None
        for k in range(STEPS):
            r = mon.update(y[:, k], f[:, k], previous(c, k), np.array([k >= 300]))
            if first is None and r.status[0] == SensorStatus.FAILED:
                first = k
        # a 200 um bias exceeds from its first sample on: FAILED at 400 + wait - 1
        assert first == 400 + wait - 1
        assert not r.isolated[0, 2]


def test_two_identical_faults_at_the_same_sample_the_tie_is_broken() -> None:
    """Sensors 2 and 3 biased by the same 30 um at the same sample: comparison alone isolates
    the healthy sensor 1; the analytical check isolates 2 and 3, SIMPLEX on 1."""
    y, f, c = signals(STEPS, 1)
    y[0, 400:, 1:] += 30e-6
    _, r0 = run_monitor(y, f, c, dataclasses.replace(CFG, analytical=False))
    assert r0.isolated.tolist() == [[True, False, False]]
    _, r = run_monitor(y, f, c, CFG)
    assert r.isolated.tolist() == [[False, True, True]]
    assert r.status.tolist() == [SensorStatus.SIMPLEX]
    assert np.array_equal(r.selected, y[0, -1, [0]])


def test_monitor_with_a_model_needs_the_force_and_command() -> None:
    mon = SensorMonitor(CFG, model())
    with pytest.raises(ConfigError, match="f_meas, command"):
        mon.update(np.zeros((1, 3)))
    with pytest.raises(ConfigError, match="model"):
        SensorMonitor(CFG, "model")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="analytical_wait"):
        SensorMonitorConfig(analytical_wait=0)


def test_confirmed_from_min_age_and_quiet_below_its_level_exactly() -> None:
    """``confirmed`` needs the alarm's jump at least ``min_age`` updates old (not one fewer);
    ``quiet`` needs both statistics strictly below ``quiet`` times their thresholds."""
    y = np.zeros((1, 3))
    runs = {}
    for min_age in (7, 8):
        c = _check(after=0, settle=0, hold=0, variance_test=False, threshold=1.0,
                   min_age=min_age)  # fmt: skip
        rows = []
        for k in range(12):
            yk = y.copy()
            yk[0, 2] = 50e-6 if k >= 3 else 0.0
            r = c.update(yk, np.zeros(1), np.zeros(1), None, np.array([k]))
            rows.append((bool(r.alarm[0, 2]), bool(r.confirmed[0, 2]), int(r.jump_time[0, 2])))
        runs[min_age] = rows
    # the jump is found at 3 once it alarms; confirmed from update 3 + min_age on
    for min_age, rows in runs.items():
        confirmed = [k for k, (_, conf, _) in enumerate(rows) if conf]
        assert confirmed[0] == 3 + min_age
        assert all(rows[k][2] == 3 for k in confirmed)
    c = _check(after=0, settle=0, hold=0, variance_test=False)
    yq = np.zeros((1, 3))
    yq[0, 1] = 3e-6
    for k in range(20):
        r = c.update(yq, np.zeros(1), np.zeros(1), None, np.array([k]))
    level = float(r.statistic[0, 1])
    assert level > 0.0
    for quiet, expect in ((level, False), (np.nextafter(level, np.inf), True)):
        c = _check(after=0, settle=0, hold=0, variance_test=False, quiet=quiet)
        for k in range(20):
            r = c.update(yq, np.zeros(1), np.zeros(1), None, np.array([k]))
        assert bool(r.quiet[0, 1]) is expect


@pytest.mark.slow
def test_a_servo_fault_with_a_second_sensor_fault_isolates_no_healthy_sensor() -> None:
    """Sensor 1 zero at 0.4 s, then at 0.6 s a lane hardover (plane 3: ``U`` leaves the
    model) and a bias on sensor 2 of 10-200 um at the same sample: the healthy sensor 3 is
    never isolated (the check is inhibited while the lane monitor miscompares and held after;
    the bias is then located, or the plane says FAILED)."""
    from faults import Fault
    from triplex.system import reference_system, simulate

    sizes = np.array([1e-5, 2e-5, 5e-5, 1e-4, 2e-4, -1e-5, -5e-5, -2e-4])
    pol = np.where(np.arange(8) % 2 == 0, 1, -1)
    r = simulate(
        reference_system(),
        [
            Fault("sensor", 1, "zero", at=0.4),
            Fault("actuator", 1, "hardover", at=0.6, polarity=pol),
            Fault("sensor", 2, "bias", at=0.6, size=sizes),
        ],
        duration=1.2,
        seeds=range(8),
    )
    for i in range(8):
        m = r.run(i)
        assert m["sensor.3.isolated"] == 0, (i, m["sensor.status"])
        assert m["sensor.2.isolated"] == 1 or m["sensor.status"] == SensorStatus.FAILED


def test_an_offset_state_follows_a_slow_offset_the_default_does_not() -> None:
    """``offset_noise`` > 0: each residual's Kalman filter follows a standing offset, so its
    innovations, and the mean statistic, die away; with the default 0 the offset stays whole."""
    y = np.zeros((1, 3))
    y[0, 0] = 4e-6
    last = {}
    for q in (0.0, 1e-13):
        c = _check(after=0, settle=0, hold=0, variance_test=False, offset_noise=q)
        for k in range(3000):
            r = c.update(y, np.zeros(1), np.zeros(1), None, np.array([k]))
        last[q] = float(r.statistic[0, 0])
    assert last[0.0] > 1.0  # 4 um over a 100-sample window: 63 > 60
    assert last[1e-13] < 0.1 * last[0.0]


def test_two_different_faults_at_once_are_located_by_the_odd_quiet_residual() -> None:
    """Sensors 2 and 3 biased +200 and -400 um at the same sample: every pair alarms at once and
    eq. 11 singles out none (without the model: unresolved, not vouched for); the model's one
    quiet residual is sensor 1's, so 2 and 3 are isolated, SIMPLEX on 1, vouched for
    throughout. (Smaller, the pairs alarm one after the other and comparison isolates the
    larger fault first, as with one fault.)"""
    y, f, c = signals(STEPS, 1)
    y[0, 400:, 1] += 200e-6
    y[0, 400:, 2] -= 400e-6
    _, r0 = run_monitor(y, f, c, dataclasses.replace(CFG, analytical=False))
    assert r0.status.tolist() == [SensorStatus.DISAGREEMENT_UNRESOLVED] and not r0.valid[0]
    mon = SensorMonitor(CFG, model())
    invalid = 0
    for k in range(STEPS):
        r = mon.update(y[:, k], f[:, k], previous(c, k))
        invalid += int(not r.valid[0])
    assert r.isolated.tolist() == [[False, True, True]]
    assert r.isolated_by_model.tolist() == [[False, True, True]]
    assert r.status.tolist() == [SensorStatus.SIMPLEX] and invalid == 0


def test_two_different_faults_the_model_cannot_see_are_vouched_for_model_wait_steps() -> None:
    """The same two faults with every residual untestable from 300 on: the mid value is
    vouched for while all three pairs have alarmed fewer than ``analytical_wait`` steps, from
    the step they reach it on not (then the channel goes fail-passive), to the step."""
    y, f, c = signals(STEPS, 1)
    y[0, 400:, 1] += 200e-6
    y[0, 400:, 2] -= 400e-6
    for wait in (40, 41):
        mon = SensorMonitor(dataclasses.replace(CFG, analytical_wait=wait), model())
        valid, all_three = [], []
        for k in range(STEPS):
            r = mon.update(y[:, k], f[:, k], previous(c, k), np.array([k >= 300]))
            valid.append(bool(r.valid[0]))
            all_three.append(bool(r.pair_alarm[0].all()))
        k7 = all_three.index(True)
        assert all(all_three[k7:]) and all(valid[: k7 + wait - 1])
        assert not any(valid[k7 + wait - 1 :])
        assert not r.isolated.any()


def test_two_zeros_at_the_same_sample_re_admit_the_outvoted_sensor() -> None:
    """Sensors 2 and 3 read zero from the same sample: they agree, so comparison isolates the
    healthy sensor 1; when they fail their flat-line check the verdict cannot stand. Without
    the model the plane is FAILED (fail-passive); with it, sensor 1's quiet residual vouches
    for it: re-admitted, SIMPLEX on it."""
    y, f, c = signals(STEPS, 1)
    y[0, 400:, 1:] = 0.0
    _, r0 = run_monitor(y, f, c, dataclasses.replace(CFG, analytical=False))
    assert r0.status.tolist() == [SensorStatus.FAILED]
    mon = SensorMonitor(CFG, model())
    first_iso = None
    for k in range(STEPS):
        r = mon.update(y[:, k], f[:, k], previous(c, k))
        if first_iso is None and r.isolated[0, 0]:
            first_iso = k
    assert first_iso is not None and first_iso >= 400  # outvoted first, then re-admitted
    assert r.isolated.tolist() == [[False, True, True]]
    assert r.status.tolist() == [SensorStatus.SIMPLEX]
    assert r.isolated_at[0, 0] == -1


def _rows(*bits: tuple[int, int, int]) -> list[np.ndarray]:
    return [np.array([b], dtype=np.bool_) for b in bits]


@pytest.mark.parametrize("gap, revised", [(50, True), (51, False), (-50, True), (-51, False)])
def test_revise_on_alarms_within_the_onset_tolerance_exactly(gap: int, revised: bool) -> None:
    """``_revise``: sensor 1 isolated by comparison at update 100, quiet; sensors 2 and 3
    alarming against the model (not confirmed) with jumps ``100 + gap``: revised (sensor 1
    re-admitted, 2 and 3 isolated by the model) for ``|gap|`` up to the tolerance 50, not one
    beyond; not with sensor 1 not quiet, nor with one of the two not alarming."""
    from triplex.sensors._plane1_kernels import _revise

    def run(quiet: tuple[int, int, int], alarm: tuple[int, int, int]) -> tuple[bool, list[bool]]:
        iso = np.array([[True, False, False]])
        iso_at = np.array([[100, -1, -1]])
        onset = np.array([[99, -1, -1]])
        by_check, by_model = np.zeros((1, 3), np.bool_), np.zeros((1, 3), np.bool_)
        a_alarm, a_quiet = _rows(alarm)[0], _rows(quiet)[0]
        jump = np.array([[0, 100 + gap, 100 - gap]])
        done = _revise(0, 120, iso, by_check, onset, a_alarm, a_quiet, jump, 50, iso_at,
                       by_model)  # fmt: skip
        return bool(done), iso[0].tolist()

    done, iso = run((1, 0, 0), (0, 1, 1))
    assert done is revised
    assert iso == ([False, True, True] if revised else [True, False, False])
    assert run((0, 0, 0), (0, 1, 1))[0] is False  # the isolated one not quiet
    assert run((1, 0, 0), (0, 1, 0))[0] is False  # only one of the two alarming


def test_outvoted_re_admits_stands_or_fails() -> None:
    """``_outvoted``, sensor 1 isolated with the help of sensor 2 (since failed its own
    check), sensor 3 the one left: re-admitted when testable and not alarming; standing when
    alarming and sensor 3 quiet and in lane; FAILED otherwise, and always without the model."""
    from triplex.sensors._plane1_kernels import _outvoted

    def v(test: int, alarm: int, quiet3: int, inlane3: int = 0, model: bool = True) -> int:
        a_test, a_alarm, a_quiet, inl = _rows((test, 1, 1), (alarm, 1, 0), (0, 0, quiet3),
                                              (0, 1, inlane3))  # fmt: skip
        by_model = np.zeros((1, 3), np.bool_)
        return int(_outvoted(0, 0, 2, model, by_model, inl, a_test, a_alarm, a_quiet))

    assert v(test=1, alarm=0, quiet3=0) == 0
    assert v(test=0, alarm=0, quiet3=1) == 2  # untestable: nothing vouches for it
    assert v(test=1, alarm=1, quiet3=1) == 1
    assert v(test=1, alarm=1, quiet3=0) == 2
    assert v(test=1, alarm=1, quiet3=1, inlane3=1) == 2
    assert v(test=1, alarm=0, quiet3=1, model=False) == 2


def test_a_stuck_sensor_and_a_bias_at_the_same_sample_simplex_on_the_third() -> None:
    """Sensor 3 stuck at its reading of sample 400 and a 300 um bias on sensor 2 from 400:
    comparison isolates sensor 2 at once (both its pairs); sensor 3's flat line,
    ``flatline_samples`` later, began at that sample, so by comparison alone that isolation
    cannot stand (FAILED); the model sees sensor 2 off and sensor 1 quiet: the isolation
    stands, sensor 3 joins it, SIMPLEX on 1."""
    y, f, c = signals(STEPS, 1)
    y[0, 400:, 1] += 300e-6
    y[0, 401:, 2] = y[0, 400, 2]
    _, r0 = run_monitor(y, f, c, dataclasses.replace(CFG, analytical=False))
    assert r0.status.tolist() == [SensorStatus.FAILED]
    _, r = run_monitor(y, f, c, CFG)
    assert r.isolated.tolist() == [[False, True, True]]
    assert r.status.tolist() == [SensorStatus.SIMPLEX]
    assert r.isolated_at[0, 1] == 400 and not r.isolated_by_model[0, 1]
    assert r.isolated_at[0, 2] == 400 + CFG.flatline_samples - 1


def test_of_the_last_two_the_one_alarming_against_the_model_is_out_of_use() -> None:
    """Sensor 1 zero at 250, a 200 um bias on sensor 2 at 400: from the first sample its
    residual alarms (sensor 3's quiet) until the model confirms it (``analytical_min_age``
    later), the value used is sensor 3's alone, not the mean of the two; then sensor 2 is
    isolated by the model, SIMPLEX on 3. Without the model the mean is used until FAILED."""
    y, f, c = signals(STEPS, 1)
    y[:, 250:, 0] = 0.0
    y[0, 400:, 1] += 200e-6
    for cfg in (CFG, dataclasses.replace(CFG, analytical=False)):
        mon = SensorMonitor(cfg, model())
        alone, mean, iso_at = [], [], None
        for k in range(STEPS):
            r = mon.update(y[:, k], f[:, k], previous(c, k))
            if 400 <= k and iso_at is None and r.status[0] == SensorStatus.ONE_ISOLATED:
                alone.append(bool(r.selected[0] == y[0, k, 2]))
                mean.append(bool(r.selected[0] == 0.5 * (y[0, k, 1] + y[0, k, 2])))
            if r.isolated[0, 1] and iso_at is None:
                iso_at = k
        if cfg.analytical:
            assert iso_at is not None and 400 + CFG.analytical_min_age <= iso_at < 460
            assert len(alone) == iso_at - 400 and all(alone[1:])  # sample 400: the model's
            assert r.status.tolist() == [SensorStatus.SIMPLEX]  # alarm may come one later
        else:
            assert iso_at is None and r.status.tolist() == [SensorStatus.FAILED]
            assert all(mean) and len(mean) >= 1
