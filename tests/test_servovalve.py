"""Plane 3: triplex servovalve, flow summing, lane monitor, two-fail operation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from triplex.actuators.servovalve import (
    FaultKind,
    LaneFaults,
    LaneFaultSchedule,
    ServoStatus,
    ServovalveConfig,
    TriplexServovalve,
    select_arrived,
    simulate_servovalve,
)
from triplex.errors import ConfigError, DimensionError, ThresholdError
from triplex.quantizer import Quantizer

CFG = ServovalveConfig()
DAC = Quantizer(bits=12, full_scale=1000.0)
W1 = 2.0 * np.pi * 21.6
W2 = 2.0 * W1


def harmonic_command(
    n_steps: int, a1: float, a2: float, p1: float = 0.0, p2: float = 0.0
) -> np.ndarray:
    """12-bit DAC staircase of a1 sin(w1 t + p1) + a2 sin(w2 t + p2), shape (T,)."""
    t = np.arange(n_steps) * CFG.dt
    return DAC.quantize(a1 * np.sin(W1 * t + p1) + a2 * np.sin(W2 * t + p2))


def zoh_response(
    a: np.ndarray, b: np.ndarray, c_row: np.ndarray, u: np.ndarray, dt: float
) -> np.ndarray:
    """Exact response at the samples of x' = A x + B u with u held over each dt."""
    n = a.shape[0]
    m = np.zeros((n + 1, n + 1))
    m[:n, :n], m[:n, n] = a, b
    e = expm(m * dt)
    ad, bd = e[:n, :n], e[:n, n]
    x = np.zeros(n)
    out = np.empty(u.shape[0])
    for k, uk in enumerate(u):
        x = ad @ x + bd * uk
        out[k] = c_row @ x
    return out


def second_order(cfg: ServovalveConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nominal fault-free model x = [y, q]: the three identical lanes lumped."""
    a = np.array([[0.0, 3.0 * cfg.k_q], [-cfg.k_e / cfg.tau_v, -1.0 / cfg.tau_v]])
    b = np.array([0.0, cfg.k_e / cfg.tau_v])
    return a, b, np.array([1.0, 0.0])


def first_order(tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.array([[-1.0 / tau]]), np.array([1.0 / tau]), np.array([1.0])


def fit_harmonic(x: np.ndarray, w: float, dt: float) -> complex:
    """Least-squares complex amplitude of x at w (x = Re(A e^{jwt}) + ...), over whole samples."""
    t = np.arange(x.size) * dt
    basis = np.column_stack([np.cos(w * t), -np.sin(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    return complex(coef[0], coef[1])


# -- fault-free tracking of the reference actuator 1 / (tau s + 1) --------------------------------


def test_step_response_is_exact_first_order_with_static_spool() -> None:
    cfg = ServovalveConfig(tau_v=0.0)
    u = np.full(60, 500.0)
    run = simulate_servovalve(cfg, u[:, None])
    ref = zoh_response(*first_order(cfg.tau), u, cfg.dt)
    np.testing.assert_allclose(run.y[:, 0], ref, rtol=0, atol=1e-6 * 500.0)


def test_step_response_matches_spool_model_and_first_order_bound() -> None:
    u = np.full(60, 500.0)
    run = simulate_servovalve(CFG, u[:, None])
    exact = zoh_response(*second_order(CFG), u, CFG.dt)
    # RK4 with 4 substeps: h / tau_v = 0.625, error 5e-5 of the step in the first sample
    np.testing.assert_allclose(run.y[:, 0], exact, rtol=0, atol=1e-4 * 500.0)
    # y1 - y2 = tau_f (e^{-t/tau} - e^{-t/tau_f}) / (tau - tau_f) <= tau_f / (tau - tau_f).
    ref1 = zoh_response(*first_order(CFG.tau), u, CFG.dt)
    bound = CFG.tau_fast / (CFG.tau - CFG.tau_fast) * 500.0
    assert np.max(np.abs(run.y[:, 0] - ref1)) <= bound
    assert abs(run.y[-1, 0] - 500.0) < 1e-6 * 500.0  # unit DC gain


@pytest.mark.parametrize("w", [W1, W2])
def test_frequency_response_against_analytic(w: float) -> None:
    n = 400  # 0.2 s; fit over the last 0.1 s (whole periods of both harmonics at 21.6 Hz)
    t = np.arange(n) * CFG.dt
    u = 400.0 * np.sin(w * t)
    run = simulate_servovalve(CFG, u[:, None])
    exact = zoh_response(*second_order(CFG), u, CFG.dt)
    np.testing.assert_allclose(run.y[:, 0], exact, rtol=0, atol=1e-4 * 400.0)
    sl = slice(200, None)
    g_sv = fit_harmonic(run.y[sl, 0], w, CFG.dt) / fit_harmonic(u[sl], w, CFG.dt)
    g_1 = fit_harmonic(zoh_response(*first_order(CFG.tau), u, CFG.dt)[sl], w, CFG.dt) / (
        fit_harmonic(u[sl], w, CFG.dt)
    )
    # |H2 - H1| / |H1| = |1 - 1 / (1 + j w tau_f)| <= w tau_f: the spool's fast pole.
    assert abs(g_sv - g_1) / abs(g_1) <= w * CFG.tau_fast
    # static spool: exactly the reference (same sampled-data response to 1e-6)
    cfg0 = ServovalveConfig(tau_v=0.0)
    run0 = simulate_servovalve(cfg0, u[:, None])
    g_0 = fit_harmonic(run0.y[sl, 0], w, cfg0.dt) / fit_harmonic(u[sl], w, cfg0.dt)
    assert abs(g_0 - g_1) / abs(g_1) < 1e-6


def test_step_matches_solve_ivp_of_dynamics() -> None:
    sv = TriplexServovalve(CFG)
    cmd = np.array([[300.0, 310.0, 290.0]])
    state = sv.initial_state(1)
    ys = []
    for _ in range(10):
        state, out = sv.step(state, cmd)
        ys.append(out.y[0])
    sol = solve_ivp(
        lambda t, x: sv.dynamics(t, x, cmd[0]),
        (0.0, 10 * CFG.dt),
        np.zeros(4),
        t_eval=CFG.dt * np.arange(1, 11),
        rtol=1e-10,
        atol=1e-9,
    )
    np.testing.assert_allclose(ys, sol.y[0], rtol=0, atol=1e-4 * 300.0)  # RK4, 4 substeps


@pytest.mark.parametrize("lane", [0, 1])
def test_tracking_unchanged_after_shutdowns(lane: int) -> None:
    """With the 3/n gain rescale, 2 lanes or 1 lane reproduce the 3-lane response exactly."""
    sv = TriplexServovalve(CFG)
    n_down = lane + 1  # shut lanes 0..lane down by hand
    state = sv.initial_state(2)
    active = np.ones((2, 3), dtype=bool)
    active[1, :n_down] = False
    state = state._replace(active=active)
    u = harmonic_command(200, 500.0, 150.0)  # one lane alone: coil current below i_max
    for k in range(200):
        state, out = sv.step(state, np.repeat([[u[k]] * 3], 2, axis=0))
        np.testing.assert_allclose(out.y[1], out.y[0], rtol=0, atol=1e-9 * 600.0)
    assert out.status.tolist() == [ServoStatus.OPERATIVE, n_down]


def test_without_rescale_the_time_constant_grows_as_3_over_n() -> None:
    cfg = ServovalveConfig(tau_v=0.0, rescale_gain=False)
    sv = TriplexServovalve(cfg)
    state = sv.initial_state(1)._replace(active=np.array([[True, False, False]]))
    for _ in range(9):  # 4.5 ms = tau_eff = 3 tau
        state, out = sv.step(state, [[100.0] * 3])
    assert abs(out.y[0] - 100.0 * (1 - np.exp(-1.0))) < 1e-3


# -- monitor: no false alarm, right lane, within confirmation time --------------------------------


def test_no_false_shutdown_at_full_scale_with_lane_tolerances() -> None:
    cfg = ServovalveConfig(lane_gain=(0.95, 1.0, 1.05), lane_bias=(0.2, 0.0, -0.2))
    n = 800
    cmds = np.stack(
        [
            harmonic_command(n, 999.0, 0.0),
            harmonic_command(n, 700.0, 299.0, 0.3, 1.1),
            np.where(np.arange(n) % 100 < 50, 999.0, -999.0),  # full-scale square wave
            harmonic_command(n, 2.0, 0.0),  # a few LSB staircase
        ],
        axis=1,
    )
    run = simulate_servovalve(cfg, cmds)
    assert np.all(run.shut_down_at == -1)
    assert np.all(run.status == ServoStatus.OPERATIVE)
    # margin: the lanes differ by at most dg K_e max|c - y| + db (unsaturated, harmonic runs),
    # which is below the threshold
    spread = np.max(run.current_fault_free, axis=-1) - np.min(run.current_fault_free, axis=-1)
    err = np.max(np.abs(cmds - run.y_fault_free)[:, :2])
    expected = 0.1 * cfg.k_e * err + 0.4
    assert np.max(spread[:, :2]) <= expected < cfg.monitor_threshold


KINDS = [k for k in FaultKind if k != FaultKind.NONE]


def test_each_fault_in_each_lane_shuts_that_lane_only() -> None:
    onset, n = 60, 200  # onset at 30 ms: command 500 sin(w1 t) near its peak
    cases = [(kind, lane) for kind in KINDS for lane in range(3)]
    kind = np.zeros((len(cases), 3), dtype=np.int64)
    rate = np.zeros((len(cases), 3))
    for r, (kd, lane) in enumerate(cases):
        kind[r, lane] = kd
        rate[r, lane] = 2000.0 if r % 2 else -2000.0
    sched = LaneFaultSchedule(kind=kind, onset=np.full((len(cases), 3), onset), drift_rate=rate)
    u = harmonic_command(n, 500.0, 0.0, p1=-W1 * 0.02)
    run = simulate_servovalve(CFG, np.repeat(u[:, None], len(cases), axis=1), sched)
    tc = CFG.confirmation_steps * CFG.dt
    tf = CFG.current_confirmation_steps * CFG.dt  # the in-lane current check's confirmation
    first = {  # (earliest shutdown, slack)
        FaultKind.HARDOVER_POS: (tf, CFG.dt),
        FaultKind.HARDOVER_NEG: (tf, CFG.dt),
        FaultKind.LOSS_OF_SUPPLY: (tc, 0.0),
        FaultKind.DRIFT: (tf, CFG.current_threshold / 2000.0 + CFG.dt),
        # visible only while the lane's demand exceeds the current threshold: at worst the next
        # half period of 21.6 Hz
        FaultKind.OPEN_COIL: (tf, np.pi / W1),
        # the command wrap-around sees it at once: 500 N near its peak is far beyond 5 N
        FaultKind.LOSS_OF_COMMAND: (tc, 0.0),
    }
    for r, (kd, lane) in enumerate(cases):
        others = [j for j in range(3) if j != lane]
        assert np.all(run.shut_down_at[r, others] == -1), (kd.name, lane)
        t0, slack = first[kd]
        assert t0 <= run.time_to_shutdown[r, lane] <= t0 + slack + 1e-12, (kd.name, lane)
    assert np.all(run.status[-1] == ServoStatus.ONE_LANE_DOWN)
    assert np.all(run.false_shutdowns == 0)


def test_a_loss_of_command_is_shut_down_by_the_wrap_around_at_any_demand() -> None:
    """The lane reads back its amplifier's input against its own mid-value select: a loss of
    command miscompares in every sample while ``|c| > command_threshold`` (strictly) and is shut
    down at exactly the confirmation sample, whatever the demand; the flows alone (the
    wrap-around off) never see a small one."""
    onset, n = 40, 200
    thr = CFG.command_threshold
    levels = np.array([thr, np.nextafter(thr, np.inf), 2.0 * thr, 40.0, 400.0, -40.0, -thr])
    b = levels.size
    sched = LaneFaultSchedule(
        kind=np.tile([FaultKind.NONE, FaultKind.LOSS_OF_COMMAND, FaultKind.NONE], (b, 1)),
        onset=np.full((b, 3), onset),
        drift_rate=np.zeros(3),
    )
    cmd = np.repeat(levels[None, :], n, axis=0)
    run = simulate_servovalve(CFG, cmd, sched)
    seen = np.abs(levels) > thr
    assert list(seen) == [False, True, True, True, True, True, False]
    steps = CFG.confirmation_steps
    np.testing.assert_array_equal(run.shut_down_at[seen, 1], onset + steps - 1)
    assert np.all(run.shut_down_at[~seen] == -1)
    assert np.all(run.shut_down_at[:, [0, 2]] == -1)
    off = simulate_servovalve(dataclasses.replace(CFG, command_monitor=False), cmd, sched)
    assert np.all(off.shut_down_at[np.abs(levels) <= 40.0] == -1)  # the flows alone miss it


def test_command_input_faults_are_masked_by_mid_value_select() -> None:
    n = 120
    u = harmonic_command(n, 500.0, 100.0)
    good = np.repeat(u[:, None, None], 3, axis=2)
    bad = good.copy()
    bad[40:, 0, 1] = 999.0  # hardover command from one band-pass filter
    cmds = np.concatenate([good, bad, good], axis=1)
    cmds[30:, 2, 2] = 0.0  # lost command signal from another
    run = simulate_servovalve(CFG, cmds)
    np.testing.assert_array_equal(run.y[:, 1], run.y[:, 0])
    np.testing.assert_array_equal(run.y[:, 2], run.y[:, 0])
    assert np.all(run.shut_down_at == -1)


def test_open_coil_is_dormant_without_command_activity() -> None:
    """An open coil carries no current difference while the servo error is zero: not seen."""
    sched = LaneFaultSchedule.single(1, 0, FaultKind.OPEN_COIL, onset=5)
    run = simulate_servovalve(CFG, np.zeros((100, 1)), sched)
    assert np.all(run.shut_down_at == -1)
    assert run.transient_peak[0] == 0.0


def test_third_failure_is_explicit_and_goes_to_bypass() -> None:
    kind = np.array([[FaultKind.HARDOVER_POS, FaultKind.LOSS_OF_SUPPLY, FaultKind.HARDOVER_NEG]])
    sched = LaneFaultSchedule(kind=kind, onset=np.array([[20, 60, 100]]), drift_rate=np.zeros(3))
    u = harmonic_command(200, 300.0, 0.0)
    run = simulate_servovalve(CFG, u[:, None], sched)
    assert run.status[-1, 0] == ServoStatus.FAILED
    assert np.all(run.shut_down_at[0] >= 0)
    k3 = int(run.shut_down_at[0, 2])
    after = np.abs(run.y[k3 + 1 :, 0])
    assert np.all(np.diff(after) <= 0.0) and after[-1] < 1e-3 * after[0]  # bypass: decays to 0
    assert list(np.unique(run.status[:, 0])) == [0, 1, 2, 3]  # every stage reported


# -- hypothesis: any single failure bounded; any two visible successive failures operative --------


@st.composite
def harmonics(draw: st.DrawFn, a1_min: float = 0.0, a1_max: float = 600.0, a2_max: float = 250.0):  # type: ignore[no-untyped-def]
    return (
        draw(st.floats(a1_min, a1_max)),
        draw(st.floats(0.0, a2_max)),
        draw(st.floats(0.0, 2 * np.pi)),
        draw(st.floats(0.0, 2 * np.pi)),
    )


@given(
    kind=st.sampled_from(KINDS),
    lane=st.integers(0, 2),
    onset=st.integers(0, 150),
    rate=st.floats(100.0, 50000.0) | st.floats(-50000.0, -100.0),
    h=harmonics(a1_max=700.0, a2_max=200.0),  # keeps K_e * error <= i_max / 3
)
def test_any_single_failure_stays_within_bound(kind, lane, onset, rate, h) -> None:  # type: ignore[no-untyped-def]
    n = 260
    sched = LaneFaultSchedule.single(1, lane, kind, onset, drift_rate=rate)
    u = harmonic_command(n, *h)
    run = simulate_servovalve(CFG, u[:, None], sched, y0=u[0])
    err = float(run.fault_free_error_peak[0])
    # the bound's premise (the good lanes do not saturate); the harmonics drawn keep to it,
    # the largest of them within a hair of its edge, where the last bit can cross it
    assume(CFG.k_e * err <= CFG.i_max / 3.0)
    bound = CFG.single_failure_bound(err)
    assert run.transient_peak[0] <= bound
    assert run.false_shutdowns[0] == 0
    assert run.status[-1, 0] <= ServoStatus.ONE_LANE_DOWN


VISIBLE = [
    FaultKind.HARDOVER_POS,
    FaultKind.HARDOVER_NEG,
    FaultKind.DRIFT,
    FaultKind.LOSS_OF_SUPPLY,
    FaultKind.LOSS_OF_COMMAND,
]


@given(
    kinds=st.tuples(st.sampled_from(VISIBLE), st.sampled_from(VISIBLE)),
    lanes=st.permutations([0, 1, 2]),
    onset=st.integers(0, 100),
    gap=st.integers(80, 120),
    rates=st.tuples(st.floats(500.0, 50000.0), st.floats(500.0, 50000.0)),
    signs=st.tuples(st.sampled_from([-1.0, 1.0]), st.sampled_from([-1.0, 1.0])),
    h=harmonics(a1_min=400.0),
)
def test_two_visible_successive_failures_stay_operative(  # type: ignore[no-untyped-def]
    kinds, lanes, onset, gap, rates, signs, h
) -> None:
    n = onset + gap + 120
    kind = np.zeros((1, 3), dtype=np.int64)
    start = np.zeros((1, 3), dtype=np.int64)
    rate = np.zeros((1, 3))
    for j in range(2):
        kind[0, lanes[j]] = kinds[j]
        start[0, lanes[j]] = onset + j * gap
        rate[0, lanes[j]] = signs[j] * rates[j]
    sched = LaneFaultSchedule(kind=kind, onset=start, drift_rate=rate)
    run = simulate_servovalve(CFG, harmonic_command(n, *h)[:, None], sched)
    first, second, good = run.shut_down_at[0, lanes[0]], run.shut_down_at[0, lanes[1]], lanes[2]
    assert 0 <= first < onset + gap  # isolated before the second failure
    assert onset + gap <= second <= n - 41
    assert run.shut_down_at[0, good] == -1
    assert run.status[-1, 0] == ServoStatus.TWO_LANES_DOWN
    # the last lane alone tracks like the fault-free triplex (40 ms after the second shutdown)
    assert np.max(np.abs(run.y[-20:, 0] - run.y_fault_free[-20:, 0])) < DAC.lsb


# -- batch independence and configuration checks ----------------------------------------------


def test_batch_of_one_equals_large_batch(rng: np.random.Generator) -> None:
    b, n = 40, 150
    kind = rng.integers(0, len(FaultKind), size=(b, 3))
    onset = rng.integers(0, 120, size=(b, 3))
    rate = rng.uniform(-5000.0, 5000.0, size=(b, 3))
    cmds = rng.uniform(-300.0, 300.0, size=(1, b, 3)) + 500.0 * np.sin(W1 * CFG.dt * np.arange(n))[
        :, None, None
    ] * rng.uniform(0.0, 1.0, size=(1, b, 1))
    sched = LaneFaultSchedule(kind=kind, onset=onset, drift_rate=rate)
    big = simulate_servovalve(CFG, cmds, sched)
    for r in range(0, b, 7):
        one = simulate_servovalve(
            CFG,
            cmds[:, r : r + 1],
            LaneFaultSchedule(kind[r : r + 1], onset[r : r + 1], rate[r : r + 1]),
        )
        np.testing.assert_array_equal(one.y[:, 0], big.y[:, r])
        np.testing.assert_array_equal(one.shut_down_at[0], big.shut_down_at[r])
        np.testing.assert_array_equal(one.status[:, 0], big.status[:, r])


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"tau": 0.0}, ThresholdError, "tau"),
        ({"tau_v": -1e-4}, ConfigError, "tau_v"),
        ({"tau_v": 1e-3}, ConfigError, "tau_v"),
        ({"dt": float("nan")}, ThresholdError, "dt"),
        ({"substeps": 0}, ConfigError, "substeps"),
        ({"substeps": 2.5}, ConfigError, "substeps"),
        ({"substeps": 1, "tau_v": 1e-4}, ConfigError, "substeps"),
        ({"i_max": -1.0}, ThresholdError, "i_max"),
        ({"lane_rate": 0.0}, ThresholdError, "lane_rate"),
        ({"monitor_threshold": 0.0}, ThresholdError, "monitor_threshold"),
        ({"confirmation_time": -1.0}, ThresholdError, "confirmation_time"),
        ({"lane_gain": (1.0, 1.0)}, DimensionError, "lane_gain"),
        ({"lane_gain": (1.0, 1.0, 2.0)}, ConfigError, "lane_gain"),
        ({"lane_bias": (0.0, 0.0, 5.0)}, ConfigError, "lane_bias"),
        ({"supply_monitor": 1}, ConfigError, "supply_monitor"),
    ],
)
def test_invalid_config_raises(kwargs: dict[str, object], exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        ServovalveConfig(**kwargs)  # type: ignore[arg-type]


def test_invalid_inputs_raise() -> None:
    sv = TriplexServovalve(CFG)
    state = sv.initial_state(2)
    with pytest.raises(DimensionError, match="commands"):
        sv.step(state, np.zeros((3, 3)))
    with pytest.raises(DimensionError, match="faults"):
        sv.step(state, np.zeros((2, 3)), LaneFaults.none(3))
    with pytest.raises(ConfigError, match="hardover"):
        LaneFaults.none(1, hardover=[2, 0, 0])
    with pytest.raises(ConfigError, match="fault_free_error"):
        CFG.single_failure_bound(CFG.i_max / CFG.k_e)
    with pytest.raises(ConfigError, match="config"):
        TriplexServovalve("fast")  # type: ignore[arg-type]


def test_config_is_frozen() -> None:
    with pytest.raises(AttributeError):
        CFG.tau = 1.0  # type: ignore[misc]


def test_substep_mean_force_matches_a_fine_integration() -> None:
    # y_substeps is the mean force over each substep: a plant integrated on those substeps
    # sees the right impulse. Compare with the mean of a 16x finer run.
    coarse = TriplexServovalve(ServovalveConfig(substeps=4))
    fine = TriplexServovalve(ServovalveConfig(substeps=64))
    sc, sf = coarse.initial_state(1), fine.initial_state(1)
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(40):
        c = np.full((1, 3), rng.uniform(-800, 800))
        sc, oc = coarse.step(sc, c)
        sf, of = fine.step(sf, c)
        ref = of.y_substeps.reshape(1, 4, 16).mean(axis=2)
        worst = max(worst, float(np.abs(oc.y_substeps - ref).max()))
    # 0.30 N measured for command steps of up to 1600 N (2e-4 of the step; the end value itself
    # differs by 0.14 N between the two integrations, the RK4 error at 4 substeps).
    assert worst < 0.5


# -- the select over the command words that arrived ------------------------------------------


@given(c=st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3))
def test_select_is_the_mid_value_of_three_the_mean_of_two_the_one_of_one(c: list[float]) -> None:
    cmd = np.array([c] * 8)
    arrived = np.array([[(m >> j) & 1 for j in range(3)] for m in range(8)], dtype=bool)
    got = select_arrived(cmd, arrived)
    for m in range(8):
        a = [c[j] for j in range(3) if arrived[m, j]]
        want = sorted(a)[1] if len(a) == 3 else (a[0] + a[1]) / 2 if len(a) == 2 else sum(a)
        assert got[m] == want, (m, a)


def test_the_last_lane_follows_the_last_command_word() -> None:
    """Two command words missing: the lanes' select is the third word (before: the mid value of
    two 0x000 words and it, zero); with every word there, ``arrived`` changes no bit."""
    sv = TriplexServovalve(CFG)
    cmd = np.array([[0.0, 0.0, 300.0], [100.0, 120.0, 300.0]])
    arrived = np.array([[False, False, True], [True, True, True]])
    faults = LaneFaults.none(2, loss_of_command=[[True, True, False], [False] * 3])
    state, ref = sv.initial_state(2), sv.initial_state(2)
    for _ in range(40):  # 20 ms: 13 time constants of the actuator
        state, out = sv.step(state, cmd, faults, arrived)
        ref, ref_out = sv.step(ref, cmd, faults)
    assert out.y[0] == pytest.approx(300.0, rel=1e-3) and abs(ref_out.y[0]) < 1.0
    assert out.y[1] == ref_out.y[1] and np.array_equal(
        state.active, [[False, False, True], [True] * 3]
    )
    with pytest.raises(DimensionError, match=r"arrived: expected shape \(2, 3\), got \(2, 2\)"):
        sv.step(state, cmd, faults, np.ones((2, 2), dtype=bool))
    with pytest.raises(DimensionError, match=r"arrived: expected 2 dimension\(s\), got shape"):
        sv.step(state, cmd, faults, [True, True, True])


def test_an_open_coil_at_a_small_demand_is_shut_down_with_the_current_check() -> None:
    """An open coil in lane 2 under a 60 N harmonic command (its lane's demand well under the
    flows' 1 mA threshold, above ``current_threshold``): shut down; with the current check at
    the flows' threshold, as before, it stays latent."""
    n = 4000
    u = harmonic_command(n, 60.0, 0.0)
    cmd = np.repeat(u[:, None, None], 3, axis=2)
    sched = LaneFaultSchedule.single(1, 1, FaultKind.OPEN_COIL, onset=400)
    run = simulate_servovalve(CFG, cmd, sched)
    assert run.shut_down_at[0].tolist()[0] == -1 and run.shut_down_at[0, 2] == -1
    assert run.shut_down_at[0, 1] > 400
    old = dataclasses.replace(CFG, current_threshold=CFG.monitor_threshold)
    assert np.all(simulate_servovalve(old, cmd, sched).shut_down_at == -1)
