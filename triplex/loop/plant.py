"""The two-mass plant of eq. 1-2 with its servoactuator and force measurement, batched over runs.

``m_r x_r'' = F_d - F_t``, ``m_f x_f'' = F_t``, ``F_t = k_p Delta + c_p Delta' + U`` with
``Delta = x_r - x_f``; hence ``(m_r/m) Delta'' + F_t = F_d / m`` (the paper's eq. 1-2 with
``m = 1 + m_r/m_f``). The actuator force follows the command ``c`` through the servovalve
``U = c / (tau s + 1)`` (``G11 = G21``), and the transmitted force is measured through a
second-order Butterworth anti-aliasing filter.

State layout (last axis, size 7): ``[Delta, Delta', x_f, x_f', U, y, y']`` where ``y`` is the
filtered transmitted force. ``x_r = x_f + Delta``. The relative states ``[Delta, Delta', U]``
(:data:`RELATIVE_STATES`) carry the loop; ``x_f, x_f'`` hold the rigid motion of the aircraft,
which is neither observable from ``Delta`` nor controllable by the isolator's internal force.

:class:`TwoMassPlant` exposes ``dynamics(t, x, u)`` / ``output(t, x, u)`` for
``scipy.integrate.solve_ivp`` (``u = [c, F_d]``) and an exact discretisation (matrix
exponential, zero-order hold of ``c`` over a controller period and of ``F_d`` over each of
``substeps`` plant substeps) for the fixed-rate engine: :meth:`TwoMassPlant.step`.

>>> from triplex.loop.config import PlantConfig
>>> p = TwoMassPlant(PlantConfig(), dt=5e-4, substeps=10)
>>> x = p.initial_state(batch=2)
>>> x, out = p.step(x, np.zeros(2), np.full(2, 100.0))
>>> out.f_t.shape, bool(np.all(out.delta > 0))
((2,), True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from triplex._arrays import FloatArray, as_array, check_int, check_positive
from triplex.errors import DimensionError
from triplex.loop.config import PlantConfig

__all__ = [
    "N_STATES",
    "RELATIVE_STATES",
    "PlantOutput",
    "TwoMassPlant",
    "continuous_matrices",
    "passive_transmissibility",
    "plant_step",
]

N_STATES = 7
"""Length of the plant's state vector (:class:`TwoMassPlant`'s state, the rows of its ``A``)."""
RELATIVE_STATES = (0, 1, 4)
"""Indices of ``[Delta, Delta', U]``: the part of the state the isolation loop acts on."""


class PlantOutput(NamedTuple):
    """Plant outputs at a sampling instant, each of shape ``(B,)``."""

    delta: FloatArray
    """Relative displacement ``x_r - x_f`` (m)."""
    delta_dot: FloatArray
    """Relative velocity (m/s)."""
    f_t: FloatArray
    """Transmitted force ``k_p Delta + c_p Delta' + U`` (N)."""
    f_t_filtered: FloatArray
    """Transmitted force through the measurement (anti-aliasing) filter (N)."""
    u: FloatArray
    """Actuator force ``U`` (N)."""
    x_r: FloatArray
    """Raft (gearbox) displacement (m)."""
    x_f: FloatArray
    """Fuselage displacement (m)."""


def continuous_matrices(cfg: PlantConfig) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(A, B, C)`` of ``x' = A x + B [c, F_d]``, outputs ``C x`` in :class:`PlantOutput` order."""
    kp, cp, mr, mf = cfg.k_p, cfg.c_p, cfg.m_r, cfg.m_f
    inv = 1.0 / mr + 1.0 / mf
    wf = 2.0 * math.pi * cfg.measurement_filter_hz
    ft = np.array([kp, cp, 0.0, 0.0, 1.0, 0.0, 0.0])
    a = np.zeros((N_STATES, N_STATES))
    a[0, 1] = 1.0
    a[1] = -inv * ft
    a[3] = ft / mf
    a[2, 3] = 1.0
    a[4, 4] = -1.0 / cfg.tau
    a[5, 6] = 1.0
    a[6] = wf * wf * ft
    a[6, 5] -= wf * wf
    a[6, 6] -= math.sqrt(2.0) * wf
    b = np.zeros((N_STATES, 2))
    b[4, 0] = 1.0 / cfg.tau
    b[1, 1] = 1.0 / mr
    c = np.zeros((7, N_STATES))
    c[0, 0] = 1.0
    c[1, 1] = 1.0
    c[2] = ft
    c[3, 5] = 1.0
    c[4, 4] = 1.0
    c[5, 0] = 1.0
    c[5, 2] = 1.0
    c[6, 2] = 1.0
    return a, b, c


def passive_transmissibility(cfg: PlantConfig, omega: ArrayLike) -> Any:
    """``F_t / F_d`` of eq. 2 with ``U = 0``: ``(1/m)(k_p + c_p s) / (m_r/m s^2 + k_p + c_p s)``."""
    s = 1j * as_array(omega, "omega")
    num = cfg.k_p + cfg.c_p * s
    return (num / cfg.m) / (cfg.m_eff * s * s + num)


def zoh_matrices(a: FloatArray, b: FloatArray, h: float) -> tuple[FloatArray, FloatArray]:
    """Exact zero-order-hold discretisation over ``h``: ``(exp(a h), int_0^h exp(a s) ds b)``."""
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a * h
    big[:n, n:] = b * h
    e = scipy.linalg.expm(big)
    return np.asarray(e[:n, :n]), np.asarray(e[:n, n:])


@dataclass(frozen=True)
class TwoMassPlant:
    """The plant of eq. 1-2, exactly discretised for a controller period ``dt``.

    ``substeps`` plant substeps per period: the command is held over the whole period (DAC
    zero-order hold), the disturbance over each substep (sampled at the substep midpoints by
    the loop). The result is exact for such piecewise-constant inputs.
    """

    config: PlantConfig
    dt: float
    substeps: int = 10
    a: FloatArray = field(init=False, repr=False)
    b: FloatArray = field(init=False, repr=False)
    c: FloatArray = field(init=False, repr=False)
    phi: FloatArray = field(init=False, repr=False)
    gamma_c: FloatArray = field(init=False, repr=False)
    gamma_d: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.config, PlantConfig):
            raise DimensionError("config: expected a PlantConfig")
        check_positive(self.dt, "dt")
        check_int(self.substeps, "substeps", 1, 1000)
        a, b, c = continuous_matrices(self.config)
        h = self.dt / self.substeps
        phi_h, gam_h = zoh_matrices(a, b, h)
        m = self.substeps
        powers = [np.eye(N_STATES)]
        for _ in range(m - 1):
            powers.append(phi_h @ powers[-1])
        phi = phi_h @ powers[-1]
        gamma_c = sum((powers[m - 1 - i] @ gam_h[:, 0] for i in range(m)), np.zeros(N_STATES))
        gamma_d = np.stack([powers[m - 1 - i] @ gam_h[:, 1] for i in range(m)], axis=1)
        for name, value in (
            ("a", a),
            ("b", b),
            ("c", c),
            ("phi", phi),
            ("gamma_c", gamma_c),
            ("gamma_d", gamma_d),
        ):
            object.__setattr__(self, name, value)

    def initial_state(self, batch: int = 1) -> FloatArray:
        """The plant at rest, shape ``(batch, 7)``."""
        check_int(batch, "batch", 1)
        return np.zeros((batch, N_STATES))

    def dynamics(self, t: float, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """State derivative ``A x + B u`` for ``x`` (..., 7), ``u = [c, F_d]`` (..., 2)."""
        xa = np.asarray(x, dtype=np.float64)
        ua = np.asarray(u, dtype=np.float64)
        return np.asarray(xa @ self.a.T + ua @ self.b.T)

    def output(self, t: float, x: ArrayLike, u: ArrayLike | None = None) -> PlantOutput:
        """The outputs of state ``x`` (no direct feedthrough of ``u``)."""
        y = np.asarray(x, dtype=np.float64) @ self.c.T
        return PlantOutput(*(y[..., i] for i in range(7)))

    def step(
        self, state: FloatArray, command: FloatArray, f_d: FloatArray
    ) -> tuple[FloatArray, PlantOutput]:
        """Advance one controller period: ``state`` (B, 7), ``command`` (B,) held (ZOH),
        ``f_d`` (B,) held over the period or (B, substeps) one value per substep.

        Returns the new state and the outputs at the end of the period (the next sample).
        """
        if f_d.ndim == 1:
            forced = f_d[:, None] * self.gamma_d.sum(axis=1)
        else:
            forced = f_d @ self.gamma_d.T
        new = state @ self.phi.T + command[:, None] * self.gamma_c + forced
        return new, self.output(0.0, new)


def plant_step(
    plant: TwoMassPlant, state: ArrayLike, u: ArrayLike, f_d: ArrayLike
) -> tuple[FloatArray, PlantOutput]:
    """Checked form of :meth:`TwoMassPlant.step` (converts and checks the arrays)."""
    x = as_array(state, "state", ndim=2, last=N_STATES)
    c = as_array(u, "u", ndim=1)
    d = as_array(f_d, "f_d", min_ndim=1)
    if c.shape[0] != x.shape[0] or d.shape[0] != x.shape[0]:
        raise DimensionError(
            f"u, f_d: expected a first axis of the batch size {x.shape[0]}, got {c.shape} and "
            f"{d.shape}"
        )
    if d.ndim == 2 and d.shape[1] != plant.substeps:
        raise DimensionError(f"f_d: expected shape (B,) or (B, {plant.substeps}), got {d.shape}")
    if d.ndim > 2:
        raise DimensionError(f"f_d: expected shape (B,) or (B, {plant.substeps}), got {d.shape}")
    return plant.step(x, c, d)
