"""Tests of triplex.loop.identification: demodulation, the normalised LMS and its stability limit.

The test double :func:`simulate` is a steady-state harmonic "plant": given the gains ``g_n`` it
produces ``Delta`` and ``F_t`` sinusoids with ``F_t,n = (A_n + H_true,n g_n) Delta_n`` and
``Delta_n = F_n / (A_n + H_true,n g_n - (m_R/m) w_n^2)`` (the paper's eq. 1 and 2 at one harmonic),
the effective gains following the commanded ones through a first-order lag, like the real loop.

Convergence-time table (the numbers in the report): ``python tests/test_identification.py``.
"""

from __future__ import annotations

import doctest
import pickle
from dataclasses import FrozenInstanceError

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import triplex.loop.identification as ident_mod
from triplex.errors import ConfigError, DimensionError, NonFiniteError, ThresholdError
from triplex.loop.identification import (
    OMEGA_B,
    HarmonicDemodulator,
    IdentificationConfig,
    IdentificationResult,
    OnlineIdentifier,
    step_size_limit,
    zoh_response,
)

DT = 5e-4
W = np.array([OMEGA_B, 2.0 * OMEGA_B])
# Plant at the two harmonics: elastomer K_p = 2e5 N/m, C_p = 300 N s/m, m_R/m = 20 kg,
# disturbance 1000 N and 300 N divided by m = 1.5; secondary paths differ per harmonic.
A = 2.0e5 + 1j * W * 300.0
H = np.array([0.9 * np.exp(-0.7j), 0.6 * np.exp(-1.3j)])
INERTIA = 20.0 * W**2
FORCE = np.array([1000.0 / 1.5, 300.0 / 1.5 * np.exp(0.4j)])
LAG = 3e-3  # s, the plant's response to a gain change
SETTLE = round(5 * LAG / DT)


def simulate(
    cfg: IdentificationConfig,
    h_true: np.ndarray,
    steps: int,
    *,
    lag: float = LAG,
    noise: float = 0.0,
    rng: np.random.Generator | None = None,
    offsets: tuple[float, float] = (0.0, 0.0),
    ident: OnlineIdentifier | None = None,
) -> tuple[np.ndarray, np.ndarray, list[IdentificationResult]]:
    """Run the identifier on the test-double plant; return gains (T, B, n), error, results."""
    h_true = np.atleast_2d(np.asarray(h_true, dtype=complex))
    b = h_true.shape[0]
    n = cfg.n_harmonics
    if ident is None:
        ident = OnlineIdentifier(cfg)
        ident.reset(b)
    w = np.asarray(cfg.omegas)
    a, inertia, force = A[:n], INERTIA[:n], FORCE[:n]
    alpha = np.exp(-cfg.dt / lag) if lag > 0 else 0.0
    g_eff = ident.gains
    trace = np.empty((steps, b, n), dtype=complex)
    results = []
    k0 = ident.n_samples
    for k in range(steps):
        rot = np.exp(1j * w * (k0 + k) * cfg.dt)
        e_over_d = a + h_true * g_eff
        d_ph = force / (e_over_d - inertia)
        delta = offsets[1] + np.real(d_ph * rot).sum(axis=1)
        ft = offsets[0] + np.real(e_over_d * d_ph * rot).sum(axis=1)
        if noise:
            assert rng is not None
            ft = ft + noise * rng.standard_normal(b)
        res = ident.update(ft, delta)
        g_eff = alpha * g_eff + (1.0 - alpha) * res.gains
        trace[k] = res.gains
        results.append(res)
    gstar = -a / h_true
    err = np.abs(trace - gstar) / np.abs(gstar)
    return trace, err, results


def convergence_time(err: np.ndarray, dt: float, tol: float = 0.01) -> np.ndarray:
    """Time after which the relative error stays within ``tol`` (inf if it ends outside)."""
    bad = err > tol
    last_bad = bad.shape[0] - 1 - np.argmax(bad[::-1], axis=0)
    t = np.where(bad.any(axis=0), (last_bad + 1) * dt, 0.0)
    return np.where(bad[-1], np.inf, t)


def nominal(**kw: object) -> IdentificationConfig:
    return IdentificationConfig(secondary_path=tuple(H), **kw)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"mu": 0.0}, ThresholdError, "mu"),
        ({"mu": 2.0}, ConfigError, "0 < mu < 2"),
        ({"mu": float("nan")}, ThresholdError, "mu"),
        ({"dt": 0.0}, ThresholdError, "dt"),
        ({"omegas": ()}, ConfigError, "omegas"),
        ({"omegas": (2 * OMEGA_B, OMEGA_B)}, ConfigError, "increasing"),
        ({"omegas": (-1.0, OMEGA_B)}, ConfigError, "> 0"),
        ({"omegas": (OMEGA_B, 7000.0)}, ConfigError, "Nyquist"),
        ({"secondary_path": (1.0,)}, DimensionError, "secondary_path"),
        ({"secondary_path": (1.0, 0.0)}, ConfigError, "nonzero"),
        ({"secondary_path": (1.0, complex("nan"))}, NonFiniteError, "secondary_path"),
        ({"window": 50}, ConfigError, "window"),
        ({"window": 93.0}, ConfigError, "window"),
        ({"update_every": 0}, ConfigError, "update_every"),
        ({"leakage": 1.0}, ConfigError, "leakage"),
        ({"leakage": -0.1}, ConfigError, "leakage"),
        ({"initial_k": (1.0,)}, DimensionError, "initial_k"),
        ({"k_limit": 0.0}, ConfigError, "k_limit"),
        ({"c_limit": (1.0, 2.0, 3.0)}, DimensionError, "c_limit"),
        ({"initial_k": (5.0, 0.0), "k_limit": 1.0}, ConfigError, "within"),
        ({"min_excitation": -1.0}, ConfigError, "min_excitation"),
        ({"converged_tol": 0.0}, ThresholdError, "converged_tol"),
        ({"converged_hold": 0}, ConfigError, "converged_hold"),
    ],
)
def test_config_rejects_invalid(kwargs: dict[str, object], exc: type, match: str) -> None:
    args: dict[str, object] = {"secondary_path": tuple(H)}
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        IdentificationConfig(**args)  # type: ignore[arg-type]


def test_config_defaults_and_frozen() -> None:
    cfg = nominal()
    assert cfg.window_samples == 93  # ceil of 92.59 samples per period of w_b at 2 kHz
    assert cfg.update_samples == 93
    assert cfg.secondary_path == tuple(complex(h) for h in H)
    assert cfg == nominal() and hash(cfg) == hash(nominal())
    with pytest.raises(FrozenInstanceError):
        cfg.mu = 1.0  # type: ignore[misc]
    np.testing.assert_array_equal(cfg.k_limits, [np.inf, np.inf])
    assert pickle.loads(pickle.dumps(cfg)) == cfg


def test_identifier_rejects_bad_inputs() -> None:
    with pytest.raises(ConfigError, match="config"):
        OnlineIdentifier({"mu": 0.5})  # type: ignore[arg-type]
    ident = OnlineIdentifier(nominal())
    with pytest.raises(DimensionError, match="ft"):
        ident.update(np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(DimensionError, match="delta"):
        ident.update(np.zeros(2), np.zeros(3))
    ident.update(np.zeros(2), np.zeros(2))  # sizes the batch lazily
    assert ident.batch == 2
    with pytest.raises(DimensionError, match=r"ft: expected shape \(2,\)"):
        ident.update(np.zeros(3), np.zeros(3))
    with pytest.raises(NonFiniteError, match="ft"):
        ident.update(np.array([np.nan, 0.0]), np.zeros(2))
    with pytest.raises(DimensionError, match="k_op"):
        ident.reset(2, k_op=np.zeros(3))


# --------------------------------------------------------------------------------------------
# Demodulation
# --------------------------------------------------------------------------------------------


def _direct_fit(x: np.ndarray, k: int, window: int, omegas: np.ndarray) -> np.ndarray:
    """Least squares over samples k-window+1..k, solved from scratch (the reference)."""
    t = np.arange(k - window + 1, k + 1) * DT
    cols = [np.ones_like(t)]
    for w in omegas:
        cols += [np.cos(w * t), np.sin(w * t)]
    coef, *_ = np.linalg.lstsq(np.stack(cols, axis=1), x[k - window + 1 : k + 1], rcond=None)
    return np.asarray(coef[1::2] - 1j * coef[2::2])


def test_streaming_fit_equals_direct_least_squares(rng: np.random.Generator) -> None:
    # Non-stationary signal (chirping amplitude, noise), many ring-buffer wraps: the recursive
    # sums must equal a from-scratch fit over the same window.
    dem = HarmonicDemodulator(DT, tuple(W), window=101)
    steps = 1000
    t = np.arange(steps) * DT
    x = (
        (1.0 + t) * np.cos(W[0] * t + 0.3)
        + 0.5 * np.sin(W[1] * t)
        + 7.0
        + 0.1 * rng.standard_normal((3, steps))
    )
    dem.reset(3, 1)
    for k in range(steps):
        est = dem.update(x[:, k : k + 1])
        if k in (150, 505, 999):
            for b in range(3):
                ref = _direct_fit(x[b], k, 101, W)
                np.testing.assert_allclose(est.phasors[b, 0], ref, rtol=1e-9, atol=1e-11)


@given(
    amp=st.lists(st.floats(-1e3, 1e3), min_size=4, max_size=4),
    offset=st.floats(-1e4, 1e4),
    window=st.integers(93, 140),
)
def test_fit_exact_for_offset_plus_harmonics(amp: list[float], offset: float, window: int) -> None:
    dem = HarmonicDemodulator(DT, tuple(W), window=window)
    dem.reset(1, 1)
    ph = np.array([amp[0] + 1j * amp[1], amp[2] + 1j * amp[3]])
    t = np.arange(window + 7) * DT
    x = offset + np.real(ph[:, None] * np.exp(1j * W[:, None] * t)).sum(axis=0)
    for xk in x:
        est = dem.update(np.array([[xk]]))
    scale = 1.0 + abs(offset) + np.abs(ph).sum()
    np.testing.assert_allclose(est.phasors[0, 0], ph, atol=1e-9 * scale)
    np.testing.assert_allclose(est.offsets[0, 0], offset, atol=1e-9 * scale)


def test_not_ready_is_nan_until_window_full() -> None:
    dem = HarmonicDemodulator(DT, tuple(W), window=93)
    dem.reset(2, 2)
    for _ in range(92):
        est = dem.update(np.ones((2, 2)))
        assert not est.ready and np.all(np.isnan(est.phasors)) and np.all(np.isnan(est.offsets))
    est = dem.update(np.ones((2, 2)))
    assert est.ready
    np.testing.assert_allclose(est.offsets, 1.0)
    np.testing.assert_allclose(est.phasors, 0.0, atol=1e-12)


def test_demodulator_rejects_short_window_and_shape_change() -> None:
    with pytest.raises(ConfigError, match="window"):
        HarmonicDemodulator(DT, (OMEGA_B, 1.05 * OMEGA_B), window=93)  # separation too small
    dem = HarmonicDemodulator(DT, (OMEGA_B,), window=93)
    dem.update(np.zeros((2, 1)))
    with pytest.raises(DimensionError, match="x"):
        dem.update(np.zeros((3, 1)))


def test_plain_moving_average_leaks_what_the_docstring_says() -> None:
    # Backs the docstring: averaging x exp(-j w t) over 93 samples leaks 0.4 % of an offset and
    # of the 2 w image, because one period is 92.59 samples; the least-squares fit leaks nothing.
    k = np.arange(93)
    leak_offset = abs(np.mean(np.exp(-1j * OMEGA_B * k * DT)))
    leak_image = abs(np.mean(np.exp(-2j * OMEGA_B * k * DT)))
    assert 0.003 < leak_offset < 0.005 and 0.003 < leak_image < 0.005
    dem = HarmonicDemodulator(DT, (OMEGA_B,), window=93)
    dem.reset(1, 1)
    for kk in range(93):
        est = dem.update(np.array([[1.0 + np.cos(OMEGA_B * kk * DT)]]))
    np.testing.assert_allclose(est.phasors[0, 0, 0], 1.0, atol=1e-12)


def test_secondary_path_helpers_match_docstring_numbers() -> None:
    from scipy import signal

    z = zoh_response(np.array([OMEGA_B, 2 * OMEGA_B]), DT)
    np.testing.assert_allclose(np.angle(z), -np.array([OMEGA_B, 2 * OMEGA_B]) * DT / 2)
    # "a 300 Hz second-order filter on F_t alone adds about -6 degrees at 21.6 Hz"
    b, a = signal.butter(2, 2 * np.pi * 300.0, analog=True)
    _, resp = signal.freqs(b, a, worN=[OMEGA_B])
    assert -6.5 < np.angle(resp[0], deg=True) < -5.5


# --------------------------------------------------------------------------------------------
# Stability limit
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("phase_deg", [-80.0, -45.0, 0.0, 30.0, 60.0, 85.0])
@pytest.mark.parametrize("rho", [0.7, 1.0, 1.3])
@pytest.mark.parametrize("update_every", [93, 150])
def test_limit_closed_form_without_lag(phase_deg: float, rho: float, update_every: int) -> None:
    r = rho * np.exp(1j * np.deg2rad(phase_deg))
    got = step_size_limit(r, window=93, update_every=update_every)
    np.testing.assert_allclose(got, 2 * np.cos(np.deg2rad(phase_deg)) / rho, rtol=1e-6)


def test_limit_no_step_at_or_beyond_90_degrees() -> None:
    for phase in (90.0, 100.0, -135.0):
        assert step_size_limit(np.exp(1j * np.deg2rad(phase)), window=93) == 0.0


def test_limit_with_settling_returns_to_closed_form() -> None:
    # docstring: update_every >= window + 5 lag brings the limit within 1 % of 2 cos(phi)/rho
    for r in (1.0, np.exp(0.25j * np.pi), 1.3 * np.exp(0.5j), 0.7 * np.exp(-1.2j)):
        got = step_size_limit(r, window=93, update_every=93 + SETTLE, lag=LAG / DT)
        np.testing.assert_allclose(got, 2 * np.cos(np.angle(r)) / abs(r), rtol=0.01)


def test_default_step_margins_in_module_docstring() -> None:
    cfg = nominal()
    assert cfg.mu == 0.5
    assert round(cfg.stability_limit(np.exp(1j * np.pi / 4)), 2) == 1.41
    assert round(cfg.stability_limit(1.3), 2) == 1.54
    assert round(cfg.stability_limit(np.exp(1j * np.deg2rad(80))), 2) == 0.35
    assert cfg.stability_limit(np.exp(1j * np.deg2rad(80))) < cfg.mu


def test_limit_argument_checks() -> None:
    with pytest.raises(ConfigError, match="lag"):
        step_size_limit(1.0, window=93, lag=-1.0)
    with pytest.raises(ConfigError, match="model_ratio"):
        step_size_limit(0.0, window=93)
    with pytest.raises(ConfigError, match="window"):
        step_size_limit(1.0, window=0)


def test_simulated_limit_matches_prediction() -> None:
    # Three model errors r = H_true / H_model with the same predicted limit 2 cos(phi)/rho = 1.414,
    # two harmonics, plant lag 3 ms, updates after the plant settles: 10 % below the predicted
    # limit every run converges, 10 % above every run diverges.
    rs = np.array(
        [
            np.exp(1j * np.pi / 4),
            (2 * np.cos(np.pi / 6) / np.sqrt(2)) * np.exp(-1j * np.pi / 6),
            (2 * np.cos(np.pi / 3) / np.sqrt(2)) * np.exp(1j * np.pi / 3),
        ]
    )
    cfg0 = nominal(update_every=93 + SETTLE)
    limits = np.array([cfg0.stability_limit(r, lag=LAG / DT) for r in rs])
    np.testing.assert_allclose(limits, np.sqrt(2), rtol=0.01)
    h_true = rs[:, None] * H[None, :]
    for factor, converges in ((0.9, True), (1.1, False)):
        cfg = nominal(update_every=93 + SETTLE, mu=factor * float(limits.min()))
        _, err, _ = simulate(cfg, h_true, 3600)
        # |1 - mu r| is 0.91, 0.92, 0.95 (converging) or 1.05 .. 1.10 (diverging) per update
        if converges:
            assert np.all(err[-1] < 0.5) and np.all(err[-1] < 0.7 * err[1800])
        else:
            assert np.all(err[-1] > 1.0) and np.all(err[-1] > 1.4 * err[1800])


def test_settling_before_update_keeps_harmonics_apart() -> None:
    # Config docstring: with a plant lag, updating right after the window (update_every =
    # window) lets the transient leak between harmonics and the weaker one suffers near its
    # limit; waiting 5 lags more (update_every = window + 5 tau / dt) restores the prediction.
    r = np.exp(1j * np.pi / 4)
    errs = []
    for every in (93, 93 + SETTLE):
        mu = 0.9 * step_size_limit(r, window=93, update_every=every, lag=LAG / DT)
        _, err, _ = simulate(nominal(mu=mu, update_every=every), r * H, 4000)
        errs.append(err[-1, 0])
    assert errs[0][1] > 5 * errs[0][0]
    np.testing.assert_allclose(errs[1][1], errs[1][0], rtol=0.1)


@pytest.mark.slow
def test_per_sample_update_limit_is_approximate_but_bounds() -> None:
    # Slow (four 1500-step single runs: 28.7 s with --durations on 2 shared cores); the limit is
    # checked by test_simulated_limit_matches_prediction in the default run.
    # step_size_limit docstring: for update_every < window the model is approximate; 10 % above
    # its limit the per-sample update diverges, half of it converges.
    for r in (1.0, np.exp(1j * np.pi / 4)):
        lim = step_size_limit(r, window=93, update_every=1)
        for factor, diverges in ((1.1, True), (0.5, False)):
            cfg = IdentificationConfig(
                secondary_path=(H[0],), omegas=(OMEGA_B,), mu=factor * lim, update_every=1
            )
            _, err, _ = simulate(cfg, r * H[:1], 1500, lag=0.0)
            e_end, e_mid = err[-1, 0, 0], err[750, 0, 0]
            assert (e_end > 1.0 and e_end > e_mid) if diverges else (e_end < 0.05)


# --------------------------------------------------------------------------------------------
# Convergence and robustness on the test-double plant
# --------------------------------------------------------------------------------------------


def test_converges_from_zero_to_each_harmonics_optimum() -> None:
    # Two harmonics present at once, each with its own A_n and H_n: each branch converges to its
    # own optimum, within 1 % in under 1.5 s (the loop target), and to 1e-9 eventually.
    cfg = nominal()
    _, err, res = simulate(cfg, H, 4000)
    assert np.all(convergence_time(err, DT) < 1.5)
    gstar = -A / H
    np.testing.assert_allclose(res[-1].k_op[0], gstar.real, rtol=1e-9)
    np.testing.assert_allclose(res[-1].c_op[0], gstar.imag / W, rtol=1e-9)
    assert res[-1].converged.all()
    np.testing.assert_allclose(np.abs(res[-1].ft_phasor), 0.0, atol=1e-6)


def test_phase_error_tolerance() -> None:
    # Default mu = 0.5: +/-45 degrees of secondary-path phase error converges within 1.5 s,
    # 80 and 90 degrees do not converge (they diverge).
    phases = np.deg2rad([45.0, -45.0, 80.0, 90.0, -90.0])
    h_true = np.exp(1j * phases)[:, None] * H[None, :]
    _, err, res = simulate(nominal(), h_true, 5000)
    t = convergence_time(err, DT)
    assert np.all(t[:2] < 1.5)
    assert np.all(err[-1, 2:] > 1.0) and not res[-1].converged[2:].any()


def test_magnitude_mismatch_tolerance() -> None:
    # |H_true| = 0.7 and 1.3 times the model (and combined with 30 degrees): within 1.5 s.
    rs = np.array([0.7, 1.3, 0.7 * np.exp(0.5j), 1.3 * np.exp(-0.5j)])
    _, err, _ = simulate(nominal(), rs[:, None] * H[None, :], 3000)
    assert np.all(convergence_time(err, DT) < 1.5)


def _uncontrolled_force() -> np.ndarray:
    """|A_n Delta_n| with zero gains: the harmonic transmitted force before identification."""
    return np.abs(A * FORCE / (A - INERTIA))


def test_noise_on_transmitted_force(rng: np.random.Generator) -> None:
    # White noise on F_t of 2 % of the weaker harmonic's uncontrolled force, rms per sample
    # (0.65 N; 0.08 % of the stronger one): both still settle within 1 % in under 1.5 s.
    noise = 0.02 * float(_uncontrolled_force().min())
    _, err, _ = simulate(nominal(), np.stack([H, H, H]), 3600, noise=noise, rng=rng)
    assert np.all(convergence_time(err, DT) < 1.5)
    assert np.all(err[-2000:].mean(axis=0) < 0.005)


def test_longer_window_averages_noise(rng: np.random.Generator) -> None:
    # The gain jitter scales like 1 / sqrt(window): three periods instead of one cut it.
    noise = 0.15 * float(_uncontrolled_force().min())
    # (expected ratio 1/sqrt(3) = 0.58; averaged over 6 runs x 2 s after convergence)
    _, err1, _ = simulate(nominal(), np.stack([H] * 6), 8000, noise=noise, rng=rng)
    _, err3, _ = simulate(nominal(window=279), np.stack([H] * 6), 8000, noise=noise, rng=rng)
    m1, m3 = err1[-4000:, :, 1].mean(), err3[-4000:, :, 1].mean()
    assert m3 < 0.75 * m1


def test_offsets_do_not_bias_the_optimum() -> None:
    # A manoeuvre load (large offset on F_t and Delta) must not leak into the phasors.
    _, err, _ = simulate(nominal(), H, 3000, offsets=(2.0e4, 5e-3))
    assert np.all(err[-1] < 1e-8)


def test_batch_of_one_equals_batch_of_n() -> None:
    rs = np.array([1.0, 1.2 * np.exp(0.3j), 0.8 * np.exp(-0.6j), np.exp(1.5j)])
    h_true = rs[:, None] * H[None, :]
    trace_n, _, _ = simulate(nominal(), h_true, 800)
    for b in range(4):
        trace_1, _, _ = simulate(nominal(), h_true[b : b + 1], 800)
        np.testing.assert_allclose(trace_1[:, 0], trace_n[:, b], rtol=1e-12, atol=0)


def test_leakage_biases_gain_as_documented() -> None:
    mu, leak = 0.5, 0.05
    trace, _, _ = simulate(nominal(mu=mu, leakage=leak), H, 4000)
    np.testing.assert_allclose(trace[-1, 0], (-A / H) * mu / (mu + leak), rtol=1e-6)


def test_gain_limits_stop_a_runaway() -> None:
    # 90 degrees of phase error diverges; the saturation keeps K_op, C_op inside the limits.
    k_lim = (4e5, 1e6)
    c_lim = (5e3, 3e3)
    cfg = nominal(k_limit=k_lim, c_limit=c_lim)
    _, _, res = simulate(cfg, 1j * H, 4000)
    k = np.array([r.k_op for r in res])
    c = np.array([r.c_op for r in res])
    assert np.all(np.abs(k) <= np.array(k_lim)) and np.all(np.abs(c) <= np.array(c_lim))
    at_limit = np.isclose(np.abs(k), k_lim) | np.isclose(np.abs(c), c_lim)
    assert at_limit.any(axis=0).all()  # each harmonic ran into its box


def test_no_adaptation_without_excitation() -> None:
    cfg = nominal(initial_k=(1.0, 2.0), initial_c=(3.0, 4.0), min_excitation=1e-4)
    ident = OnlineIdentifier(cfg)
    for k in range(400):
        # Delta amplitude 1e-5 < min_excitation: frozen whatever F_t does
        d = np.array([1e-5 * np.cos(OMEGA_B * k * DT)])
        res = ident.update(np.array([500.0 * np.sin(OMEGA_B * k * DT)]), d)
    np.testing.assert_allclose(res.k_op, [[1.0, 2.0]])
    np.testing.assert_allclose(res.c_op, [[3.0, 4.0]])
    assert np.all(np.isnan(res.residual_ratio)) and not res.converged.any()
    ident.reset(1)
    for _ in range(400):
        res = ident.update(np.zeros(1), np.zeros(1))  # no signal at all: no division by zero
    np.testing.assert_allclose(res.k_op, [[1.0, 2.0]])


def test_converged_flag_is_honest_with_exact_model() -> None:
    _, err, res = simulate(nominal(), H, 2000)
    flags = np.array([r.converged[0] for r in res])
    assert not flags[:200].any() and flags[-1].all()
    # whenever the flag is up, the true relative gain error is within the tolerance
    assert np.all(err[:, 0][flags] <= 0.01 * 1.05)
    updated = np.array([r.updated for r in res])
    assert updated.sum() == (2000 // 93)  # one update per window from the first full window


def test_reset_equals_fresh_and_pickle_continues_identically() -> None:
    cfg = nominal()
    ident = OnlineIdentifier(cfg)
    ident.reset(2)
    simulate(cfg, np.stack([H, 1.2 * H]), 300, ident=ident)
    ident.reset(2)
    again, _, _ = simulate(cfg, np.stack([H, 1.2 * H]), 300, ident=ident)
    fresh, _, _ = simulate(cfg, np.stack([H, 1.2 * H]), 300)
    np.testing.assert_array_equal(again, fresh)
    copy = pickle.loads(pickle.dumps(ident))
    a, _, _ = simulate(cfg, np.stack([H, 1.2 * H]), 200, ident=ident)
    b, _, _ = simulate(cfg, np.stack([H, 1.2 * H]), 200, ident=copy)
    np.testing.assert_array_equal(a, b)


def test_reset_with_per_run_initial_gains() -> None:
    ident = OnlineIdentifier(nominal(k_limit=1e3))
    ident.reset(2, k_op=[[1.0, 2.0], [3.0, 5e3]], c_op=[7.0, 8.0])
    np.testing.assert_allclose(ident.k_op, [[1.0, 2.0], [3.0, 1e3]])  # saturated
    np.testing.assert_allclose(ident.c_op, [[7.0, 8.0], [7.0, 8.0]])


def test_module_doctests() -> None:
    result = doctest.testmod(ident_mod, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


# --------------------------------------------------------------------------------------------
# Convergence-time table for the report: python tests/test_identification.py
# --------------------------------------------------------------------------------------------


def _table() -> None:  # pragma: no cover - a report script, not a test
    steps = 8000  # 4 s
    print("convergence time to 1 % of the optimum from zero gains, s (harmonic 1, harmonic 2)")
    print("exact model, plant lag 3 ms, update every window (93 samples):")
    for mu in (0.1, 0.25, 0.5, 1.0, 1.5, 1.9):
        _, err, _ = simulate(nominal(mu=mu), H, steps)
        print(f"  mu = {mu:4.2f}: {convergence_time(err, DT)[0].round(3).tolist()}")
    phases = np.array([0.0, 15.0, 30.0, 45.0, 60.0, 70.0, 80.0, 90.0])
    h_true = np.exp(1j * np.deg2rad(phases))[:, None] * H[None, :]
    _, err, _ = simulate(nominal(), h_true, steps)
    t = convergence_time(err, DT)
    print("mu = 0.5, secondary-path phase error (H_true = H_model exp(j phi)):")
    for p, tt in zip(phases, t, strict=True):
        lim = step_size_limit(np.exp(1j * np.deg2rad(p)), window=93, lag=LAG / DT)
        print(f"  phi = {p:4.0f} deg: {tt.round(3).tolist()}  (predicted mu limit {lim:.3f})")


if __name__ == "__main__":  # pragma: no cover
    _table()


def test_adapt_mask_freezes_only_the_masked_runs() -> None:
    w = 135.72
    a, h, d = 2.0e5 + 3.0e4j, 0.8 * np.exp(-0.6j), 1.0e-3
    cfg = IdentificationConfig(secondary_path=(h,), omegas=(w,))
    ident = OnlineIdentifier(cfg)
    ident.reset(2)
    g = ident.gains.copy()
    adapt = np.array([True, False])
    for k in range(600):
        t = k * cfg.dt
        delta = np.full(2, np.real(d * np.exp(1j * w * t)))
        ft = np.real((a + h * g[:, 0]) * d * np.exp(1j * w * t))
        g = ident.update(ft, delta, adapt).gains
    assert g[1, 0] == 0.0  # frozen run kept its initial gain
    assert abs(g[0, 0] - (-a / h)) < 0.05 * abs(a / h)  # the other one converged
    with pytest.raises(DimensionError, match="adapt"):
        ident.update(np.zeros(2), np.zeros(2), np.array([True]))


# -- the steady-state gate (max_misfit) ------------------------------------------------------


def test_misfit_is_the_rms_of_what_the_fit_leaves(rng: np.random.Generator) -> None:
    """``misfit``: the RMS over the window of the signal minus its offset-plus-harmonics fit,
    after many ring-buffer wraps (a 10 Hz component is what the fit cannot explain)."""
    dem = HarmonicDemodulator(DT, tuple(W), window=93)
    dem.reset(2, 1)
    t = np.arange(700) * DT
    x = 3.0 + np.cos(W[0] * t) + 0.4 * np.sin(2 * np.pi * 10.0 * t) * np.array([[1.0], [0.0]])
    x = x + 1e-3 * rng.standard_normal((2, t.size))
    for k in range(t.size):
        est = dem.update(x[:, k : k + 1])
    idx = np.arange(t.size - 93, t.size)
    basis = np.stack([np.ones(93)] + [f(w * t[idx]) for w in W for f in (np.cos, np.sin)], 1)
    for b in range(2):
        coef, *_ = np.linalg.lstsq(basis, x[b, idx], rcond=None)
        want = np.sqrt(np.mean((x[b, idx] - basis @ coef) ** 2))
        assert est.misfit[b, 0] == pytest.approx(want, rel=1e-6)
    # the 10 Hz component of 0.4 leaves 0.0165 (the rest of it the fit takes for its offset and
    # harmonics: the leak the gate is for); the 1e-3 noise about 1e-3
    assert est.misfit[0, 0] > 0.01 > 0.002 > est.misfit[1, 0]


def _gated_run(max_misfit: float, steady_only: bool | None = None) -> list[IdentificationResult]:
    """A static plant whose ``Delta`` carries a decaying 10 Hz transient: every result."""
    cfg = IdentificationConfig(secondary_path=(H[0],), omegas=(OMEGA_B,), max_misfit=max_misfit)
    ident = OnlineIdentifier(cfg)
    ident.reset(1)
    out = []
    for k in range(cfg.update_samples + 1):
        t = k * DT
        d = 1e-3 * np.cos(OMEGA_B * t) + 2e-4 * np.sin(2 * np.pi * 10.0 * t) * np.exp(-t / 0.1)
        ft = np.real((A[0] + H[0] * ident.gains[0, 0]) * 1e-3 * np.exp(1j * OMEGA_B * t))
        only = None if steady_only is None else np.array([steady_only])
        out.append(ident.update(np.array([ft]), np.array([d]), steady_only=only))
    return out


def test_no_update_while_the_delta_window_is_no_steady_state() -> None:
    """The gate at its threshold exactly: a misfit ratio equal to ``max_misfit`` adapts, one
    just above it (the threshold one ulp below) does not; ``inf`` never gates."""
    free = _gated_run(np.inf)
    k = next(i for i, r in enumerate(free) if r.updated)  # the first update
    ratio = float(free[k].misfit_ratio[0])
    assert 0.001 < ratio < 0.05, ratio
    at = _gated_run(ratio)
    above = _gated_run(float(np.nextafter(ratio, 0.0)))
    assert at[k].updated and above[k].updated  # an update sample either way
    assert np.array_equal(at[k].gains, free[k].gains) and np.abs(free[k].gains).min() > 0.0
    assert np.array_equal(above[k].gains, np.zeros((1, 1)))  # held: the initial gains
    # the gate applies only to the runs ``steady_only`` names
    assert np.array_equal(_gated_run(float(np.nextafter(ratio, 0.0)), True)[k].gains, [[0j]])
    assert np.array_equal(
        _gated_run(float(np.nextafter(ratio, 0.0)), False)[k].gains, free[k].gains
    )


def _signal_run(min_signal: float, steady_only: bool = True) -> list[IdentificationResult]:
    """Two harmonics, the second hardly excited, a decaying 10 Hz transient in ``Delta``."""
    cfg = IdentificationConfig(
        secondary_path=tuple(H), omegas=tuple(W), max_misfit=1.0, min_signal=min_signal
    )
    ident = OnlineIdentifier(cfg)
    ident.reset(1)
    out = []
    for k in range(cfg.update_samples + 1):
        t = k * DT
        ph = np.array([1e-3, 2e-6]) * np.exp(1j * W * t)
        d = np.real(ph.sum()) + 2e-4 * np.sin(2 * np.pi * 10.0 * t) * np.exp(-t / 0.1)
        ft = np.real(((A + H * ident.gains[0]) * ph).sum())
        out.append(ident.update(np.array([ft]), np.array([d]), steady_only=np.array([steady_only])))
    return out


def test_min_signal_freezes_a_branch_whose_harmonic_is_under_the_misfit() -> None:
    """``min_signal``: a branch adapts while its ``|Delta_n|`` is at least ``min_signal`` times
    the window's misfit (RMS): just under that ratio (1e-9 relative) it adapts, just over it
    keeps its gain while the other branch adapts; a run the gate does not apply to adapts."""
    free = _signal_run(0.0)
    k = next(i for i, r in enumerate(free) if r.updated)
    d = np.abs(free[k].delta_phasor[0])
    ratio = float(d[1] / (free[k].misfit_ratio[0] * d[0]))  # |Delta_2| / misfit
    assert 1.0 < ratio < 5.0, ratio  # the transient's leak: above the misfit, under the gate
    assert np.abs(free[k].gains[0]).min() > 0.0 and free[k].allowed.all()
    under = _signal_run(ratio * (1.0 - 1e-9))
    assert np.array_equal(under[k].gains, free[k].gains) and under[k].allowed.all()
    over = _signal_run(ratio * (1.0 + 1e-9))
    assert over[k].gains[0, 1] == 0.0 and over[k].gains[0, 0] == free[k].gains[0, 0]
    assert over[k].allowed.tolist() == [[True, False]]
    assert np.array_equal(_signal_run(ratio * (1.0 + 1e-9), False)[k].gains, free[k].gains)
    assert not free[k - 1].allowed.any()  # no update, nothing allowed


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_min_signal_must_be_finite_and_not_negative(bad: float) -> None:
    with pytest.raises(ConfigError, match="min_signal: expected a finite number >= 0"):
        IdentificationConfig(secondary_path=(H[0],), omegas=(OMEGA_B,), min_signal=bad)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_max_misfit_must_be_positive(bad: float) -> None:
    with pytest.raises(ConfigError, match="max_misfit: expected a number > 0"):
        IdentificationConfig(secondary_path=(H[0],), omegas=(OMEGA_B,), max_misfit=bad)
