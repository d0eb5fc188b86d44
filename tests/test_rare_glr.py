"""Rare false alarms and missed detections of plane 1's tests, against brute force and theory.

Default runs are small (each test a second or two) at rates near 1e-2, where brute force is
cheap, and at rates brute force cannot reach, against closed forms; the brute-force
comparisons at 1e-3 and 1e-4 are ``slow`` (and ``benchmarks/rare.py`` prints them all).
Brute force uses other seeds (stage 9) than importance sampling (stage 0).

A comparison with brute force is a two-sample test: the difference within 3 standard errors
of the two estimates combined (a correct estimator fails it with probability 0.3 %).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats

from triplex.errors import ConfigError
from triplex.quantizer import Quantizer
from triplex.rare import (
    CrossEntropy,
    Estimate,
    Tilt,
    binomial_estimate,
    cross_entropy,
    estimate_event,
    fault_score,
    glr_statistics,
    jump_tilt,
    monitor_trace,
    pair_functionals,
    per_step_estimate,
    run_seeds,
    standard_normals,
)
from triplex.sensors.glrt import GLRDetector
from triplex.sensors.monitor import SensorMonitorConfig


def _agree(a: Estimate, b: Estimate, k: float = 3.0) -> bool:
    return abs(a.p - b.p) <= k * math.hypot(a.se, b.se)


def _last_step(det: GLRDetector):  # type: ignore[no-untyped-def]
    return lambda z: glr_statistics(det, z)[:, -1]


def test_one_candidate_is_chi_square_at_1e_9() -> None:
    """W = 1: l = e^2 / V is chi-square with 1 dof; at eps = 37 its tail is 1.1e-9. The two
    dominating points (+/- sqrt(eps)) give the estimate within its interval of the exact tail,
    with a relative error under 10 % from 1000 runs (brute force would need 1e11; measured
    8.5 %, 487 event runs of effective size 121)."""
    eps = 37.0
    det = GLRDetector(window=1, threshold=eps, innovation_cov=4.0)  # e = 2 z: l = e^2 / V
    exact = float(scipy.stats.chi2.sf(eps, 1))
    tilt = jump_tilt(1, eps, 1, variance=4.0, functionals=[[2.0]])
    e = estimate_event(lambda z: glr_statistics(det, 2.0 * z)[:, -1], eps, tilt, 1, 1000,
                       entropy=1, weight_bound=tilt.halfspace_weight_bound())  # fmt: skip
    assert e.interval[0] <= exact <= e.interval[1]
    assert e.rel_error < 0.10 and e.ess_events > 100


def test_the_window_lies_between_its_candidate_bounds_at_1e_8() -> None:
    """W = 20, last step, eps = 34: one candidate's chi-square tail (a lower bound of the
    union) and W times it (Bonferroni, an upper bound) bracket the estimate's interval."""
    w, eps = 20, 34.0
    tail = float(scipy.stats.chi2.sf(eps, 1))
    e = estimate_event(_last_step(GLRDetector(w, eps, 1.0)), eps, jump_tilt(w, eps, w), w, 1000,
                       entropy=2)  # fmt: skip
    assert tail < e.interval[0] and e.interval[1] < w * tail
    assert e.rel_error < 0.10


def test_the_glr_per_step_rate_near_1e_2_agrees_with_brute_force() -> None:
    w, eps = 20, 9.0
    det = GLRDetector(w, eps, 1.0)
    z = standard_normals(run_seeds(11, 1000, stage=9), 400, 1)
    bf = per_step_estimate(glr_statistics(det, z)[:, w - 1 :] >= eps)
    e = estimate_event(_last_step(det), eps, jump_tilt(w, eps, w), w, 1000, entropy=3)
    assert 0.01 < bf.p < 0.03 and _agree(e, bf)
    assert e.interval[0] < bf.interval[1] and bf.interval[0] < e.interval[1]


def test_the_glr_per_run_rate_near_1e_2_agrees_with_brute_force() -> None:
    """An alarm anywhere in a run of 100 steps: the mixture over every interval of the run
    (one per candidate of every step, both signs)."""
    w, eps, n = 20, 16.0, 100
    det = GLRDetector(w, eps, 1.0)
    z = standard_normals(run_seeds(12, 20000, stage=9), n, 1)
    hits = int((glr_statistics(det, z).max(axis=1) >= eps).sum())
    bf = binomial_estimate(hits, 20000)
    tilt = jump_tilt(w, eps, n, ends=range(n))
    e = estimate_event(lambda x: glr_statistics(det, x).max(axis=1), eps, tilt, n, 1000,
                       entropy=4)  # fmt: skip
    assert 0.01 < bf.p < 0.05 and _agree(e, bf)


def _pair_config(threshold: float, lsb: float) -> SensorMonitorConfig:
    """The monitor's pairs as the mean GLR alone (bias signature, no variance test, no
    analytical check): each pair's Kalman filter and its GLR test."""
    return SensorMonitorConfig(window=20, harmonics=(), variance_test=False, lsb=lsb,
                               threshold=threshold, analytical=False)  # fmt: skip


@pytest.mark.parametrize("adc", [False, True])
def test_the_monitor_pairs_near_1e_2_agree_with_brute_force(adc: bool) -> None:
    """Three sensors' noise (5 um) into the monitor, any pair alarming at the last step; with
    the ADC (12 bits over +/- 5 mm, 2.4 um steps) the noise passes the converter as in the
    system, and the half-spaces are approximate: the estimate is still unbiased."""
    eps = 10.5
    cfg = _pair_config(eps, 10e-3 / 4096 if adc else 0.0)
    q = Quantizer(12, 5e-3) if adc else None
    z = standard_normals(run_seeds(13, 600, stage=9), 300, 3)
    alarms = monitor_trace(cfg, z, adc=q).pair_alarm[:, 19:].any(axis=2)
    bf = per_step_estimate(alarms)
    tilt = jump_tilt(20, eps, 20, functionals=pair_functionals(cfg.noise_std),
                     variance=cfg.pair_noise_var)  # fmt: skip

    def score(x: np.ndarray) -> np.ndarray:
        return monitor_trace(cfg, x, adc=q).pair_alarm[:, -1].any(axis=1).astype(float)

    e = estimate_event(score, 1.0, tilt, 20, 1000, entropy=5)
    assert 0.01 < bf.p < 0.05 and _agree(e, bf)


def test_a_missed_detection_agrees_with_brute_force_and_its_bound() -> None:
    """A jump of 1.8 sigma for 8 samples (onset at 30 of a window of 20): missed ~2e-2. The
    cross-entropy tilt (cancel part of the fault over the delay) gives brute force's answer,
    below the noncentral chi-square bound of the true onset's candidate."""
    w, eps, size, onset, delay = 20, 12.0, 1.8, 30, 7
    n = onset + delay + 1
    det = GLRDetector(w, eps, 1.0)
    score = fault_score(det, size, onset)
    bound = float(scipy.stats.ncx2.cdf(eps, 1, size**2 * (delay + 1)))
    z = standard_normals(run_seeds(14, 10000, stage=9), n, 1)
    bf = binomial_estimate(int((score(z) > -eps).sum()), 10000)
    ce = cross_entropy(score, -eps, n, onset, n, settings=CrossEntropy(runs=500), entropy=6)
    assert ce.reached and -size < float(ce.shift[0]) < 0.0
    e = estimate_event(score, -eps, ce.tilt, n, 1000, entropy=7)
    assert 0.01 < bf.p < 0.05 and _agree(e, bf)
    assert bf.interval[0] <= bound and e.interval[0] <= bound


def test_a_rare_missed_detection_at_1e_6_is_below_its_bound() -> None:
    """A jump of 2.5 sigma over 8 samples: the closed-form bound is 2.5e-5 (the true onset's
    candidate alone); the estimate lies below it, with a relative error under 15 %."""
    w, eps, size, onset, delay = 20, 12.0, 2.5, 30, 7
    n = onset + delay + 1
    score = fault_score(GLRDetector(w, eps, 1.0), size, onset)
    bound = float(scipy.stats.ncx2.cdf(eps, 1, size**2 * (delay + 1)))
    ce = cross_entropy(score, -eps, n, onset, n, settings=CrossEntropy(runs=500), entropy=8)
    e = estimate_event(score, -eps, ce.tilt, n, 2000, entropy=9)
    assert ce.reached and len(ce.levels) >= 2
    assert 1e-7 < e.p and e.interval[1] < bound and e.rel_error < 0.15


def test_cross_entropy_finds_the_conditional_mean_of_a_half_space() -> None:
    """Event: the mean of 10 samples >= 1.2 (P = 7.7e-5). The best shift in the family is
    E[z | event] = phi(r) / (sqrt(10) Q(r)) per sample, r = 1.2 sqrt(10) (inverse Mills ratio);
    from 2000 runs a stage, within 3 %. The levels rise to the target and stop there; the
    estimate from 1000 fresh runs covers the exact tail."""
    n, c = 10, 1.2
    r = c * math.sqrt(n)
    best = scipy.stats.norm.pdf(r) / scipy.stats.norm.sf(r) / math.sqrt(n)
    res = cross_entropy(lambda z: z[:, :, 0].mean(axis=1), c, n, 0, n, entropy=3)
    assert res.reached and res.levels[-1] == c
    assert all(a < b for a, b in zip(res.levels, res.levels[1:], strict=False))
    assert abs(float(res.shift[0]) - best) < 0.03 * best
    assert res.runs == 2000 * len(res.levels)
    e = estimate_event(lambda z: z[:, :, 0].mean(axis=1), c, res.tilt, n, 1000, entropy=4)
    exact = float(scipy.stats.norm.sf(r))
    assert e.interval[0] <= exact <= e.interval[1] and e.rel_error < 0.10


def test_cross_entropy_with_too_few_stages_says_so() -> None:
    res = cross_entropy(lambda z: z[:, :, 0].mean(axis=1), 2.0, 10, 0, 10,
                        settings=CrossEntropy(runs=200, max_stages=1), entropy=3)  # fmt: skip
    assert not res.reached and len(res.levels) == 1 and res.levels[0] < 2.0


def test_cross_entropy_on_a_symmetric_glr_with_mirror() -> None:
    """The GLR's last-step statistic with a shift over the whole window, mirrored: the fit
    is a positive shift and the estimate agrees with the dominating-point mixture's."""
    w, eps = 20, 20.0
    score = _last_step(GLRDetector(w, eps, 1.0))
    res = cross_entropy(score, eps, w, 0, w, settings=CrossEntropy(runs=1000, mirror=True),
                        entropy=5)  # fmt: skip
    assert res.reached and float(res.shift[0]) > 0.0 and res.tilt.components == 2
    a = estimate_event(score, eps, res.tilt, w, 2000, entropy=6)
    b = estimate_event(score, eps, jump_tilt(w, eps, w), w, 2000, entropy=7)
    assert _agree(a, b)


def test_the_same_seed_gives_the_same_estimate_bit_for_bit() -> None:
    w, eps = 10, 15.0
    score = _last_step(GLRDetector(w, eps, 1.0))
    tilt = jump_tilt(w, eps, w)
    a = estimate_event(score, eps, tilt, w, 300, entropy=3, chunk=300)
    b = estimate_event(score, eps, tilt, w, 300, entropy=3, chunk=7)  # other chunks
    assert a == b
    c1 = cross_entropy(score, eps, w, 0, w, settings=CrossEntropy(runs=300, mirror=True))
    c2 = cross_entropy(score, eps, w, 0, w, settings=CrossEntropy(runs=300, mirror=True, chunk=64))
    assert c1.shift.tobytes() == c2.shift.tobytes() and c1.levels == c2.levels


def test_the_dominating_points_are_the_alarm_boundary() -> None:
    """Each component's shift puts exactly its own candidate at the threshold (l = eps)."""
    w, eps, n = 6, 12.0, 9
    tilt = jump_tilt(w, eps, n, ends=range(n))
    det = GLRDetector(w, 1e9, 1.0)
    for j in range(tilt.components):
        z = np.zeros((1, n, 1))
        z[0, tilt.start[j] : tilt.stop[j], 0] = tilt.shift[j, 0]
        stat = glr_statistics(det, z)[0]
        assert math.isclose(stat[tilt.stop[j] - 1], eps, rel_tol=1e-12)
    assert tilt.components == 2 * sum(min(t + 1, w) for t in range(n))


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ConfigError, match="ends"):
        jump_tilt(5, 9.0, 5, ends=[5])
    with pytest.raises(ConfigError, match="non-zero"):
        jump_tilt(5, 9.0, 5, functionals=[[0.0]])
    with pytest.raises(ConfigError, match="start, stop"):
        cross_entropy(lambda z: z[:, 0, 0], 1.0, 5, 3, 3)
    with pytest.raises(ConfigError, match="rho"):
        CrossEntropy(runs=5, rho=0.1)
    with pytest.raises(ConfigError, match="weight: expected a probability"):
        Tilt.shift_over(0, 1, [1.0]).defensive(1.0)


def _inside(e: Estimate, bf: Estimate) -> bool:
    """The weighted estimate inside the brute-force interval, with the weighted standard error
    at most 0.7 of brute force's: a correct estimator passes at least 89 % of the time
    (``|z| < 1.96 / sqrt(1 + 0.7^2)``), so a failure says more than chance."""
    assert e.se <= 0.7 * bf.se, (e.se, bf.se)
    return bf.interval[0] <= e.p <= bf.interval[1]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("eps", "lo", "hi", "runs"),
    [(11.2, 5e-3, 2e-2, 400_000), (15.9, 5e-4, 2e-3, 60_000), (20.7, 5e-5, 2e-4, 4000)],
)
def test_the_glr_per_step_rate_at_three_levels_is_inside_brute_force(
    eps: float, lo: float, hi: float, runs: int
) -> None:
    """W = 50 (``benchmarks/rare.py``'s levels): 20,000 brute-force runs of 1000 steps (1.9e7
    step samples) against weighted runs of 50 steps, as many as make the weighted standard
    error at most 0.7 of brute force's (near 1e-2 as many run-steps as brute force; near
    1e-4, 4000 runs: 4,755 times fewer samples, 100 times fewer run-steps): the estimate
    inside the brute-force interval."""
    w = 50
    det = GLRDetector(w, eps, 1.0)
    fr = []
    for c in range(20):
        z = standard_normals(run_seeds(100 + c * 1000, 1000, stage=9), 1000, 1)
        fr.append(glr_statistics(det, z)[:, w - 1 :] >= eps)
    bf = per_step_estimate(np.concatenate(fr))
    e = estimate_event(_last_step(det), eps, jump_tilt(w, eps, w), w, runs, entropy=10)
    assert lo < bf.p < hi
    assert _inside(e, bf)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("eps", "lo", "hi", "runs"),
    [(13.25, 5e-3, 2e-2, 300_000), (18.0, 5e-4, 2e-3, 40_000), (23.7, 3e-5, 2e-4, 4000)],
)
def test_the_monitor_pairs_at_three_levels_are_inside_brute_force(
    eps: float, lo: float, hi: float, runs: int
) -> None:
    """The sensor monitor's pairs at W = 50 (bias signature, any pair): 20,000 brute-force
    runs of 1000 steps against weighted runs of 50 steps; near 1e-4, 4000 runs (4,755 times
    fewer samples, 100 times fewer run-steps). The estimate inside the brute-force interval."""
    cfg = SensorMonitorConfig(window=50, harmonics=(), variance_test=False, lsb=0.0,
                              threshold=eps, analytical=False)  # fmt: skip
    fr = []
    for c in range(20):
        z = standard_normals(run_seeds(200 + c * 1000, 1000, stage=9), 1000, 3)
        fr.append(monitor_trace(cfg, z).pair_alarm[:, 49:].any(axis=2))
    bf = per_step_estimate(np.concatenate(fr))
    tilt = jump_tilt(50, eps, 50, functionals=pair_functionals(cfg.noise_std),
                     variance=cfg.pair_noise_var)  # fmt: skip

    def score(x: np.ndarray) -> np.ndarray:
        return monitor_trace(cfg, x).pair_alarm[:, -1].any(axis=1).astype(float)

    e = estimate_event(score, 1.0, tilt, 50, runs, entropy=11)
    assert lo < bf.p < hi
    assert _inside(e, bf)
