"""The signature tilt (:mod:`triplex.rare.signature`): its closed-form weights are exact (equal
to a finite mixture's where the spheres are points, and to the Bessel form of ``Phi``), the
physics draws what it weighs bit for bit, and the weighted estimate of plane 1's flags agrees
with brute force where brute force is affordable."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import special

from triplex.errors import ConfigError, DimensionError
from triplex.quantizer import Quantizer
from triplex.rare import (
    SignatureTilt,
    Tilt,
    binomial_estimate,
    log_weights,
    monitor_trace,
    sensor_patterns,
    standard_normals,
    weighted_estimate,
)
from triplex.rare._signature_kernels import log_phi
from triplex.rare.tilt import COMPONENT, run_children
from triplex.sensors.monitor import isolation_logic
from triplex.system import reference_system, simulate
from triplex.system.physics import _Streams


@pytest.mark.parametrize("rank", [1, 3, 5])
@pytest.mark.parametrize("x", [1e-3, 0.5, 1.0 - 1e-9, 1.0, 1.0 + 1e-9, 2.0, 7.5, 30.0, 300.0])
def test_log_phi_is_the_bessel_form_on_both_sides_of_its_series(rank: int, x: float) -> None:
    """``E exp(x u_1)`` over the unit sphere of R^rank is ``Gamma(rank/2) (2/x)^nu I_nu(x)``,
    ``nu = rank/2 - 1`` (scipy's exponentially scaled ``ive``)."""
    nu = rank / 2 - 1
    if x < 1.0:  # the Bessel series term by term, from log-gammas: Phi - 1 without cancelling
        n = np.arange(1, 30)
        terms = np.exp(2 * n * np.log(x / 2) - special.gammaln(n + 1)
                       - special.gammaln(n + nu + 1) + special.gammaln(nu + 1))  # fmt: skip
        want = np.log1p(terms.sum())
    else:
        want = x + np.log(special.ive(nu, x) * special.gamma(rank / 2) * (2 / x) ** nu)
    assert log_phi(rank, x) == pytest.approx(want, rel=1e-12, abs=1e-15)


def _point_tilt(t: SignatureTilt) -> Tilt:
    """The finite mixture a rank-1 signature tilt is: on a bias-only signature every sphere is
    two points, ``+/- r c / sqrt(a + 1)`` on each candidate's steps."""
    start, stop, shift, prob = [t.steps], [t.steps], [np.zeros(3)], [t.defensive]
    ages = t._ages
    for c in range(t.patterns.shape[0]):
        for end in range(t.first, t.steps):
            here = ages[ages <= end]
            for a in here:
                for sign in (1.0, -1.0):
                    start.append(end - a)
                    stop.append(end + 1)
                    shift.append(sign * t.radius * t.patterns[c, 0] / np.sqrt(a + 1))
                    pi = (1 - t.defensive) / t.patterns.shape[0] / (t.steps - t.first)
                    prob.append(pi / len(here) / 2)
    return Tilt(np.array(start), np.array(stop), np.array(shift), None, np.array(prob))


def test_on_a_bias_signature_the_weights_are_the_finite_mixtures() -> None:
    """Window 20, every 3rd age from 16, 30 steps from step 4: the closed form (cosh) equals
    :func:`triplex.rare.log_weights` of the same mixture written out point by point."""
    t = SignatureTilt(np.ones((20, 1)), radius=3.0, steps=30, first=4, defensive=0.2, age_step=3)
    seeds = list(range(40))
    z, draws = t.tilted(seeds)
    got = t.log_weights(z, draws)
    want = log_weights(z, _point_tilt(t))
    assert np.allclose(got, want, rtol=1e-12, atol=1e-12)
    assert np.array_equal(t.log_weights(z), got)  # with or without each run's own component
    # a run is tilted when its component child's first uniform is at least ``defensive``
    first = [np.random.default_rng(run_children(s, (COMPONENT,))[0]).random() for s in seeds]
    assert np.array_equal(draws.pattern >= 0, np.array(first) >= 0.2)
    assert t.components == (_point_tilt(t).components - 1) // 2


def test_the_draws_sit_on_their_spheres_and_the_spread_moves_them() -> None:
    cfg = reference_system().monitor
    t = SignatureTilt.for_monitor(cfg, 300, spread=0.05)
    z, d = t.tilted(list(range(60)))
    for b in np.flatnonzero(d.pattern >= 0):
        lo, hi = d.start[b], d.stop[b]
        a = hi - 1 - lo
        y = z[b, lo:hi] @ t.patterns[d.pattern[b], 0]
        v = t._basis[a, :, : t.rank(a)].T @ (t.signature[: a + 1].T @ y)
        assert np.allclose(v, d.target[b, 0, : t.rank(a)], rtol=0, atol=1e-9)
        assert abs(np.sqrt(v @ v) - t.radius) < 0.05 * 6
    assert t.radius**2 == pytest.approx(64.28, abs=0.01)  # eps V / (1.5 sigma^2), eps = 47.27


def test_the_physics_draws_what_the_tilt_weighs_and_a_run_alone_is_its_row() -> None:
    system = reference_system()
    n = 60
    t = SignatureTilt.for_monitor(system.monitor, n, defensive=0.3)
    seeds = [5, 6, 7, np.random.SeedSequence(4, spawn_key=(1, 2))]
    st = _Streams(seeds, 3, block=16, fault_draws=False, tilt=t)
    got = np.stack([st.draw(k)[0] for k in range(n)], axis=1)
    want, draws = t.tilted(seeds)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
    assert st.block >= n  # whole runs in one block
    r = simulate(system, duration=n * system.loop.controller.dt, seeds=seeds, tilt=t)
    assert np.array_equal(r.metrics["log_weight"], t.log_weights(want, draws))
    alone = simulate(system, duration=n * system.loop.controller.dt, seeds=[7], tilt=t)
    for k, v in alone.metrics.items():
        assert np.array_equal(v.view(np.int64), r.metrics[k][2:3].view(np.int64)), k


def test_bad_signature_tilts_are_one_line_errors() -> None:
    sig = np.ones((5, 1))
    with pytest.raises(ConfigError, match=r"patterns: expected each pattern pair orthonormal"):
        SignatureTilt(sig, 1.0, 10, patterns=2 * sensor_patterns())
    with pytest.raises(DimensionError, match=r"patterns: expected \(P, 2, 3\)"):
        SignatureTilt(sig, 1.0, 10, patterns=np.eye(3))
    with pytest.raises(ConfigError, match=r"defensive: expected a probability in \(0, 1\)"):
        SignatureTilt(sig, 1.0, 10, defensive=1.0)
    with pytest.raises(ConfigError, match=r"first"):
        SignatureTilt(sig, 1.0, 10, first=10)
    t = SignatureTilt(sig, 1.0, 10)
    with pytest.raises(
        ConfigError, match=r"needs each run's 10 steps in one block, got steps 0 .. 8"
    ):
        t.apply_block(np.zeros((1, 9, 3)), 0, 9, t.prepare([1]))
    with pytest.raises(ConfigError, match=r"built for runs of 10 steps, the run has 11"):
        t.run_log_weights([1], 11)
    system = reference_system()
    with pytest.raises(ConfigError, match=r"a SignatureTilt of runs of 10 frames, the run has 20"):
        simulate(system, duration=0.01, tilt=t)


N_STEPS = 200


def _flags(cfg: object, z: np.ndarray) -> np.ndarray:
    off = 1.8e-3 * np.sin(135.72 * 5e-4 * np.arange(N_STEPS))
    tr = monitor_trace(cfg, z, offset=off, adc=Quantizer(12, 5e-3))  # type: ignore[arg-type]
    return np.asarray((isolation_logic(tr.pair_alarm) >= 0).any(axis=1))


def _check_level(
    threshold: float, bf_runs: int, is_runs: int, inside: bool = True
) -> tuple[float, float]:
    """Plane 1's flags (two pairs of three, eq. 11) over 200 steps of the reference monitor
    with its mean test's threshold lowered: brute force and the signature tilt agree (their
    difference within 2.576 standard errors, 99 %) and, if ``inside``, the weighted estimate
    lies inside the brute-force 95 % interval; returns (P, brute-force over weighted runs)."""
    cfg = dataclasses.replace(
        reference_system().monitor, analytical=False, threshold=threshold, variance_threshold=60.0
    )
    seen = 0
    for lo in range(0, bf_runs, 20000):  # in chunks: 200,000 runs' draws are 1 GB at once
        seeds = [np.random.SeedSequence(9, spawn_key=(int(threshold), i))
                 for i in range(lo, min(bf_runs, lo + 20000))]  # fmt: skip
        seen += int(_flags(cfg, standard_normals(seeds, N_STEPS, 3)).sum())
    bf = binomial_estimate(seen, bf_runs)
    t = SignatureTilt.for_monitor(cfg, N_STEPS)
    seeds = [np.random.SeedSequence(11, spawn_key=(int(threshold), i)) for i in range(is_runs)]
    z, d = t.tilted(seeds)
    e = weighted_estimate(t.log_weights(z, d), _flags(cfg, z))
    # the weighted estimate inside the brute-force interval, and their difference within
    # 2.576 of its standard error (99 %)
    if inside:
        assert bf.interval[0] <= e.p <= bf.interval[1], (bf.interval, e.p)
    assert abs(e.p - bf.p) <= 2.576 * np.hypot(e.se, bf.se), (bf, e)
    return e.p, bf_runs / is_runs


def test_the_weighted_flags_agree_with_brute_force_at_a_raised_rate() -> None:
    """Threshold 20 (the reference's is 47.27): P = 0.17 a run; 6000 brute-force runs, 2000
    weighted. At this rate brute force is the tighter of the two (the tilt makes 78 % of the
    runs alarm), so only their difference is tested (0.196 against 0.1685, 1.9 standard
    errors); the slow test below pins the weighted estimate inside brute force's interval."""
    p, _ = _check_level(20.0, 6000, 2000, inside=False)
    assert 0.14 < p < 0.21


@pytest.mark.slow
@pytest.mark.parametrize(("threshold", "bf_runs"), [(25.0, 20000), (30.0, 40000), (35.0, 200000)])
def test_the_weighted_flags_agree_with_brute_force_at_three_levels(
    threshold: float, bf_runs: int
) -> None:
    """Thresholds 25, 30, 35: P about 1e-2, 5e-4 and 4e-5 a run; 2000 weighted runs, so at
    the lowest level 100x fewer runs than brute force."""
    _, ratio = _check_level(threshold, bf_runs, 2000)
    assert ratio >= 10
