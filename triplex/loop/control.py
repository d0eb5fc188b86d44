"""The control law of section 4 as a sampled-data controller for ONE channel, batched over runs.

The paper's law is
``U = [G21 G_BPF (G_HDC + G0 + G_CDC) + G11 G3] Delta``. triplex implements

``U = G_a(s) * ZOH * [ sum_n (K_op,n + C_op,n s) BPF_n Delta + G0 sum_n BPF_n Delta
+ (K_u / s) Delta + G3 Delta ]``

with ``G_a = G11 = G21 = 1/(tau s + 1)`` the servoactuator (part of the plant, see
:mod:`triplex.loop.plant`), one band-pass filter ``BPF_n = 2 zeta w_n s / (s^2 + 2 zeta w_n s +
w_n^2)`` per harmonic followed by the HDC of eq. 3, the CDC of eq. 4 on ``Delta`` itself and ``G3 =
c3 s / (s / w_r + 1)``. The CDC sits on ``Delta``, not behind the BPF as the paper's bracket reads:
a band-pass filter has no DC gain, so ``G_BPF K_u / s`` has none either and the manoeuvre deflection
would not return to zero (``ControllerConfig.cdc_through_bpf=True`` reproduces the paper's bracket
as a counter-case).

Discretisation: every block by the bilinear (Tustin) map; each BPF is prewarped at its own
centre ``w_n``, so the discrete filter peaks at exactly ``w_n`` with unit gain and zero phase.
Tustin keeps the derivative ``C_op s`` proper (it is taken from the BPF state) and maps the
stable continuous blocks to stable discrete ones. The choice is not what makes the notch: the
HDC gains are solved for the discrete controller, the DAC hold and the actuator together
(:func:`solve_hdc_gains`), which zeroes the sampled-data numerator of eq. 2 at every harmonic.

The controller is a linear discrete system whose HDC gains enter its output linearly:
``x[k+1] = A x[k] + B Delta[k]``,
``c[k] = Cb x[k] + Db Delta[k] + sum_n (K_n Y_n0[k] + C_n Y_n1[k])`` with
``Y_n = Cy_n x[k] + Dy_n Delta[k]`` the BPF output and its derivative. So the gains can change at
every step (on-line identification) without touching the state.

>>> from triplex.loop.config import reference_config
>>> cfg = reference_config()
>>> sol = solve_hdc_gains(cfg)
>>> bool(np.all(sol.k_op < 0)), bool(np.max(np.abs(sol.residual)) < 1e-6)
(True, True)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import FloatArray, as_array, as_flags, as_input, check_int
from triplex._kernels import controller_step as _controller_kernel
from triplex.errors import ConfigError, DimensionError
from triplex.loop.config import ControllerConfig, LoopConfig, PlantConfig
from triplex.loop.identification import zoh_response

__all__ = [
    "ControllerResponse",
    "DiscreteController",
    "HdcGains",
    "actuator_response",
    "continuous_hdc_gains",
    "controller_step",
    "ku_routh_bound",
    "numerator_parts",
    "sampled_numerator",
    "secondary_path",
    "solve_hdc_gains",
    "zoh_response",
]


def _bilinear(
    a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray, t: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Tustin map ``s = (2/t)(z-1)/(z+1)`` of ``(A, B, C, D)``; prewarp by passing a warped t."""
    n = a.shape[0]
    eye = np.eye(n)
    m = np.linalg.inv(eye - a * t / 2.0)
    ad = m @ (eye + a * t / 2.0)
    bd = m @ b * t
    cd = c @ m
    dd = d + c @ m @ b * (t / 2.0)
    return ad, bd, cd, dd


class ControllerResponse(NamedTuple):
    """Discrete frequency response ``C(e^{jwT})`` split into its gain-free and HDC parts."""

    base: Any
    """Complex (W,): CDC + G3 + G0 * BPF bank (independent of the HDC gains)."""
    branch: Any
    """Complex (W, n, 2): BPF_n and s * BPF_n, to be weighted by ``(K_op,n, C_op,n)``."""


@dataclass(frozen=True)
class DiscreteController:
    """The discretised control law of one channel (matrices built from a config).

    State shape ``(B, n_states)``, one row per run. See the module docstring for the equations.
    """

    config: ControllerConfig
    a: FloatArray = field(init=False, repr=False)
    b: FloatArray = field(init=False, repr=False)
    cb: FloatArray = field(init=False, repr=False)
    db: float = field(init=False, repr=False)
    cy: FloatArray = field(init=False, repr=False)
    dy: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        cfg = self.config
        if not isinstance(cfg, ControllerConfig):
            raise ConfigError("config: expected a ControllerConfig")
        t = cfg.dt
        n = len(cfg.harmonics)
        ns = 2 * n + 2
        a = np.zeros((ns, ns))
        b = np.zeros(ns)
        cy = np.zeros((n, 2, ns))
        dy = np.zeros((n, 2))
        z = cfg.bpf_damping
        for i, w in enumerate(cfg.omegas):
            ac = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
            bc = np.array([[0.0], [1.0]])
            cc = np.array([[0.0, 2.0 * z * w], [-2.0 * z * w * w * w, -4.0 * z * z * w * w]])
            dc = np.array([[0.0], [2.0 * z * w]])
            tw = 2.0 * math.tan(w * t / 2.0) / w
            ad, bd, cd, dd = _bilinear(ac, bc, cc, dc, tw)
            sl = slice(2 * i, 2 * i + 2)
            a[sl, sl] = ad
            b[sl] = bd[:, 0]
            cy[i, :, sl] = cd
            dy[i] = dd[:, 0]
        # Input of the CDC: Delta, or the BPF bank output (the paper's bracket).
        v_c = np.zeros(ns)
        v_d = 1.0
        if cfg.cdc_through_bpf:
            v_c = cy[:, 0, :].sum(axis=0)
            v_d = float(dy[:, 0].sum())
        ic = 2 * n
        a[ic] += t * v_c
        a[ic, ic] += 1.0
        b[ic] = t * v_d
        cb = np.zeros(ns)
        cb[ic] = cfg.k_u
        cb += cfg.k_u * (t / 2.0) * v_c
        db = cfg.k_u * (t / 2.0) * v_d
        # G3 = c3 s / (s / wr + 1) = c3 wr - c3 wr^2 / (s + wr)
        wr = 2.0 * math.pi * cfg.g3_rolloff_hz
        ad3, bd3, cd3, dd3 = _bilinear(
            np.array([[-wr]]),
            np.array([[1.0]]),
            np.array([[-cfg.c3 * wr * wr]]),
            np.array([[cfg.c3 * wr]]),
            t,
        )
        ig = 2 * n + 1
        a[ig, ig] = ad3[0, 0]
        b[ig] = bd3[0, 0]
        cb[ig] = cd3[0, 0]
        db += float(dd3[0, 0])
        # G0 behind the BPF bank.
        cb += cfg.g0 * cy[:, 0, :].sum(axis=0)
        db += cfg.g0 * float(dy[:, 0].sum())
        for name, value in (("a", a), ("b", b), ("cb", cb), ("db", db), ("cy", cy), ("dy", dy)):
            object.__setattr__(self, name, value)

    @property
    def n_states(self) -> int:
        """Number of controller states: two per HDC branch, the CDC integrator, G3."""
        return int(self.a.shape[0])

    @property
    def n_branches(self) -> int:
        """Number of HDC branches (harmonics)."""
        return len(self.config.harmonics)

    def initial_state(self, batch: int = 1) -> FloatArray:
        """Zero state, shape ``(batch, n_states)``."""
        check_int(batch, "batch", 1)
        return np.zeros((batch, self.n_states))

    def reset(self, state: FloatArray, mask: ArrayLike) -> FloatArray:
        """``state`` with the runs where ``mask`` (B,) is true back at :meth:`initial_state`."""
        m = as_flags(mask, "mask", ndim=1)
        if m.shape[0] != state.shape[0]:
            raise DimensionError(f"mask: expected shape ({state.shape[0]},), got {m.shape}")
        return np.asarray(np.where(m[:, None], 0.0, state), dtype=np.float64)

    def step(
        self, state: FloatArray, delta: FloatArray, gains: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """One sample (unchecked fast path of :func:`controller_step`)."""
        # A compiled kernel, row by row (not BLAS): a run gives bit-identical numbers alone or
        # in a batch (triplex._kernels.controller_step).
        a = np.ascontiguousarray
        # writable: a read-only view (broadcast_to) would be another kernel specialisation
        g = np.broadcast_to(gains, (state.shape[0], self.cy.shape[0], 2))
        g = np.require(g, np.float64, ["C", "W"])
        new, command = _controller_kernel(
            a(state, dtype=np.float64), a(delta, dtype=np.float64), g,
            a(self.cy.reshape(self.cy.shape[0], 2, -1)), a(self.dy), a(self.cb),
            float(self.db), a(self.a), a(self.b),
        )  # fmt: skip
        return new, command

    def frequency_response(self, omega: ArrayLike) -> ControllerResponse:
        """``C(e^{j w T})`` at the angular frequencies ``omega`` (rad/s), split by gain."""
        w = as_array(omega, "omega", ndim=1)
        zs = np.exp(1j * w * self.config.dt)
        eye = np.eye(self.n_states)
        # (W, ns): (zI - A)^-1 B
        xs = np.stack([np.linalg.solve(z * eye - self.a, self.b) for z in zs])
        base = xs @ self.cb + self.db
        branch = np.einsum("nks,ws->wnk", self.cy, xs) + self.dy[None]
        return ControllerResponse(base=base, branch=branch)


def controller_step(
    ctrl: DiscreteController, state: ArrayLike, delta: ArrayLike, gains: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Advance the controller of one channel by one sample; returns ``(state, command)``.

    ``state`` (B, n_states), ``delta`` (B,) the measured relative displacement (m), ``gains``
    (B, n, 2) or (n, 2) with ``[..., 0] = K_op,n`` (N/m) and ``[..., 1] = C_op,n`` (N s/m).
    The command (N, shape (B,)) is what goes to the DAC.

    Inputs are real numbers for at least one run (bool, complex, object or string arrays are a
    :class:`DimensionError`); NaN, infinity and magnitudes above 1e100
    (:data:`triplex._arrays.MAX_MAGNITUDE`: the command multiplies a gain by a filter state)
    a :class:`~triplex.errors.NonFiniteError`. ``gains`` of shape (n, 2) apply to every run;
    any other 2-D shape is a :class:`DimensionError` (a (1, 2) used to broadcast silently
    over every branch).

    >>> from triplex.loop.config import ControllerConfig
    >>> ctrl = DiscreteController(ControllerConfig())
    >>> x, c = controller_step(ctrl, ctrl.initial_state(3), [1e-3, 0.0, -1e-3], np.zeros((2, 2)))
    >>> c.shape, bool(c[0] > 0 and c[1] == 0 and c[2] < 0)
    ((3,), True)
    """
    x = as_input(state, "state", ndim=2, last=ctrl.n_states)
    d = as_input(delta, "delta", ndim=1)
    g = as_input(gains, "gains", min_ndim=2, last=2, runs=False)
    if d.shape[0] != x.shape[0]:
        raise DimensionError(f"delta: expected shape ({x.shape[0]},), got {d.shape}")
    if g.ndim == 2:
        if g.shape != (ctrl.n_branches, 2):
            raise DimensionError(
                f"gains: expected shape ({ctrl.n_branches}, 2) or "
                f"({x.shape[0]}, {ctrl.n_branches}, 2), got {g.shape}"
            )
        g = np.broadcast_to(g, (x.shape[0], ctrl.n_branches, 2))
    if g.shape != (x.shape[0], ctrl.n_branches, 2):
        raise DimensionError(
            f"gains: expected shape ({x.shape[0]}, {ctrl.n_branches}, 2), got {g.shape}"
        )
    return ctrl.step(x, d, np.asarray(g))


def actuator_response(cfg: PlantConfig, omega: ArrayLike) -> Any:
    """Servovalve/actuator ``G21(jw) = 1 / (j w tau + 1)``."""
    w = as_array(omega, "omega")
    return 1.0 / (1j * w * cfg.tau + 1.0)


ActuatorModel = Callable[[FloatArray], Any]
"""A frequency response ``omega (W,) -> complex (W,)`` from command to actuator force."""


def numerator_parts(
    cfg: LoopConfig, omega: ArrayLike, actuator: ActuatorModel | None = None
) -> tuple[Any, Any]:
    """``(a0, b)`` with ``N(jw) = a0 + sum_n (K_n b[..., n, 0] + C_n b[..., n, 1])``.

    ``a0`` (W,) is the numerator with zero HDC gains, ``b`` (W, n, 2) the sensitivity of ``N``
    to each gain: ``N`` is affine in the gains. ``actuator`` replaces ``G21`` (default
    :func:`actuator_response`), e.g. by the triplex servovalve's response.
    """
    ctrl = DiscreteController(cfg.controller)
    w = as_array(omega, "omega", ndim=1)
    resp = ctrl.frequency_response(w)
    p = cfg.plant
    g21 = actuator_response(p, w) if actuator is None else np.asarray(actuator(w))
    path = g21 * zoh_response(w, ctrl.config.dt)
    a0 = p.k_p + 1j * w * p.c_p + path * resp.base
    return a0, path[:, None, None] * resp.branch


def sampled_numerator(
    cfg: LoopConfig, gains: ArrayLike, omega: ArrayLike, actuator: ActuatorModel | None = None
) -> Any:
    """Numerator of eq. 2 for the sampled-data loop, ``N(jw) = k_p + j w c_p + U/Delta`` (N/m).

    ``U/Delta = G21(jw) ZOH(jw) C(e^{jwT})`` (fundamental component; the images of the hold are
    filtered by the plant). ``gains`` (n, 2) or (B, n, 2); result (W,) or (B, W).
    """
    g = as_array(gains, "gains", min_ndim=2, last=2)
    a0, b = numerator_parts(cfg, omega, actuator)
    return a0 + np.einsum("...nk,wnk->...w", g, b)


class HdcGains(NamedTuple):
    """HDC gains per harmonic and the numerator they leave."""

    k_op: FloatArray
    """Proportional gains ``K_op,n`` (N/m), shape (n,)."""
    c_op: FloatArray
    """Derivative gains ``C_op,n`` (N s/m), shape (n,)."""
    omegas: FloatArray
    """The harmonic frequencies ``n omega_b`` (rad/s)."""
    residual: Any
    """Complex numerator ``N(j n omega_b)`` left by these gains in the sampled-data loop."""

    @property
    def gains(self) -> FloatArray:
        """``(n, 2)`` array ``[[K_op,1, C_op,1], ...]``, the layout the controller takes."""
        return np.stack([self.k_op, self.c_op], axis=-1)


def _solve(a0: Any, b: Any, omegas: FloatArray) -> FloatArray:
    """Solve ``a0_i + sum_p theta_p b_ip = 0`` (complex, i = harmonic) for real theta (2n,).

    The ``C_op`` columns are scaled by the harmonic frequency so the real system is balanced;
    one step of iterative refinement brings the residue to rounding level.
    """
    scale = np.repeat(1.0 / np.asarray(omegas), 2)
    scale[0::2] = 1.0
    bs = b * scale
    m = np.concatenate([bs.real, bs.imag], axis=0)
    r = -np.concatenate([a0.real, a0.imag])
    theta = np.linalg.solve(m, r)
    theta = theta + np.linalg.solve(m, r - m @ theta)
    return np.asarray(theta * scale)


def solve_hdc_gains(cfg: LoopConfig, actuator: ActuatorModel | None = None) -> HdcGains:
    """Gains zeroing the sampled-data numerator of eq. 2 at every harmonic, solved jointly.

    ``N`` is affine in ``theta = (K_op,1, C_op,1, ..., K_op,n, C_op,n)``; its real and imaginary
    parts at the ``n`` harmonics give a ``2n x 2n`` real system. Jointly because each BPF leaks
    into the other harmonics; for the sampled-data loop (discrete controller, ZOH, actuator)
    because a continuous design run at 2 kHz leaves a large residue. ``actuator`` replaces
    ``G21`` (see :func:`numerator_parts`).
    """
    w = np.asarray(cfg.controller.omegas)
    n = len(w)
    a0, b = numerator_parts(cfg, w, actuator)
    theta = _solve(a0, b.reshape(n, 2 * n), w)
    g = theta.reshape(n, 2)
    return HdcGains(g[:, 0].copy(), g[:, 1].copy(), w, sampled_numerator(cfg, g, w, actuator))


def continuous_hdc_gains(cfg: LoopConfig) -> HdcGains:
    """Gains zeroing the CONTINUOUS numerator (analogue BPF, no hold): a design to compare with.

    ``residual`` is still the sampled-data numerator these gains leave when run at
    ``controller.rate_hz``.
    """
    c = cfg.controller
    w = np.asarray(c.omegas)
    s = 1j * w
    z = c.bpf_damping
    bpf = np.stack([2 * z * wn * s / (s * s + 2 * z * wn * s + wn * wn) for wn in w], axis=1)
    wr = 2.0 * math.pi * c.g3_rolloff_hz
    base = c.k_u / s + c.c3 * s / (s / wr + 1.0) + c.g0 * bpf.sum(axis=1)
    if c.cdc_through_bpf:
        base = base + (c.k_u / s) * (bpf.sum(axis=1) - 1.0)
    ga = actuator_response(cfg.plant, w)
    a0 = cfg.plant.k_p + s * cfg.plant.c_p + ga * base
    cols = []
    for i in range(len(w)):
        cols.append(ga * bpf[:, i])
        cols.append(ga * bpf[:, i] * s)
    theta = _solve(a0, np.stack(cols, axis=1), w)
    g = theta.reshape(len(w), 2)
    return HdcGains(g[:, 0].copy(), g[:, 1].copy(), w, sampled_numerator(cfg, g, w))


def secondary_path(cfg: LoopConfig, actuator: ActuatorModel | None = None) -> Any:
    """``H_n = G21(j w_n) BPF_n(e^{j w_n T}) ZOH(j w_n)`` per harmonic, complex (n,).

    The path from a change of ``K_op,n + j w_n C_op,n`` to the actuator force at ``w_n`` per unit
    of ``Delta_n``, as the on-line identification models it (own branch only).
    """
    ctrl = DiscreteController(cfg.controller)
    w = np.asarray(cfg.controller.omegas)
    resp = ctrl.frequency_response(w)
    n = len(w)
    own = resp.branch[np.arange(n), np.arange(n), 0]
    g21 = actuator_response(cfg.plant, w) if actuator is None else np.asarray(actuator(w))
    return g21 * own * zoh_response(w, cfg.controller.dt)


def ku_routh_bound(plant: PlantConfig, c3: float) -> float:
    """Routh bound on the CDC gain, ``K_u < (c_p + c3) k_p m / m_r`` (actuator lag neglected).

    >>> from triplex.loop.config import PlantConfig
    >>> round(ku_routh_bound(PlantConfig(), 600.0) / 1e6, 3)
    2.927
    """
    return (plant.c_p + c3) * plant.k_p / plant.m_eff
