"""The closed loop: isolation targets, settling, manoeuvre, identification, poles, metrics."""

from __future__ import annotations

import numpy as np
import pytest

from triplex.errors import ConfigError, DimensionError, ScenarioError
from triplex.loop.closed_loop import (
    Disturbance,
    Harmonic,
    Manoeuvre,
    _quantize,
    closed_loop_poles,
    isolation_response,
    open_loop_response,
    paper_disturbance,
    simulate_loop,
)
from triplex.loop.config import reference_config
from triplex.loop.control import solve_hdc_gains
from triplex.loop.metrics import fit_harmonics, isolation_db, settle_time, whole_periods
from triplex.quantizer import Quantizer

CFG = reference_config()


@pytest.mark.parametrize("converters", ["float", "12bit"])
def test_isolation_above_90_db_at_both_harmonics(converters: str) -> None:
    res = simulate_loop(CFG, 3.0, paper_disturbance(CFG), converters=converters, record=())  # type: ignore[arg-type]
    assert res.isolation_db.shape == (1, 2)
    assert np.all(res.isolation_db > 90.0)


def test_passive_isolation_is_small_and_noise_costs_isolation() -> None:
    passive = simulate_loop(CFG, 3.0, paper_disturbance(CFG), gains=None, record=())
    assert np.all(passive.isolation_db < 30.0)
    quiet = simulate_loop(CFG, 3.0, paper_disturbance(CFG), converters="12bit", record=())
    noisy = simulate_loop(
        CFG,
        3.0,
        paper_disturbance(CFG),
        converters="12bit",
        sensor_noise=True,
        seed=3,
        batch=4,
        record=(),
    )
    rms = np.sqrt(np.mean(np.abs(noisy.ft_harmonics) ** 2, axis=0))
    noisy_db = isolation_db(noisy.fd_harmonics, rms)
    assert noisy_db[0] < quiet.isolation_db[0, 0]  # noise costs isolation at w_b
    assert np.all(noisy.isolation_db > 80.0)


def test_transmitted_force_below_one_percent_within_0_6_s() -> None:
    res = simulate_loop(CFG, 1.5, Disturbance.sine(1000.0, CFG.controller.omega_b), record=["f_t"])
    assert res.f_t is not None
    ts = settle_time(res.f_t, res.t, 10.0)
    assert float(ts[0]) < 0.6
    # without control it never settles
    passive = simulate_loop(
        CFG, 1.5, Disturbance.sine(1000.0, CFG.controller.omega_b), gains=None, record=["f_t"]
    )
    assert passive.f_t is not None
    assert np.isnan(settle_time(passive.f_t, passive.t, 10.0)[0])


def test_manoeuvre_returns_to_zero_deflection_and_counter_case_does_not() -> None:
    man = Disturbance(manoeuvre=Manoeuvre(3.0, ramp_time=1.0))
    res = simulate_loop(CFG, 2.5, man, record=["delta", "f_t"])
    assert res.delta is not None and res.f_t is not None
    peak = np.abs(res.delta[0]).max()
    assert 1e-4 < peak < 5e-3  # within the ADC range
    assert abs(res.delta[0, -1]) < 1e-3 * peak
    rec = settle_time(res.delta, res.t, 0.01 * peak, t_start=1.0)
    assert float(rec[0]) < 0.6
    # the whole aircraft accelerates: F_t settles at F_d / m
    fd = 3.0 * 9.80665 * CFG.plant.m_r
    np.testing.assert_allclose(res.f_t[0, -1], fd / CFG.plant.m, rtol=1e-6)
    behind = simulate_loop(
        CFG.replace(controller={"cdc_through_bpf": True}), 2.5, man, record=["delta"]
    )
    assert behind.delta is not None
    # the BPF has no DC gain: the integrator cannot remove the static deflection (about 7 mm)
    static = fd / CFG.plant.m / CFG.plant.k_p
    assert abs(behind.delta[0, -1]) > 0.9 * static > 5e-3


def test_identification_converges_within_one_percent_in_1_5_s() -> None:
    opt = solve_hdc_gains(CFG).gains
    res = simulate_loop(CFG, 2.0, paper_disturbance(CFG), gains="identify", record=["gains"])
    assert res.gains is not None
    err = (np.abs(res.gains[0] - opt) / np.abs(opt)).max(axis=(1, 2))
    outside = np.nonzero(err > 0.01)[0]
    assert outside.size and res.t[outside[-1] + 1] < 1.5
    np.testing.assert_allclose(res.final_gains[0], opt, rtol=1e-3)
    assert np.all(res.isolation_db > 90.0)


def test_batch_matches_single_runs_and_noise_streams_are_per_run() -> None:
    opt = solve_hdc_gains(CFG).gains
    gains = np.stack([opt, opt * 1.01, opt * 0.99])
    dist = paper_disturbance(CFG)
    kw = {"converters": "12bit", "sensor_noise": True, "seed": 11, "record": ["f_t"]}
    batch = simulate_loop(CFG, 0.3, dist, gains=gains, batch=3, **kw)  # type: ignore[arg-type]
    alone = simulate_loop(CFG, 0.3, dist, gains=gains[:1], batch=1, **kw)  # type: ignore[arg-type]
    assert batch.f_t is not None and alone.f_t is not None
    np.testing.assert_allclose(batch.f_t[0], alone.f_t[0], rtol=1e-9, atol=1e-9)
    assert not np.array_equal(batch.f_t[1], batch.f_t[0])


def test_inner_quantizer_equals_quantizer(rng: np.random.Generator) -> None:
    q = Quantizer(12, 5e-3)
    x = np.concatenate([rng.uniform(-6e-3, 6e-3, 2000), (np.arange(-10, 10) + 0.5) * q.lsb])
    out = _quantize(x, q.lsb, -q.mid_word, q.max_word - q.mid_word)
    np.testing.assert_array_equal(out, q.quantize(x))


def test_closed_loop_poles_and_open_loop_response() -> None:
    opt = solve_hdc_gains(CFG).gains
    poles = closed_loop_poles(CFG, opt)
    assert poles.stable and poles.spectral_radius < 1.0
    # a wider BPF keeps the notch but destabilises the loop
    wide = CFG.replace(controller={"bpf_damping": 0.3})
    assert not closed_loop_poles(wide, solve_hdc_gains(wide).gains).stable
    # 1 + G = (m_r/m s^2 + N) / (m_r/m s^2 + c_p s + k_p): at the notch |1 + G| = |M s^2 / D|
    w = np.asarray(CFG.controller.omegas)
    g = open_loop_response(CFG, opt, w)
    p = CFG.plant
    s = 1j * w
    expected = np.abs(p.m_eff * s * s / (p.m_eff * s * s + p.c_p * s + p.k_p))
    np.testing.assert_allclose(np.abs(1 + g), expected, rtol=1e-9)


def test_unstable_configuration_grows_in_time() -> None:
    wide = CFG.replace(controller={"bpf_damping": 0.3})
    res = simulate_loop(wide, 6.0, paper_disturbance(wide), record=["delta"])
    assert res.delta is not None
    early = np.abs(res.delta[0, 2000:4000]).max()
    late = np.abs(res.delta[0, -2000:]).max()
    assert late > 1.5 * early


def test_notch_is_narrow() -> None:
    opt = solve_hdc_gains(CFG).gains
    wb = CFG.controller.omega_b
    iso = isolation_response(CFG, opt, np.array([wb * 1.005, wb + 2 * np.pi * 1e-4]))
    assert iso[0] < 45.0  # a 0.5 % rotor speed error
    assert iso[1] > 90.0  # 0.1 mHz off


def test_metrics() -> None:
    t = np.arange(6000) * 5e-4
    a = 1000.0 * np.sin(135.72 * t + 0.3) + 7.0 + 2.0 * np.cos(271.44 * t)
    t0, t1 = whole_periods(1.0, 3.0, 135.72)
    fit = fit_harmonics(a, t, [135.72, 271.44], t_start=t0, t_stop=t1)
    np.testing.assert_allclose(fit, [-1000j * np.exp(0.3j), 2.0], atol=1e-8)
    assert float(isolation_db(1000.0, 1e-2)) == pytest.approx(100.0)
    with pytest.raises(ConfigError, match="shorter than one period"):
        whole_periods(0.0, 0.01, 135.72)


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"converters": "16bit"}, ConfigError, "converters"),
        ({"gains": "best"}, ConfigError, "gains"),
        ({"gains": np.zeros((3, 2))}, DimensionError, "gains"),
        ({"record": ["x"]}, ConfigError, "record"),
    ],
)
def test_simulate_loop_rejects_bad_arguments(
    kwargs: dict[str, object], exc: type[Exception], match: str
) -> None:
    with pytest.raises(exc, match=match):
        simulate_loop(CFG, 0.1, paper_disturbance(CFG), **kwargs)  # type: ignore[arg-type]


def test_disturbance_checks() -> None:
    with pytest.raises(ScenarioError, match="levels"):
        Disturbance(harmonics=(Harmonic(1.0, 1.0),), levels=((1.0, 2.0), (0.5, 1.0)))
    with pytest.raises(ScenarioError, match="amplitude"):
        Harmonic(-1.0, 1.0)
    d = Disturbance(harmonics=(Harmonic(1.0, 10.0),), levels=((0.5, 2.0),))
    np.testing.assert_allclose(d.level(np.array([0.0, 0.6])), [1.0, 2.0])


def test_identification_with_a_single_harmonic_does_not_diverge() -> None:
    # The paper's 1000 sin(w_b t) has no 2 w_b component: the second branch must not adapt on
    # noise alone (it did, and the loop diverged to 1e21 N/m gains, before min_excitation).
    cfg = reference_config()
    dist = Disturbance.sine(1000.0, cfg.controller.omega_b)
    r = simulate_loop(
        cfg, 3.0, dist, gains="identify", converters="12bit", sensor_noise=True, seed=4
    )
    design = solve_hdc_gains(cfg).gains
    assert np.all(np.isfinite(r.final_gains))
    assert np.all(np.abs(r.final_gains) < 3.0 * np.abs(design))
    assert r.isolation_db[0, 0] > 80.0
