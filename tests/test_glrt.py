"""GLR detector: streaming vs naive recomputation, false-alarm rate, delay, calibration."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from triplex.errors import ConfigError, DimensionError, NonFiniteError, ThresholdError
from triplex.sensors.glrt import (
    GLRDetector,
    VarianceGLRDetector,
    bias_jump_signature,
    calibrate_threshold,
    glr_threshold,
    harmonic_signature,
    measurement_fault_signature,
    state_jump_signature,
    variance_glr_threshold,
)
from triplex.sensors.kalman import KalmanFilter, steady_state_filter


def _naive(e: np.ndarray, det: GLRDetector) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """O(W^2) per step: recompute every candidate's sums from the stored history (one run)."""
    g, w = det.signature, det.window
    vinv = np.linalg.inv(det.innovation_cov)
    info = det.information
    stats, thetas, sizes = [], [], []
    for k in range(e.shape[0]):
        best = (-np.inf, -1, np.zeros(g.shape[2]))
        for theta in range(max(0, k - w + 1), k + 1):
            d = sum(g[j - theta].T @ vinv @ e[j] for j in range(theta, k + 1))
            if not np.any(info[k - theta]):
                continue
            ci = np.linalg.pinv(info[k - theta], rcond=1e-9, hermitian=True)
            stat = float(d @ ci @ d)
            if stat > best[0]:
                best = (stat, theta, ci @ d)
        stats.append(best[0])
        thetas.append(best[1])
        sizes.append(best[2])
    return np.array(stats), np.array(thetas), np.array(sizes)


@pytest.mark.parametrize("case", ["identity", "random_2x2", "harmonic", "decaying"])
def test_streaming_equals_naive_recomputation(case: str, rng: np.random.Generator) -> None:
    w = 12
    if case == "identity":
        det = GLRDetector(w, 1e9, 2.0)
    elif case == "random_2x2":
        a = rng.standard_normal((2, 2))
        det = GLRDetector(w, 1e9, a @ a.T + np.eye(2), rng.standard_normal((w, 2, 2)))
    elif case == "harmonic":
        det = GLRDetector(w, 1e9, 1.0, harmonic_signature(w, 0.05, [3.0, 7.0]))
    else:
        det = GLRDetector(w, 1e9, 1.0, bias_jump_signature([[1.0]], [[1.0]], [[0.2]], w))
    e = rng.standard_normal((40, 3, det.dim))
    got = [det.update(e[t]) for t in range(40)]
    # C(a) of the harmonic signature is ill-conditioned at young ages (cond ~1e8): looser rtol
    rtol = 1e-6 if case == "harmonic" else 1e-9
    for run in range(3):
        stat, theta, size = _naive(e[:, run], det)
        np.testing.assert_allclose([r.statistic[run] for r in got], stat, rtol=rtol)
        np.testing.assert_array_equal([r.jump_time[run] for r in got], theta)
        np.testing.assert_allclose([r.jump_size[run] for r in got], size, rtol=1e-5, atol=1e-7)


def test_bias_signature_matches_filter_simulation() -> None:
    f, h = np.array([[1.0, 0.1], [0.0, 0.95]]), np.array([[1.0, 0.0]])
    ss = steady_state_filter(f, h, np.diag([1e-3, 1e-2]), [[0.1]])
    w, theta, b = 30, 5, 0.7
    g = bias_jump_signature(f, h, ss.K, w)
    kf = KalmanFilter(f, h, np.diag([1e-3, 1e-2]), [[0.1]], P0=ss.P_post)
    innov = []
    for k in range(theta + w):
        kf.predict()
        innov.append(kf.update([[b if k >= theta else 0.0]]).y[0, 0])
    np.testing.assert_allclose(innov[theta:], g[:, 0, 0] * b, rtol=1e-9, atol=1e-12)
    assert abs(g[-1, 0, 0]) < 0.1 * g[0, 0, 0]  # this filter follows the bias: signature decays


def test_ramp_and_state_signatures_match_filter_simulation() -> None:
    f, h = np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[1.0, 0.0]])
    q, r = np.diag([1e-4, 1e-3]), [[0.05]]
    ss = steady_state_filter(f, h, q, r)
    w, theta = 20, 3
    raw = harmonic_signature(w, 1.0, bias=False, ramp=True)
    g_ramp = measurement_fault_signature(f, h, ss.K, raw)
    g_state = state_jump_signature(f, h, ss.K, w)
    nu = np.array([0.3, -0.2])
    for kind in ("ramp", "state"):
        kf = KalmanFilter(f, h, q, r, P0=ss.P_post)
        x = np.zeros(2)
        innov = []
        for k in range(theta + w):
            kf.predict()
            if kind == "state" and k == theta:
                x = x + nu
            z = h @ x + (0.5 * (k - theta) if kind == "ramp" and k >= theta else 0.0)
            innov.append(kf.update(z[None, :]).y[0, 0])
            x = f @ x
        want = g_ramp[:, 0, 0] * 0.5 if kind == "ramp" else g_state[:, 0, :] @ nu
        np.testing.assert_allclose(innov[theta:], want, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("tail", [1e-2, 1e-3])
def test_per_step_false_alarm_rate_between_bounds(tail: float, rng: np.random.Generator) -> None:
    """Per-step rate: P(l(t, theta_hat) >= eps) at steps whose window is full (non-latched
    statistic), 1000 runs x 100 full-window steps = 1e5 samples."""
    w, runs, steps = 20, 1000, 119
    det = GLRDetector(w, glr_threshold(tail, 1), 1.0)
    hits = 0
    n = 0
    for t in range(steps):
        r = det.update(rng.standard_normal(runs))
        if t >= w - 1:
            hits += int(np.count_nonzero(r.statistic >= det.threshold))
            n += runs
    rate = hits / n
    assert n == 100_000
    assert tail < rate < w * tail


def test_variance_glr_false_alarm_rate_between_bounds(rng: np.random.Generator) -> None:
    w, runs, steps, tail = 20, 1000, 119, 1e-2
    det = VarianceGLRDetector(w, variance_glr_threshold(tail, w), 1.0)
    hits = n = 0
    for t in range(steps):
        r = det.update(rng.standard_normal(runs))
        if t >= w - 1:
            hits += int(np.count_nonzero(r.statistic >= det.threshold))
            n += runs
    assert tail < hits / n < w * tail


def test_bias_jump_detected_within_theoretical_delay(rng: np.random.Generator) -> None:
    """4 sigma jump, G = I: l(t, theta_hat) >= l(t, theta), and l at the true theta after n
    samples is noncentral chi-square(1, 16 n); so P(alarm within n) >= ncx2.sf(eps, 1, 16 n)."""
    w, runs, theta, size = 50, 4000, 60, 4.0
    eps = glr_threshold(1e-3 / w, 1)
    n95 = next(n for n in range(1, w) if scipy.stats.ncx2.sf(eps, 1, size**2 * n) >= 0.95)
    det = GLRDetector(w, eps, 1.0)
    for t in range(theta + n95):
        r = det.update(rng.standard_normal(runs) + (size if t >= theta else 0.0))
    ok = r.alarm & (r.alarm_time >= theta)
    false_before = r.alarm & (r.alarm_time < theta)
    assert false_before.mean() < 0.01
    assert ok.mean() >= 0.95 - 3.0 * np.sqrt(0.05 * 0.95 / runs)
    assert np.median(np.abs(r.jump_time[ok] - theta)) <= 1
    assert abs(np.median(r.jump_size[ok, 0]) - size) < 0.5


def test_alarm_latches_and_reset(rng: np.random.Generator) -> None:
    det = GLRDetector(10, 20.0, 1.0)
    for t in range(12):
        r = det.update([10.0 if t == 5 else 0.0, 0.0])
    assert r.alarm.tolist() == [True, False]
    assert r.statistic[0] < det.threshold  # the statistic itself is not latched
    assert (int(r.jump_time[0]), int(r.alarm_time[0]), float(r.jump_size[0, 0])) == (5, 5, 10.0)
    det.reset(np.array([True, False]))
    r = det.update([0.0, 0.0])
    assert not r.alarm.any() and int(r.alarm_time[0]) == -1
    det.reset()
    assert det.n_updates == 0
    r = det.update(np.zeros(3))  # a full reset forgets the batch size
    assert r.alarm.shape == (3,)


def test_partial_reset_equals_fresh(rng: np.random.Generator) -> None:
    e = rng.standard_normal((30, 2))
    det = GLRDetector(8, 5.0, 1.0, harmonic_signature(8, 0.1, [2.0]))
    for t in range(10):
        det.update(e[t])
    det.reset(np.array([True, False]))
    fresh = GLRDetector(8, 5.0, 1.0, harmonic_signature(8, 0.1, [2.0]))
    for t in range(10, 30):
        a = det.update(e[t])
        b = fresh.update(e[t, :1])
        np.testing.assert_allclose(a.statistic[:1], b.statistic, rtol=1e-12)
        np.testing.assert_array_equal(a.jump_time[:1] - 10, b.jump_time)


def test_calibrated_threshold_gives_wanted_rate_on_fresh_seeds() -> None:
    w, target = 20, 1e-2
    det = GLRDetector(w, 1.0, 1.0)
    cal = calibrate_threshold(det, target, n_runs=1000, n_steps=60, seed=11)
    assert cal.per_candidate < cal.threshold < cal.bonferroni
    check = GLRDetector(w, cal.threshold, 1.0)
    rng = np.random.default_rng(np.random.SeedSequence(12345))
    hits = n = 0
    for t in range(80):
        r = check.update(rng.standard_normal(2000))
        if t >= w - 1:
            hits += int(np.count_nonzero(r.statistic >= cal.threshold))
            n += 2000
    assert 0.8 * target < hits / n < 1.25 * target


def test_batch_of_one_equals_batch_of_1e5() -> None:
    rng = np.random.default_rng(7)
    runs, steps, w = 100_000, 25, 10
    e = rng.standard_normal((steps, runs))
    e[15:, ::3] += 3.0
    big = GLRDetector(w, 12.0, 1.0)
    smalls = [GLRDetector(w, 12.0, 1.0) for _ in range(3)]
    picks = [0, 3, 99_999]
    for t in range(steps):
        rb = big.update(e[t])
        for s, i in zip(smalls, picks, strict=True):
            rs = s.update(e[t, i : i + 1])
            np.testing.assert_allclose(rb.statistic[i], rs.statistic[0], rtol=1e-12)
            assert rb.alarm[i] == rs.alarm[0] and rb.jump_time[i] == rs.jump_time[0]
            np.testing.assert_allclose(rb.jump_size[i], rs.jump_size[0], rtol=1e-12)
    assert rb.alarm[0] and rb.alarm[3]


SMALLEST = float(np.nextafter(0.0, 1.0))  # the smallest threshold > 0: legal
# Every constructor argument of both detectors, (window, threshold, innovation_cov): the exact
# class (a window is a count, a ConfigError, not its ThresholdError subclass) and the message.
COMMON_INVALID = [
    ((0, 10.0, 1.0), ConfigError, r"^window: expected an integer >= 1 .*got 0$"),
    ((-3, 10.0, 1.0), ConfigError, r"^window: expected an integer >= 1 .*got -3$"),
    ((2.5, 10.0, 1.0), ConfigError, r"^window: expected an integer >= 1 .*got 2\.5$"),
    ((True, 10.0, 1.0), ConfigError, r"^window: expected an integer >= 1 .*got True$"),
    (("10", 10.0, 1.0), ConfigError, r"^window: expected an integer >= 1 .*got '10'$"),
    ((None, 10.0, 1.0), ConfigError, r"^window: expected an integer >= 1 .*got None$"),
    ((10, 0.0, 1.0), ThresholdError, r"^threshold: expected a finite number > 0, got 0\.0$"),
    ((10, -SMALLEST, 1.0), ThresholdError, r"^threshold: expected a finite number > 0"),
    ((10, -1.0, 1.0), ThresholdError, r"^threshold: expected a finite number > 0"),
    ((10, np.nan, 1.0), ThresholdError, r"^threshold: expected a finite number > 0, got nan"),
    ((10, np.inf, 1.0), ThresholdError, r"^threshold: expected a finite number > 0, got inf"),
    ((10, "x", 1.0), ThresholdError, r"^threshold: expected a positive number, got 'x'"),
    ((10, None, 1.0), ThresholdError, r"^threshold: expected a positive number, got None"),
    ((10, 10.0, -1.0), ConfigError, "^innovation_cov: .*not positive definite"),
    ((10, 10.0, 0.0), ConfigError, "^innovation_cov: .*not positive definite"),
    ((10, 10.0, [[1.0, 2.0], [2.0, 1.0]]), ConfigError, "^innovation_cov: .*not positive definite"),
    ((10, 10.0, [[1.0, 0.1], [0.0, 1.0]]), ConfigError, "^innovation_cov: .*not symmetric"),
    (
        (10, 10.0, np.ones((2, 3))),
        DimensionError,
        r"^innovation_cov: expected a scalar or a square",
    ),
    ((10, 10.0, np.ones((1, 1, 1))), DimensionError, "^innovation_cov: expected a scalar or"),
    ((10, 10.0, SMALLEST), ConfigError, "^innovation_cov: .*with a finite inverse"),
    ((10, 10.0, np.nan), NonFiniteError, "^innovation_cov: expected finite values"),
    ((10, 10.0, np.inf), NonFiniteError, "^innovation_cov: expected finite values"),
    ((10, 10.0, 1.0 + 0.5j), DimensionError, "^innovation_cov: expected real numbers, .*complex"),
    ((10, 10.0, True), DimensionError, "^innovation_cov: expected real numbers, .*bool"),
    ((10, 10.0, "1.0"), DimensionError, "^innovation_cov: expected real numbers, .*<U3"),
]
SIGNATURE_INVALID = [
    (
        (10, 10.0, 1.0, np.ones((9, 1, 1))),
        DimensionError,
        r"^signature: expected shape \(10, 1, p\)",
    ),
    (
        (10, 10.0, np.eye(2), np.ones((10, 1, 1))),
        DimensionError,
        r"^signature: expected shape \(10, 2, p\)",
    ),
    ((10, 10.0, 1.0, np.ones((10, 1, 0))), DimensionError, "^signature: expected shape"),
    ((10, 10.0, 1.0, np.ones((10, 1))), DimensionError, "^signature: expected shape"),
    ((10, 10.0, 1.0, np.zeros((10, 1, 1))), ConfigError, "^signature: the jump leaves no trace"),
    ((10, 10.0, 1.0, np.full(10, np.nan)), NonFiniteError, "^signature: expected finite values"),
    ((10, 10.0, 1.0, np.ones(10) * 1j), DimensionError, "^signature: expected real numbers"),
    ((10, 10.0, 1.0, np.ones(10, dtype=bool)), DimensionError, "^signature: expected real numbers"),
]


@pytest.mark.parametrize(("args", "error", "match"), COMMON_INVALID + SIGNATURE_INVALID)
def test_invalid_arguments_of_the_mean_glr(
    args: tuple[object, ...], error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match) as exc:
        GLRDetector(*args)  # type: ignore[arg-type]
    assert type(exc.value) is error


@pytest.mark.parametrize(("args", "error", "match"), COMMON_INVALID)
def test_invalid_arguments_of_the_variance_glr(
    args: tuple[object, ...], error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match) as exc:
        VarianceGLRDetector(*args)  # type: ignore[arg-type]
    assert type(exc.value) is error


@pytest.mark.parametrize("cls", [GLRDetector, VarianceGLRDetector])
def test_the_smallest_legal_arguments_are_taken(cls: type) -> None:
    det = cls(1, SMALLEST, 1e-300)  # window 1, the smallest positive threshold
    assert det.window == 1 and det.threshold == SMALLEST
    assert det.update([0.0]).alarm.tolist() == [False]  # statistic 0 < threshold


def test_update_shape_checks() -> None:
    det = GLRDetector(5, 10.0, np.eye(2))
    with pytest.raises(DimensionError, match=r"e: expected shape \(B, 2\)"):
        det.update(np.zeros(3))
    det.update(np.zeros((3, 2)))
    with pytest.raises(DimensionError, match="expected 3 runs"):
        det.update(np.zeros((4, 2)))
    with pytest.raises(ThresholdError, match="false_alarm"):
        glr_threshold(1.5, 1)
    with pytest.raises(ConfigError, match="fewer than 10 expected exceedances"):
        calibrate_threshold(GLRDetector(5, 1.0, 1.0), 1e-6, n_runs=10)


def test_the_variance_floor_is_exact_at_and_above_it_and_below_it_elsewhere() -> None:
    """The sensor monitor's pairs run the variance GLR with a floor (their threshold): a row
    whose exact statistic is at or above the floor gets the exact statistic, jump time and
    lambda; a row below it a statistic below the floor (no logarithm taken). Faults, a partial
    reset, and a floor equal to a statistic a row reaches exactly (the boundary) included."""
    from triplex.sensors._glrt_kernels import _variance_core, _variance_rows

    w, steps, rows = 30, 120, 40
    rng = np.random.default_rng(12)
    e = rng.standard_normal((steps, rows, 1)) * np.sqrt(2.0)
    e[60:, ::4] *= 2.5
    vinv = np.array([[0.5]])
    states = [[np.zeros((rows, w)), np.zeros(rows, np.int64), np.full(rows, -1, np.int64)]
              for _ in range(2)]  # fmt: skip
    outs = [(np.empty(rows), np.empty(rows, np.int64), np.empty(rows)) for _ in range(2)]
    above = below = 0
    for t in range(steps):
        if t == 90:
            for st in states:
                st[0][::7] = 0.0
                st[1][::7] = t
        _variance_rows(0, rows, states[0][0], e[t], vinv, states[0][1], t, states[0][2],
                       *outs[0])  # fmt: skip
        # the floor: 25, or at t == 75 the exact statistic of faulted row 4 (the boundary)
        floor = float(outs[0][0][4]) if t == 75 else 25.0
        _variance_core(0, rows, states[1][0], e[t], vinv, states[1][1], t, states[1][2],
                       floor, *outs[1])  # fmt: skip
        assert np.array_equal(states[0][0], states[1][0])
        on = outs[0][0] >= floor
        for a, b in zip(outs[0], outs[1], strict=True):
            assert np.array_equal(a[on], b[on]), t
        assert np.all(outs[1][0][~on] < floor), t
        above += int(on.sum())
        below += int((~on).sum())
    assert above > 100 and below > 1000
