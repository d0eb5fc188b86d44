"""Tests of triplex.loop.robustness against answers derived by hand (paper section 6, eq. 5-8)."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest
import scipy.optimize
import scipy.signal
from hypothesis import given
from hypothesis import strategies as st

from triplex.errors import ConfigError, DimensionError, NonFiniteError, ThresholdError
from triplex.loop.robustness import (
    additive_bound,
    closed_loop_poles,
    complementary_sensitivity,
    feedback_poles,
    frequency_response,
    harmonic_bounds,
    inverse_sensitivity,
    is_stable,
    mu_upper_bound,
    multiplicative_bound,
    principal_gains,
    robustness_bounds,
    sensitivity,
    spectral_radius,
    stability_margins,
    tf_margins,
    tf_response,
)


def crandn(rng: np.random.Generator, *shape: int) -> np.ndarray:
    out = np.empty(shape, dtype=complex)
    out.real = rng.standard_normal(shape)
    out.imag = rng.standard_normal(shape)
    return out


def unitary2(theta: float, a: float, b: float) -> np.ndarray:
    """A 2x2 unitary: rotation by theta with phases a, b."""
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]], dtype=complex)
    out: np.ndarray = rot * np.array([cmath.exp(1j * a), cmath.exp(1j * b)])[None, :]
    return out


# ------------------------------------------------------------------ frequency responses
def test_frequency_response_matches_scipy_continuous(rng: np.random.Generator) -> None:
    a = rng.standard_normal((4, 4)) - 3.0 * np.eye(4)
    b = rng.standard_normal((4, 1))
    c = rng.standard_normal((1, 4))
    d = rng.standard_normal((1, 1))
    w = np.logspace(-2, 2, 50)
    _, ref = scipy.signal.freqresp(scipy.signal.StateSpace(a, b, c, d), w)
    got = frequency_response(a, b, c, d, w)
    assert got.shape == (50, 1, 1)
    np.testing.assert_allclose(got[:, 0, 0], ref, rtol=1e-10, atol=1e-12)


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")
def test_frequency_response_matches_scipy_discrete(rng: np.random.Generator) -> None:
    a = 0.5 * rng.standard_normal((3, 3)) / np.sqrt(3)
    b = rng.standard_normal((3, 1))
    c = rng.standard_normal((1, 3))
    dt = 1.0 / 2000.0
    w = np.linspace(1.0, np.pi / dt * 0.99, 40)
    _, ref = scipy.signal.dfreqresp(scipy.signal.StateSpace(a, b, c, [[0.0]], dt=dt), w * dt)
    got = frequency_response(a, b, c, None, w, dt=dt)
    np.testing.assert_allclose(got[:, 0, 0], ref, rtol=1e-10, atol=1e-12)


def test_frequency_response_mimo_and_batch(rng: np.random.Generator) -> None:
    a = rng.standard_normal((2, 3, 3)) - 2.0 * np.eye(3)
    b = rng.standard_normal((2, 3, 2))
    c = rng.standard_normal((2, 2, 3))
    d = rng.standard_normal((2, 2, 2))
    w = np.array([0.0, 0.7, 5.0])
    got = frequency_response(a, b, c, d, w)
    assert got.shape == (2, 3, 2, 2)
    for i in range(2):
        for j, wj in enumerate(w):
            ref = c[i] @ np.linalg.inv(1j * wj * np.eye(3) - a[i]) @ b[i] + d[i]
            np.testing.assert_allclose(got[i, j], ref, rtol=1e-10)


def test_tf_response_matches_scipy_freqs() -> None:
    num, den = [2.0, 1.0], [1.0, 3.0, 2.0, 0.5]
    w = np.logspace(-1, 1, 20)
    _, ref = scipy.signal.freqs(num, den, w)
    np.testing.assert_allclose(tf_response(num, den, w), ref, rtol=1e-12)


# ------------------------------------------------------------------ principal gains, bounds
def test_principal_gains_known_svd() -> None:
    u, v = unitary2(0.3, 0.2, -1.1), unitary2(-1.2, 0.5, 0.9)
    m = u @ np.diag([5.0, 0.25]) @ v.conj().T
    np.testing.assert_allclose(principal_gains(m), [5.0, 0.25], rtol=1e-12)
    np.testing.assert_allclose(principal_gains(np.stack([m, 2 * m])), [[5, 0.25], [10, 0.5]])
    np.testing.assert_allclose(principal_gains(np.array([3 - 4j, 1j])), [[5.0], [1.0]])


def test_diagonal_loop_reduces_to_siso_channels() -> None:
    g = np.array([0.5 + 0.2j, 3.0 - 1.0j])
    gm = np.diag(g)
    assert inverse_sensitivity(gm) == pytest.approx(np.abs(1 + g).min(), rel=1e-12)
    assert multiplicative_bound(gm) == pytest.approx((np.abs(1 + g) / np.abs(g)).min(), rel=1e-12)
    np.testing.assert_allclose(inverse_sensitivity(g), np.abs(1 + g), rtol=1e-12)
    np.testing.assert_allclose(multiplicative_bound(g), np.abs(1 + g) / np.abs(g), rtol=1e-12)
    np.testing.assert_allclose(sensitivity(gm), np.diag(1 / (1 + g)), rtol=1e-12)


def test_printed_eq5_overstates_and_correct_bound_is_tight(rng: np.random.Generator) -> None:
    # a 2x2 loop gain with large gain: |1 + G| bound > 1/|T| bound
    u, v = unitary2(0.4, 0.3, -0.7), unitary2(1.0, -0.2, 0.6)
    g = u @ np.diag([8.0 + 1j, 4.0 - 2j]) @ v.conj().T
    eye = np.eye(2)
    printed = inverse_sensitivity(g)  # eq. 5 as printed
    correct = multiplicative_bound(g)
    assert printed > 2.0 * correct
    # T and its SVD by hand: the destabilising multiplicative perturbation G (I + Delta)
    t = g @ np.linalg.inv(eye + g)
    ut, st_, vth = np.linalg.svd(t)
    assert correct == pytest.approx(1.0 / st_[0], rel=1e-12)
    delta = -np.outer(vth[0].conj(), ut[:, 0].conj()) / st_[0]
    assert np.linalg.norm(delta, 2) == pytest.approx(correct, rel=1e-12)
    ret = eye + g @ (eye + delta)  # return difference of the perturbed loop
    assert np.linalg.svd(ret, compute_uv=False)[-1] < 1e-12 * np.linalg.norm(g, 2)
    # 1.001x the correct bound is still far inside the printed bound, yet destabilises
    scaled = -np.outer(vth[0].conj(), ut[:, 0].conj()) * 1.001 / st_[0]
    assert np.linalg.norm(scaled, 2) < printed
    # scaling a singularising Delta changes det(I + T Delta) sign along a real segment:
    # det(I + T s Delta) = 1 - s for this rank-one Delta, so s slightly above 1 crosses zero
    assert np.linalg.det(eye + t @ scaled).real < 0.0
    # every perturbation strictly inside the correct bound keeps I + G (I + Delta) nonsingular
    dl = crandn(rng, 500, 2, 2)
    dl *= (0.999 * correct / np.linalg.norm(dl, 2, axis=(-2, -1)))[:, None, None]
    smin = np.linalg.svd(eye + g @ (eye + dl), compute_uv=False)[:, -1]
    assert np.all(smin > 0.0)
    assert np.all(np.linalg.svd(eye + t @ dl, compute_uv=False)[:, -1] >= 1e-3 - 1e-12)


def test_inverse_multiplicative_and_additive_bounds_are_tight() -> None:
    u, v = unitary2(-0.5, 1.0, 0.1), unitary2(0.8, -0.4, 0.0)
    g = u @ np.diag([0.6 + 0.3j, -0.4 + 0.9j]) @ v.conj().T
    eye = np.eye(2)
    ur, sr, vrh = np.linalg.svd(eye + g)
    assert inverse_sensitivity(g) == pytest.approx(sr[-1], rel=1e-12)
    assert additive_bound(g) == pytest.approx(sr[-1], rel=1e-12)
    delta = -sr[-1] * np.outer(ur[:, -1], vrh[-1])  # size sigma_min(I + G)
    assert np.linalg.norm(delta, 2) == pytest.approx(sr[-1], rel=1e-12)
    # additive G + Delta and inverse multiplicative G (I + Delta')^-1 both become singular
    assert abs(np.linalg.det(eye + g + delta)) < 1e-12
    # G (I + D)^-1 closed loop: det(I + G (I + D)^-1) = det(I + D + G)/det(I + D)
    assert abs(np.linalg.det(eye + delta + g)) < 1e-12


def test_additive_plant_bound_with_controller(rng: np.random.Generator) -> None:
    p = crandn(rng, 2, 3)
    k = crandn(rng, 3, 2)
    ks = k @ np.linalg.inv(np.eye(2) + p @ k)
    u, s, vh = np.linalg.svd(ks)
    assert additive_bound(p, k) == pytest.approx(1.0 / s[0], rel=1e-12)
    delta = -np.outer(vh[0].conj(), u[:, 0].conj()) / s[0]  # (2, 3), size 1/s0
    assert abs(np.linalg.det(np.eye(2) + (p + delta) @ k)) < 1e-10


def test_complementary_sensitivity_is_papers_matrix(rng: np.random.Generator) -> None:
    g = crandn(rng, 4, 3, 3)
    eye = np.eye(3)
    np.testing.assert_allclose(
        complementary_sensitivity(g), np.linalg.inv(eye + np.linalg.inv(g)), rtol=1e-9
    )
    a = principal_gains(np.linalg.inv(eye + np.linalg.inv(g)))  # the paper's a_m
    np.testing.assert_allclose(multiplicative_bound(g), 1.0 / a[:, 0], rtol=1e-9)
    # the paper's figure: a_m = 21837 gives 1/a_m = 4.579e-5 (printed 4.57e-5)
    g1 = np.array([21837.0 / (1.0 - 21837.0)])  # SISO G with |T| = 21837
    assert multiplicative_bound(g1)[0] == pytest.approx(1 / 21837, rel=1e-9)
    assert round(1 / 21837, 8) == pytest.approx(4.579e-5)


def test_bounds_edge_cases() -> None:
    assert multiplicative_bound(np.zeros((2, 2))) == np.inf
    assert multiplicative_bound(np.array([-1.0 + 0j]))[0] == 0.0
    assert inverse_sensitivity(np.array([-1.0 + 0j]))[0] == 0.0
    with pytest.raises(ConfigError, match="singular"):
        sensitivity(-np.eye(2))


def test_robustness_bounds_agree_with_functions(rng: np.random.Generator) -> None:
    g = crandn(rng, 5, 7, 2, 2)
    rb = robustness_bounds(g)
    np.testing.assert_allclose(rb.inverse_sensitivity, inverse_sensitivity(g), rtol=1e-12)
    np.testing.assert_allclose(rb.multiplicative_bound, multiplicative_bound(g), rtol=1e-12)
    np.testing.assert_allclose(rb.loop_gains, principal_gains(g), rtol=1e-12)
    np.testing.assert_allclose(
        rb.complementary_gains, principal_gains(complementary_sensitivity(g)), rtol=1e-12
    )
    assert rb.inverse_sensitivity.shape == (5, 7)


def test_harmonic_bounds_records() -> None:
    g = np.array([3.0 + 4.0j, -0.5 + 0.1j])
    recs = harmonic_bounds(g, [1, 2], 135.72)
    assert [r.harmonic for r in recs] == [1, 2]
    assert [r.omega for r in recs] == [135.72, 2 * 135.72]
    for r, gi in zip(recs, g, strict=True):
        d = r.as_dict()
        assert d["inverse_sensitivity"] == pytest.approx(abs(1 + gi), rel=1e-12)
        assert d["multiplicative_bound"] == pytest.approx(abs(1 + gi) / abs(gi), rel=1e-12)
        assert d["loop_gains"] == pytest.approx([abs(gi)])
        assert {"harmonic", "omega", "inverse_sensitivity", "multiplicative_bound"} <= set(d)
    batch = harmonic_bounds(
        np.stack([np.diag(g), 2 * np.diag(g)])[:, None] * np.ones((2, 2, 1, 1)), [1, 3], 10.0
    )
    assert batch[1].inverse_sensitivity.shape == (2,)
    with pytest.raises(ConfigError, match="harmonics"):
        harmonic_bounds(g, [1], 135.72)
    with pytest.raises(ThresholdError, match="omega_b"):
        harmonic_bounds(g, [1, 2], -1.0)


# ------------------------------------------------------------------ structured singular value
def brute_force_mu(m: np.ndarray, grid: int) -> float:
    """max over diagonal unitary Q of rho(M Q): equals mu for complex scalar blocks."""
    n = m.shape[0]
    th = np.linspace(0.0, 2 * np.pi, grid, endpoint=False)
    mesh = np.meshgrid(*([th] * (n - 1)), indexing="ij")
    phases = np.stack([np.zeros_like(mesh[0]), *mesh], axis=-1).reshape(-1, n)
    rho = spectral_radius(m * np.exp(1j * phases)[:, None, :])
    best = phases[np.argmax(rho), 1:]

    def neg(x: np.ndarray) -> float:
        q = np.exp(1j * np.concatenate([[0.0], x]))
        return -float(np.abs(np.linalg.eigvals(m * q[None, :])).max())

    res = scipy.optimize.minimize(
        neg, best, method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-15, "maxiter": 5000}
    )
    return max(-float(res.fun), float(rho.max()))


def test_mu_diagonal_and_triangular(rng: np.random.Generator) -> None:
    dg = np.diag(crandn(rng, 3))
    b = mu_upper_bound(dg)
    assert b.upper == pytest.approx(np.abs(np.diag(dg)).max(), rel=1e-9)
    assert b.lower == pytest.approx(np.abs(np.diag(dg)).max(), rel=1e-12)
    tri = np.triu(crandn(rng, 3, 3))
    b = mu_upper_bound(tri)
    rho = np.abs(np.diag(tri)).max()
    assert spectral_radius(tri) == pytest.approx(rho, rel=1e-12)
    assert b.upper == pytest.approx(rho, rel=1e-8)
    assert b.lower == pytest.approx(rho, rel=1e-12)
    assert np.linalg.norm(tri, 2) > 1.1 * rho  # the scaling did real work


def test_mu_rank_one_closed_form(rng: np.random.Generator) -> None:
    # mu(a b^T) = sum_i |a_i b_i| for scalar complex blocks
    for n in (2, 3, 4):
        a, bv = crandn(rng, n), crandn(rng, n)
        res = mu_upper_bound(np.outer(a, bv))
        ref = np.sum(np.abs(a * bv))
        assert res.upper == pytest.approx(ref, rel=1e-7)
        assert res.lower == pytest.approx(ref, rel=1e-7)


def test_mu_exact_for_2x2_full_complex(rng: np.random.Generator) -> None:
    ms = crandn(rng, 4, 2, 2)
    res = mu_upper_bound(ms)  # batched
    for i in range(4):
        mu = brute_force_mu(ms[i], 720)
        assert res.upper[i] == pytest.approx(mu, rel=1e-7)
        assert res.lower[i] <= mu * (1 + 1e-12)
        assert res.lower[i] == pytest.approx(mu, rel=1e-6)


def test_mu_exact_for_3x3_full_complex(rng: np.random.Generator) -> None:
    ms = crandn(rng, 2, 3, 3)
    res = mu_upper_bound(ms)
    for i in range(2):
        mu = brute_force_mu(ms[i], 120)
        assert res.upper[i] == pytest.approx(mu, rel=1e-8)
        assert res.lower[i] <= mu * (1 + 1e-9)
        d = res.scaling[i]
        scaled = np.diag(d) @ ms[i] @ np.diag(1 / d)
        assert np.linalg.norm(scaled, 2) == pytest.approx(res.upper[i], rel=1e-12)


@pytest.mark.parametrize("n", [2, 3])
def test_mu_bounds_meet_for_up_to_three_blocks(rng: np.random.Generator, n: int) -> None:
    # lower <= mu <= upper, so a vanishing gap certifies both equal mu (exact for <= 3 blocks)
    ms = crandn(rng, 300, n, n) * np.exp(rng.uniform(-2, 2, (300, n, n)))
    res = mu_upper_bound(ms)
    gap = (res.upper - res.lower) / res.upper
    assert np.all(gap >= -1e-12)
    assert np.all(gap < 1e-7)
    assert np.all(res.upper <= np.linalg.norm(ms, 2, axis=(-2, -1)) * (1 + 1e-12))


@given(st.integers(min_value=0, max_value=2**32 - 1), st.integers(min_value=2, max_value=4))
def test_mu_bracket_and_invariances(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    m = crandn(rng, n, n) * np.exp(rng.uniform(-3, 3, (n, n)))
    res = mu_upper_bound(m)
    smax = np.linalg.norm(m, 2)
    assert res.upper <= smax * (1 + 1e-12)
    assert res.lower <= res.upper * (1 + 1e-9)
    assert spectral_radius(m) <= res.lower * (1 + 1e-12)
    d = np.exp(rng.uniform(-2, 2, n))
    res2 = mu_upper_bound(np.diag(d) @ m @ np.diag(1 / d) * 2.0)
    assert res2.upper == pytest.approx(2.0 * res.upper, rel=1e-6)


def test_mu_full_blocks() -> None:
    m1 = np.array([[1.0, 2.0j], [0.5, -1.0]])
    m = np.zeros((3, 3), complex)
    m[:2, :2] = m1
    m[2, 2] = 0.3
    m[0, 2] = 5.0  # coupling one way only: block triangular
    res = mu_upper_bound(m, blocks=[2, 1])
    assert res.upper == pytest.approx(max(np.linalg.norm(m1, 2), 0.3), rel=1e-8)
    assert mu_upper_bound(m, blocks=[3]).upper == pytest.approx(np.linalg.norm(m, 2))


# ------------------------------------------------------------------ margins
def test_margins_type1_third_order_analytic() -> None:
    # L = k / (s (s+1) (s+2)): phase crossover sqrt(2), |L| = k/6 there
    k = 1.5
    x = np.roots([1.0, 5.0, 4.0, -(k**2)])  # |j w (j w+1)(j w+2)|^2 = k^2, x = w^2
    wgc = float(np.sqrt(x[(np.abs(x.imag) < 1e-12) & (x.real > 0)].real[0]))
    pm = 180.0 - 90.0 - np.rad2deg(np.arctan(wgc) + np.arctan(wgc / 2))
    w = np.logspace(-2, 2, 4001)
    r = stability_margins(tf_response([k], [1.0, 3.0, 2.0, 0.0], w), w)
    assert r.gain_margin == pytest.approx(6.0 / k, rel=1e-5)
    assert r.gain_margin_db == pytest.approx(20 * np.log10(6.0 / k), rel=1e-5)
    assert r.phase_crossover == pytest.approx(np.sqrt(2.0), rel=1e-5)
    assert r.gain_crossover == pytest.approx(wgc, rel=1e-5)
    assert r.phase_margin == pytest.approx(pm, abs=1e-3)
    e = tf_margins([k], [1.0, 3.0, 2.0, 0.0])
    assert e.gain_margin == pytest.approx(6.0 / k, rel=1e-10)
    assert e.phase_crossover == pytest.approx(np.sqrt(2.0), rel=1e-10)
    assert e.gain_crossover == pytest.approx(wgc, rel=1e-10)
    assert e.phase_margin == pytest.approx(pm, abs=1e-8)
    assert e.stability_margin <= r.stability_margin + 1e-12
    assert e.stability_margin == pytest.approx(r.stability_margin, rel=1e-4)


def test_margin_interpolation_is_second_order() -> None:
    # L = 1.5 / (s (s+1) (s+2)): halving the log spacing cuts the error about fourfold
    errs = []
    for h in (0.04, 0.02, 0.01):  # the crossover sqrt(2) always mid-interval in log w
        w = np.sqrt(2.0) * np.exp(h * (np.arange(-int(2.5 / h), int(2.5 / h)) + 0.5))
        r = stability_margins(tf_response([1.5], [1.0, 3.0, 2.0, 0.0], w), w)
        errs.append(abs(float(r.gain_margin) - 4.0) + abs(float(r.phase_crossover) - np.sqrt(2)))
    assert errs[0] / errs[1] > 3.0 and errs[1] / errs[2] > 3.0


def test_margins_triple_pole_analytic_and_batch() -> None:
    # L = k / (s+1)^3: phase crossover tan(60 deg) = sqrt(3), gain margin 8/k,
    # gain crossover (1 + w^2)^(3/2) = k, phase margin 180 - 3 atan(w)
    ks = np.array([2.0, 4.0, 7.0])
    w = np.logspace(-2, 2, 4001)
    den = [1.0, 3.0, 3.0, 1.0]
    lb = ks[:, None] * tf_response([1.0], den, w)[None, :]
    r = stability_margins(lb, w)
    wgc = np.sqrt(ks ** (2 / 3) - 1.0)
    np.testing.assert_allclose(r.gain_margin, 8.0 / ks, rtol=1e-5)
    np.testing.assert_allclose(r.phase_crossover, np.sqrt(3.0), rtol=1e-5)
    np.testing.assert_allclose(r.gain_crossover, wgc, rtol=1e-5)
    np.testing.assert_allclose(r.phase_margin, 180 - 3 * np.rad2deg(np.arctan(wgc)), atol=1e-3)
    for i, k in enumerate(ks):
        e = tf_margins([k], den)
        assert e.gain_margin == pytest.approx(8.0 / k, rel=1e-10)
        assert e.phase_margin == pytest.approx(r.phase_margin[i], abs=1e-3)


def test_margins_no_crossing_is_inf() -> None:
    w = np.logspace(-2, 2, 200)
    r = stability_margins(tf_response([0.5], [1.0, 1.0], w), w)  # |L| < 1, phase > -90
    assert r.gain_margin == np.inf and np.isnan(r.phase_crossover)
    assert r.phase_margin == np.inf and np.isnan(r.gain_crossover)
    e = tf_margins([0.5], [1.0, 1.0])
    assert e.gain_margin == np.inf and e.phase_margin == np.inf
    # |1 + 0.5/(1 + j w)|^2 = (2.25 + w^2)/(1 + w^2) decreases to its infimum 1 as w -> inf
    assert e.stability_margin == pytest.approx(1.0, rel=1e-12)
    assert e.stability_margin_frequency == np.inf


def test_gain_margin_predicts_closed_loop_stability() -> None:
    # closed loop of k / (s (s+1) (s+2)): s^3 + 3 s^2 + 2 s + k, stable iff 0 < k < 6 (Routh)
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -2.0, -3.0]])
    b = np.array([[0.0], [0.0], [1.0]])
    ks = np.array([1.0, 5.9, 6.1, 20.0])
    c = ks[:, None, None] * np.array([[[1.0, 0.0, 0.0]]])
    poles = feedback_poles(a, b, c)
    assert poles.shape == (4, 3)
    np.testing.assert_array_equal(is_stable(poles), ks < 6.0)
    for k, p in zip(ks, poles, strict=True):
        np.testing.assert_allclose(np.sort_complex(p), np.sort_complex(np.roots([1, 3, 2, k])))
    w = np.logspace(-2, 2, 2001)
    gm = stability_margins(frequency_response(a, b, c, None, w)[..., 0, 0], w).gain_margin
    np.testing.assert_array_equal(gm > 1.0, ks < 6.0)


def test_poles_and_discrete_stability() -> None:
    p = closed_loop_poles(np.array([[[0.5, 1.0], [0.0, -0.9]], [[1.01, 0.0], [0.0, 0.1]]]))
    np.testing.assert_array_equal(is_stable(p, dt=0.01), [True, False])
    np.testing.assert_array_equal(is_stable(p), [False, False])
    # with feedthrough and a gain: A_cl = A - B K (I + D K)^-1 C, scalar case by hand
    a, b, c, d, k = -1.0, 2.0, 3.0, 0.5, 4.0
    got = feedback_poles([[a]], [[b]], [[c]], [[d]], [[k]])
    assert got[0].real == pytest.approx(a - b * k * c / (1 + d * k))


# ------------------------------------------------------------------ invalid inputs
@pytest.mark.parametrize(
    ("call", "exc", "match"),
    [
        (lambda: inverse_sensitivity(np.ones((2, 3))), DimensionError, "square"),
        (lambda: multiplicative_bound(np.ones((3, 2, 3))), DimensionError, "square"),
        (lambda: inverse_sensitivity(np.array([np.nan])), NonFiniteError, "G"),
        (lambda: multiplicative_bound(np.array([1j, np.inf])), NonFiniteError, "G"),
        (lambda: additive_bound(np.ones((2, 3)), np.ones((2, 3))), DimensionError, "K"),
        (
            lambda: frequency_response(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), None, [1.0]),
            DimensionError,
            "B",
        ),
        (
            lambda: frequency_response(np.eye(2), np.ones((2, 1)), np.ones((1, 3)), None, [1.0]),
            DimensionError,
            "C",
        ),
        (
            lambda: frequency_response(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), None, [-1.0]),
            ConfigError,
            "omega",
        ),
        (
            lambda: frequency_response(
                np.eye(2), np.ones((2, 1)), np.ones((1, 2)), None, [1.0], dt=0.0
            ),
            ThresholdError,
            "dt",
        ),
        (lambda: stability_margins(np.ones(3), [1.0, 2.0]), DimensionError, "L"),
        (
            lambda: frequency_response([[0.0]], [[1.0]], [[1.0]], None, [0.0, 1.0]),
            ConfigError,
            "pole",
        ),
        (lambda: stability_margins(np.ones(3), [1.0, 3.0, 2.0]), ConfigError, "increasing"),
        (lambda: mu_upper_bound(np.eye(3), blocks=[1, 1]), ConfigError, "blocks"),
        (lambda: mu_upper_bound(np.ones((2, 3))), DimensionError, "square"),
        (lambda: tf_margins([1.0], [0.0]), ConfigError, "den"),
        (lambda: closed_loop_poles(np.ones((2, 3))), DimensionError, "A_cl"),
        (lambda: is_stable([-1.0], dt=-1.0), ThresholdError, "dt"),
    ],
)
def test_invalid_inputs(call, exc, match) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(exc, match=match):
        call()
