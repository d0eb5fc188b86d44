"""The sampled-data control law: HDC solve, discretisation, CDC placement, Routh bound."""

from __future__ import annotations

import numpy as np
import pytest

from triplex.errors import DimensionError
from triplex.loop.closed_loop import closed_loop_poles, isolation_response
from triplex.loop.config import ControllerConfig, reference_config
from triplex.loop.control import (
    DiscreteController,
    continuous_hdc_gains,
    controller_step,
    ku_routh_bound,
    numerator_parts,
    sampled_numerator,
    solve_hdc_gains,
)


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"harmonics": (1, 2, 3)},
        {"rate_hz": 1000.0},
        {"cdc_through_bpf": True},
        {"g0": 5.0e3, "bpf_damping": 0.05},
    ],
)
def test_sampled_data_solve_zeroes_the_numerator(changes: dict[str, object]) -> None:
    cfg = reference_config().replace(controller=changes)
    sol = solve_hdc_gains(cfg)
    w = sol.omegas
    scale = np.abs(cfg.plant.k_p + 1j * w * cfg.plant.c_p)
    assert np.all(np.abs(sol.residual) / scale < 1e-9)
    # and the residual is what sampled_numerator says for these gains
    np.testing.assert_allclose(sampled_numerator(cfg, sol.gains, w), sol.residual, atol=1e-6)
    if not changes:  # reference set: the actuator cancels the elastomer, negative gains
        assert np.all(sol.k_op < 0) and np.all(sol.c_op < 0)


def test_joint_solve_differs_from_branch_by_branch() -> None:
    cfg = reference_config()
    w = np.asarray(cfg.controller.omegas)
    a0, b = numerator_parts(cfg, w)
    # branch 1 alone, ignoring the leakage of branch 2 into w_b (and vice versa)
    alone = []
    for i in range(2):
        m = np.array([[b[i, i, 0].real, b[i, i, 1].real], [b[i, i, 0].imag, b[i, i, 1].imag]])
        alone.append(np.linalg.solve(m, [-a0[i].real, -a0[i].imag]))
    alone_g = np.array(alone)
    joint = solve_hdc_gains(cfg).gains
    rel = np.abs(alone_g[0, 0] - joint[0, 0]) / abs(joint[0, 0])
    assert rel > 0.05
    assert np.all(isolation_response(cfg, alone_g, w) < 60.0)


def test_continuous_design_run_at_2khz_is_far_from_90_db() -> None:
    cfg = reference_config()
    w = np.asarray(cfg.controller.omegas)
    cont = isolation_response(cfg, continuous_hdc_gains(cfg).gains, w)
    samp = isolation_response(cfg, solve_hdc_gains(cfg).gains, w)
    assert np.all(cont < 60.0)
    assert np.all(samp > 200.0)


def test_frequency_response_matches_time_steps() -> None:
    cfg = ControllerConfig()
    ctrl = DiscreteController(cfg)
    gains = np.array([[-1.0e5, -700.0], [-6.0e4, -900.0]])
    w = 2 * np.pi * 35.0
    k = np.arange(6000)
    d = np.cos(w * k * cfg.dt)
    x = ctrl.initial_state(1)
    out = np.empty(k.size)
    for i in k:
        x, c = ctrl.step(x, d[i : i + 1], gains[None])
        out[i] = c[0]
    resp = ctrl.frequency_response(np.array([w]))
    h = resp.base[0] + np.sum(gains * resp.branch[0])
    expected = np.real(h * np.exp(1j * w * k * cfg.dt))
    # the integrator keeps a constant from its start; compare the oscillating part at the end
    tail = slice(4000, None)
    np.testing.assert_allclose(
        out[tail] - out[tail].mean(), expected[tail] - expected[tail].mean(), atol=1e-6 * abs(h)
    )


def test_prewarped_bpf_peaks_at_its_harmonic() -> None:
    cfg = ControllerConfig()
    ctrl = DiscreteController(cfg)
    resp = ctrl.frequency_response(np.asarray(cfg.omegas))
    for i, w in enumerate(cfg.omegas):
        np.testing.assert_allclose(resp.branch[i, i, 0], 1.0, atol=1e-12)
        # the derivative output is j w times the BPF at the centre
        np.testing.assert_allclose(resp.branch[i, i, 1], 1j * w, rtol=1e-12)


def test_cdc_behind_the_bpf_loses_the_integral_action() -> None:
    w = np.array([1e-3, 1e-4])
    on_delta = DiscreteController(ControllerConfig()).frequency_response(w).base
    behind = DiscreteController(ControllerConfig(cdc_through_bpf=True)).frequency_response(w).base
    # K_u / s: |C| w -> K_u at low frequency; behind the BPF the DC gain stays finite
    np.testing.assert_allclose(np.abs(on_delta) * w, 8e5, rtol=1e-3)
    assert abs(behind[1]) / abs(behind[0]) < 1.001  # no 1/s growth: no integral action
    assert abs(on_delta[1]) / abs(on_delta[0]) > 9.9


def test_routh_bound_on_ku() -> None:
    cfg = reference_config()
    bound = ku_routh_bound(cfg.plant, cfg.controller.c3)
    assert cfg.controller.k_u < bound
    zero = np.zeros((2, 2))
    # without HDC the sampled-data loop follows the Routh bound within 10 %
    assert closed_loop_poles(cfg.replace(controller={"k_u": 0.9 * bound}), zero).stable
    assert not closed_loop_poles(cfg.replace(controller={"k_u": 1.1 * bound}), zero).stable
    # the continuous third-order polynomial changes stability at the bound
    p = cfg.plant
    for f, stable in ((0.99, True), (1.01, False)):
        roots = np.roots([p.m_eff, p.c_p + cfg.controller.c3, p.k_p, f * bound])
        assert bool(np.all(roots.real < 0)) is stable


def test_controller_step_checks_and_broadcasts(rng: np.random.Generator) -> None:
    ctrl = DiscreteController(ControllerConfig())
    x = rng.normal(size=(4, ctrl.n_states))
    d = rng.normal(size=4) * 1e-3
    g = rng.normal(size=(2, 2)) * 1e4
    x1, c1 = controller_step(ctrl, x, d, g)
    x2, c2 = controller_step(ctrl, x, d, np.broadcast_to(g, (4, 2, 2)))
    np.testing.assert_array_equal(c1, c2)
    np.testing.assert_array_equal(x1, x2)
    with pytest.raises(DimensionError, match="gains"):
        controller_step(ctrl, x, d, np.zeros((4, 3, 2)))
    with pytest.raises(DimensionError, match="delta"):
        controller_step(ctrl, x, np.zeros(3), g)
    # one branch's gains (1, 2) are not every branch's: they used to broadcast silently
    with pytest.raises(DimensionError, match=r"^gains: expected shape \(2, 2\) or \(4, 2, 2\)"):
        controller_step(ctrl, x, d, g[:1])
    with pytest.raises(DimensionError, match=r"^gains: expected shape \(2, 2\) or \(4, 2, 2\)"):
        controller_step(ctrl, x, d, np.zeros((4, 2)))  # (B, 2): used to fail inside numpy


def test_hdc_solve_for_another_actuator_zeroes_its_numerator() -> None:
    from triplex.loop.config import reference_config
    from triplex.loop.control import sampled_numerator, solve_hdc_gains

    cfg = reference_config()

    def second_order(w: np.ndarray) -> np.ndarray:
        s = 1j * w
        return 1.0 / ((1.5e-3 * s + 1.0) * (2.3e-4 * s + 1.0))

    g = solve_hdc_gains(cfg, second_order)
    n = sampled_numerator(cfg, g.gains, g.omegas, second_order)
    assert np.all(np.abs(n) < 1e-9 * cfg.plant.k_p)
    # and it is not the first-order design
    assert not np.allclose(g.gains, solve_hdc_gains(cfg).gains, rtol=1e-3)
