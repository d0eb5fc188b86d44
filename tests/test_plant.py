"""The two-mass plant of eq. 1-2: exact discretisation, passive transmissibility, checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from triplex.errors import DimensionError
from triplex.loop.closed_loop import Disturbance, Harmonic, simulate_loop
from triplex.loop.config import PlantConfig, reference_config
from triplex.loop.plant import TwoMassPlant, passive_transmissibility, plant_step


def test_exact_discretisation_matches_solve_ivp(rng: np.random.Generator) -> None:
    cfg = PlantConfig()
    dt, m = 5e-4, 4
    plant = TwoMassPlant(cfg, dt, m)
    steps = 30
    cmd = rng.uniform(-500, 500, steps)
    fd = rng.uniform(-1000, 1000, (steps, m))
    x = plant.initial_state(1)
    xs = [x[0]]
    for k in range(steps):
        x, _ = plant.step(x, cmd[k : k + 1], fd[k : k + 1])
        xs.append(x[0])
    h = dt / m

    z = np.zeros(7)
    for j in range(steps * m):  # integrate substep by substep so the input is smooth in each
        k, i = divmod(j, m)
        sol = solve_ivp(
            lambda t, y, k=k, i=i: plant.dynamics(t, y, np.array([cmd[k], fd[k, i]])),
            (j * h, (j + 1) * h),
            z,
            method="DOP853",
            rtol=1e-12,
            atol=1e-15,
        )
        z = sol.y[:, -1]
        if i == m - 1:
            ref = xs[k + 1]
            scale = np.maximum(np.abs(ref), 1e-9)
            np.testing.assert_allclose(z, ref, rtol=1e-7, atol=1e-9 * scale.max())
    assert plant.dynamics(0.0, z, np.zeros(2)).shape == (7,)


def test_outputs_are_consistent_with_eq_1_2(rng: np.random.Generator) -> None:
    cfg = PlantConfig()
    plant = TwoMassPlant(cfg, 5e-4, 10)
    x = rng.normal(size=(5, 7))
    out = plant.output(0.0, x)
    np.testing.assert_allclose(out.delta, out.x_r - out.x_f, atol=1e-12)
    np.testing.assert_allclose(out.f_t, cfg.k_p * x[:, 0] + cfg.c_p * x[:, 1] + x[:, 4])
    # (m_r/m) Delta'' + F_t = F_d / m
    fd = rng.normal(size=5) * 100
    dx = plant.dynamics(0.0, x, np.stack([np.zeros(5), fd], axis=1))
    np.testing.assert_allclose(cfg.m_eff * dx[:, 1] + out.f_t, fd / cfg.m, rtol=1e-12)
    # the fuselage carries F_t
    np.testing.assert_allclose(cfg.m_f * dx[:, 3], out.f_t, rtol=1e-12)


def test_passive_transmissibility_matches_eq_2_with_u_zero() -> None:
    cfg = reference_config()
    omegas = [2 * np.pi * 5.0, 135.72, 271.44]
    dist = Disturbance(harmonics=tuple(Harmonic(100.0, w) for w in omegas))
    res = simulate_loop(cfg, 5.0, dist, gains=None, record=())
    measured = res.ft_harmonics[0] / res.fd_harmonics
    expected = passive_transmissibility(cfg.plant, np.array(omegas))
    np.testing.assert_allclose(measured, expected, rtol=2e-3)
    # the passive isolator's values at the reference harmonics (about 13.6 and 26.7 dB)
    assert 13.0 < -20 * np.log10(abs(expected[1])) < 14.0


def test_batch_rows_are_independent(rng: np.random.Generator) -> None:
    plant = TwoMassPlant(PlantConfig(), 5e-4, 10)
    x = rng.normal(size=(3, 7))
    cmd = rng.normal(size=3)
    fd = rng.normal(size=(3, 10))
    xb, _ = plant.step(x, cmd, fd)
    for i in range(3):
        xi, _ = plant.step(x[i : i + 1], cmd[i : i + 1], fd[i : i + 1])
        np.testing.assert_allclose(xb[i], xi[0], rtol=1e-13, atol=1e-15)
    # a held disturbance equals the same value at every substep
    a, _ = plant.step(x, cmd, fd[:, 0])
    b, _ = plant.step(x, cmd, np.repeat(fd[:, :1], 10, axis=1))
    np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize(
    ("state", "u", "fd", "match"),
    [
        (np.zeros((2, 6)), np.zeros(2), np.zeros(2), "state"),
        (np.zeros((2, 7)), np.zeros(3), np.zeros(2), "u, f_d"),
        (np.zeros((2, 7)), np.zeros(2), np.zeros((2, 3)), "f_d"),
    ],
)
def test_plant_step_checks_shapes(
    state: np.ndarray, u: np.ndarray, fd: np.ndarray, match: str
) -> None:
    plant = TwoMassPlant(PlantConfig(), 5e-4, 10)
    with pytest.raises(DimensionError, match=match):
        plant_step(plant, state, u, fd)
