"""The closed isolation loop (paper sections 3-6): simulation, frequency response, poles.

One plant (:mod:`triplex.loop.plant`), one channel's controller (:mod:`triplex.loop.control`), the
sensor lanes with their 12-bit ADCs and the 12-bit DAC on the command. Per controller period ``T``:

1. each displacement sensor reads ``Delta(t_k)`` plus its own white noise (if on), then its ADC;
   the controller uses the mid value of the sensor lanes (a stand-in for the validated Delta of
   plane 1);
2. the controller (HDC gains fixed, solved, or from the on-line identifier) gives the command,
   through the DAC (``converters="12bit"``) or not (``"float"``);
3. the plant advances one period with the command held (ZOH) and the disturbance held over each
   plant substep (sampled at the substep midpoints).

Definitions used throughout (and in ``paper.json``):

* **isolation** at a harmonic: ``20 log10(|F_d,n| / |F_t,n|)`` with both amplitudes fitted by
  least squares over whole periods of ``omega_b`` (:func:`triplex.loop.metrics.fit_harmonics`) and
  ``F_t`` taken after the 300 Hz measurement filter (its gain at ``n omega_b`` divided out): an
  unfiltered ``F_t`` sampled at 2 kHz aliases the DAC staircase onto the harmonics;
* **manoeuvre**: a load factor ``n`` ramped over ``ramp_time``, ``F_d = n g m_r`` by default: the
  incremental inertial load of the raft-and-gearbox mass that the isolator carries. The whole
  aircraft then accelerates and ``F_t`` settles at ``F_d / m`` whatever the isolator does; only
  the deflection ``Delta`` returns to zero (through the CDC). ``mass=m_r + m_f`` models a rotor
  force accelerating the whole aircraft at ``n g`` instead (its ``F_t = n g m_f`` needs a larger
  DAC range than +/-1000 N).
* **open loop** ``G(jw)``: the loop broken at the command (DAC input), with the sign chosen so the
  closed loop is ``1 / (1 + G)``: ``G = G21 ZOH C(e^{jwT}) / (m_r/m s^2 + c_p s + k_p)``, hence
  ``1 + G = (m_r/m s^2 + N) / (m_r/m s^2 + c_p s + k_p)`` with ``N`` the numerator of eq. 2.
  (Fundamental component of the sampled-data loop; the closed-loop poles below are exact.)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import FloatArray, as_array, check_int, check_positive
from triplex.errors import ConfigError, DimensionError, ScenarioError
from triplex.loop.config import GRAVITY, LoopConfig
from triplex.loop.control import (
    ActuatorModel,
    DiscreteController,
    sampled_numerator,
    secondary_path,
    solve_hdc_gains,
)
from triplex.loop.metrics import fit_harmonics, isolation_db, whole_periods
from triplex.loop.plant import RELATIVE_STATES, TwoMassPlant, continuous_matrices, zoh_matrices
from triplex.midvalue import mid_value_select
from triplex.quantizer import Quantizer

__all__ = [
    "ClosedLoopPoles",
    "Disturbance",
    "Harmonic",
    "LoopResult",
    "Manoeuvre",
    "closed_loop_poles",
    "identification_config",
    "isolation_response",
    "measurement_filter_response",
    "open_loop_response",
    "paper_disturbance",
    "simulate_loop",
]

RECORDABLE = ("delta", "delta_measured", "f_t", "f_t_filtered", "u", "command", "gains")


@dataclass(frozen=True)
class Harmonic:
    """A sinusoidal excitation ``amplitude * sin(omega t + phase)`` (N, rad/s, rad)."""

    amplitude: float
    omega: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        if not math.isfinite(self.amplitude) or self.amplitude < 0:
            raise ScenarioError(f"amplitude: expected a finite number >= 0, got {self.amplitude}")
        check_positive(self.omega, "omega")
        if not math.isfinite(self.phase):
            raise ScenarioError(f"phase: expected a finite number, got {self.phase}")

    @property
    def phasor(self) -> complex:
        """Complex amplitude ``A`` with ``x = Re(A e^{j w t})``."""
        return complex(-1j * self.amplitude * np.exp(1j * self.phase))


@dataclass(frozen=True)
class Manoeuvre:
    """A manoeuvre load of ``g_level`` g ramped linearly over ``ramp_time`` from ``start``.

    ``F_d = g_level * 9.80665 * mass``; ``mass=None`` means the raft-and-gearbox mass ``m_r``.
    """

    g_level: float
    ramp_time: float = 1.0
    start: float = 0.0
    mass: float | None = None

    def __post_init__(self) -> None:
        if not math.isfinite(self.g_level):
            raise ScenarioError(f"g_level: expected a finite number, got {self.g_level}")
        check_positive(self.ramp_time, "ramp_time")
        if not math.isfinite(self.start) or self.start < 0:
            raise ScenarioError(f"start: expected a finite time >= 0, got {self.start}")
        if self.mass is not None:
            check_positive(self.mass, "mass")

    def force(self, t: FloatArray, m_r: float) -> FloatArray:
        """The load at times ``t`` (N)."""
        mass = m_r if self.mass is None else self.mass
        ramp = np.clip((t - self.start) / self.ramp_time, 0.0, 1.0)
        return np.asarray(self.g_level * GRAVITY * mass * ramp)


@dataclass(frozen=True)
class Disturbance:
    """``F_d(t) = level(t) * sum_i a_i sin(w_i t + p_i) + manoeuvre(t)``.

    ``levels`` is a piecewise-constant schedule ``((t_0, s_0), (t_1, s_1), ...)`` of the
    harmonic amplitude scale (1 before ``t_0``; figure 9's three vibration levels).
    """

    harmonics: tuple[Harmonic, ...] = ()
    manoeuvre: Manoeuvre | None = None
    levels: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        hs = tuple(self.harmonics)
        if not all(isinstance(h, Harmonic) for h in hs):
            raise ScenarioError("harmonics: expected a sequence of Harmonic")
        object.__setattr__(self, "harmonics", hs)
        if self.manoeuvre is not None and not isinstance(self.manoeuvre, Manoeuvre):
            raise ScenarioError("manoeuvre: expected a Manoeuvre or None")
        lv = tuple((float(a), float(b)) for a, b in self.levels)
        if any(not (math.isfinite(a) and math.isfinite(b)) for a, b in lv) or any(
            lv[i][0] >= lv[i + 1][0] for i in range(len(lv) - 1)
        ):
            raise ScenarioError(
                "levels: expected ((time, scale), ...) with finite values and increasing times"
            )
        object.__setattr__(self, "levels", lv)

    @classmethod
    def sine(cls, amplitude: float, omega: float) -> Disturbance:
        """A single harmonic, e.g. the paper's ``1000 sin(135.72 t)``."""
        return cls(harmonics=(Harmonic(amplitude, omega),))

    def level(self, t: FloatArray) -> FloatArray:
        """Harmonic amplitude scale at times ``t``."""
        out = np.ones_like(t)
        for t0, s in self.levels:
            out = np.where(t >= t0, s, out)
        return out

    def force(self, t: ArrayLike, m_r: float) -> FloatArray:
        """``F_d`` at times ``t`` (any shape), N."""
        tt = np.asarray(t, dtype=np.float64)
        f = np.zeros_like(tt)
        for h in self.harmonics:
            f = f + h.amplitude * np.sin(h.omega * tt + h.phase)
        f = f * self.level(tt)
        if self.manoeuvre is not None:
            f = f + self.manoeuvre.force(tt, m_r)
        return np.asarray(f)


def paper_disturbance(cfg: LoopConfig) -> Disturbance:
    """The documented two-harmonic excitation ``1000 sin(w_b t) + 500 sin(2 w_b t)`` (N)."""
    wb = cfg.controller.omega_b
    return Disturbance(harmonics=(Harmonic(1000.0, wb), Harmonic(500.0, 2.0 * wb)))


def measurement_filter_response(cfg: LoopConfig, omega: ArrayLike) -> Any:
    """Response of the second-order Butterworth filter on the measured ``F_t``."""
    w = as_array(omega, "omega")
    wf = 2.0 * math.pi * cfg.plant.measurement_filter_hz
    s = 1j * w
    return wf * wf / (s * s + math.sqrt(2.0) * wf * s + wf * wf)


@dataclass(frozen=True)
class LoopResult:
    """Traces and harmonic fits of a loop simulation.

    Traces have shape ``(B, T)`` (``gains``: ``(B, T, n, 2)``) and are ``None`` if not recorded;
    ``t`` (T,) are the sampling instants, ``f_d`` (T,) the disturbance there. The fit is over
    ``fit_window`` (s, whole periods of ``omega_b``); ``ft_harmonics`` (B, h) are the complex
    amplitudes of the filtered, filter-corrected ``F_t`` at the disturbance's harmonic
    frequencies ``fit_omegas`` (h,), ``fd_harmonics`` (h,) those of the excitation (scaled by
    its level at the end of the run); ``isolation_db`` (B, h) their ratio in dB.
    """

    t: FloatArray
    f_d: FloatArray
    delta: FloatArray | None
    delta_measured: FloatArray | None
    f_t: FloatArray | None
    f_t_filtered: FloatArray
    u: FloatArray | None
    command: FloatArray | None
    gains: FloatArray | None
    final_gains: FloatArray
    fit_window: tuple[float, float]
    fit_omegas: FloatArray
    ft_harmonics: Any
    fd_harmonics: Any
    isolation_db: FloatArray


GainsSpec = Literal["optimal", "identify", "passive"] | None | ArrayLike


def _quantize(x: FloatArray, lsb: float, lo: int, hi: int) -> FloatArray:
    """``Quantizer.quantize`` without the argument checks (the loop's inner step)."""
    scaled = x / lsb
    codes = np.sign(scaled) * np.floor(np.abs(scaled) + 0.5)
    return np.asarray(np.clip(codes, lo, hi) * lsb)


def _sensor_noise(
    seed: int | np.random.SeedSequence, batch: int, count: int, n_steps: int, std: float
) -> FloatArray:
    """Per-run independent streams (run i's noise does not depend on the batch size)."""
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    children = ss.spawn(batch)
    out = np.empty((n_steps, batch, count))
    for i, child in enumerate(children):  # setup only: one generator per run
        out[:, i, :] = np.random.default_rng(child).standard_normal((n_steps, count))
    return out * std


def simulate_loop(
    config: LoopConfig,
    duration: float,
    disturbance: Disturbance,
    *,
    gains: GainsSpec = "optimal",
    batch: int = 1,
    seed: int | np.random.SeedSequence = 0,
    converters: Literal["float", "12bit"] = "float",
    sensor_noise: bool = False,
    identification: Any = None,
    record: Sequence[str] = RECORDABLE,
    fit_window: tuple[float, float] | None = None,
) -> LoopResult:
    """Simulate ``batch`` runs of the closed loop for ``duration`` seconds.

    ``gains``: ``"optimal"`` (:func:`triplex.loop.control.solve_hdc_gains`), ``"identify"`` (the
    on-line identifier of :mod:`triplex.loop.identification` from zero gains; ``identification`` may
    give its :class:`~triplex.loop.identification.IdentificationConfig`), an array ``(n, 2)`` or
    ``(B, n, 2)`` of fixed ``[K_op, C_op]``, or ``None``/``"passive"``: no control (``U = 0``).
    ``converters="12bit"`` puts the ADCs and the DAC in the loop. ``sensor_noise`` adds each
    lane's white noise (``sensors.noise_std``) before its ADC, from per-run streams spawned from
    ``seed``. ``record`` lists the traces to keep (:data:`RECORDABLE`); ``fit_window`` defaults
    to the whole periods in the last half of the run (at most the last second).
    """
    if not isinstance(config, LoopConfig):
        raise ConfigError("config: expected a LoopConfig")
    if not isinstance(disturbance, Disturbance):
        raise ScenarioError("disturbance: expected a Disturbance")
    check_positive(duration, "duration")
    check_int(batch, "batch", 1)
    if converters not in ("float", "12bit"):
        raise ConfigError(f"converters: expected 'float' or '12bit', got {converters!r}")
    unknown = [r for r in record if r not in RECORDABLE]
    if unknown:
        raise ConfigError(f"record: unknown traces {unknown}; known: {', '.join(RECORDABLE)}")
    cc = config.controller
    dt = cc.dt
    n_steps = round(duration / dt)
    if n_steps < 2:
        raise ConfigError(f"duration: expected at least 2 controller periods, got {duration}")
    n_br = len(cc.harmonics)
    ctrl = DiscreteController(cc)
    plant = TwoMassPlant(config.plant, dt, config.plant_substeps)

    passive = gains is None or (isinstance(gains, str) and gains == "passive")
    identifier = None
    fixed = np.zeros((batch, n_br, 2))
    if isinstance(gains, str):
        if gains == "optimal":
            fixed = np.broadcast_to(solve_hdc_gains(config).gains, (batch, n_br, 2)).copy()
        elif gains == "identify":
            identifier = _make_identifier(config, identification, batch)
        elif gains != "passive":
            raise ConfigError(
                f"gains: expected 'optimal', 'identify', 'passive', None or an array, got {gains!r}"
            )
    elif gains is not None:
        g = as_array(gains, "gains", min_ndim=2, last=2)
        if g.ndim == 2:
            g = np.broadcast_to(g, (batch, *g.shape))
        if g.shape != (batch, n_br, 2):
            raise DimensionError(f"gains: expected shape ({n_br}, 2) or ({batch}, {n_br}, 2)")
        fixed = np.array(g)
    cur_gains = fixed

    t = np.arange(n_steps, dtype=np.float64) * dt
    m = config.plant_substeps
    t_sub = t[:, None] + (np.arange(m) + 0.5) * (dt / m)
    fd_sub = disturbance.force(t_sub, config.plant.m_r)
    forced = fd_sub @ plant.gamma_d.T  # (T, 7): the same disturbance in every run
    f_d = disturbance.force(t, config.plant.m_r)

    count = config.sensors.count
    noise = None
    if sensor_noise and config.sensors.noise_std > 0:
        noise = _sensor_noise(seed, batch, count, n_steps, config.sensors.noise_std)
    q12 = converters == "12bit"
    cv = config.converters
    adc = Quantizer(cv.adc_bits, cv.adc_full_scale)
    dac = Quantizer(cv.dac_bits, cv.dac_full_scale)
    adc_lsb, adc_lo, adc_hi = adc.lsb, -adc.mid_word, adc.max_word - adc.mid_word
    dac_lsb, dac_lo, dac_hi = dac.lsb, -dac.mid_word, dac.max_word - dac.mid_word

    rec = set(record)
    traces: dict[str, FloatArray] = {
        name: np.empty((batch, n_steps)) for name in rec if name != "gains"
    }
    traces["f_t_filtered"] = np.empty((batch, n_steps))
    gain_trace = np.empty((batch, n_steps, n_br, 2)) if "gains" in rec else None

    xp = plant.initial_state(batch)
    xc = ctrl.initial_state(batch)
    cmat = plant.c
    phi_t = plant.phi.T
    gam_c = plant.gamma_c
    zeros = np.zeros(batch)
    for k in range(n_steps):
        y = xp @ cmat.T  # delta, delta_dot, f_t, f_t_filtered, u, x_r, x_f
        delta = y[:, 0]
        if noise is not None:
            lanes = delta[:, None] + noise[k]
        else:
            lanes = np.repeat(delta[:, None], count, axis=1)
        if q12:
            lanes = _quantize(lanes, adc_lsb, adc_lo, adc_hi)
        if count == 3:
            dm = mid_value_select(lanes)
        else:
            dm = lanes.mean(axis=1)
        if identifier is not None:
            cur_gains = identifier.gains()
        if passive:
            command = zeros
        else:
            xc, command = ctrl.step(xc, dm, cur_gains)
            if q12:
                command = _quantize(command, dac_lsb, dac_lo, dac_hi)
        if identifier is not None:
            identifier.update(y[:, 3], dm)
        for name, arr in traces.items():
            if name == "delta":
                arr[:, k] = delta
            elif name == "delta_measured":
                arr[:, k] = dm
            elif name == "f_t":
                arr[:, k] = y[:, 2]
            elif name == "f_t_filtered":
                arr[:, k] = y[:, 3]
            elif name == "u":
                arr[:, k] = y[:, 4]
            else:
                arr[:, k] = command
        if gain_trace is not None:
            gain_trace[:, k] = cur_gains
        xp = xp @ phi_t + command[:, None] * gam_c + forced[k]

    return _finish(config, disturbance, t, f_d, traces, gain_trace, cur_gains, duration, fit_window)


def _finish(
    config: LoopConfig,
    disturbance: Disturbance,
    t: FloatArray,
    f_d: FloatArray,
    traces: dict[str, FloatArray],
    gain_trace: FloatArray | None,
    final_gains: FloatArray,
    duration: float,
    fit_window: tuple[float, float] | None,
) -> LoopResult:
    wb = config.controller.omega_b
    if fit_window is None:
        t0 = max(duration / 2.0, duration - 1.0)
        fit_window = whole_periods(t0, duration, wb)
    else:
        fit_window = (float(fit_window[0]), float(fit_window[1]))
    omegas = np.array([h.omega for h in disturbance.harmonics], dtype=np.float64)
    if omegas.size:
        raw = fit_harmonics(
            traces["f_t_filtered"], t, omegas, t_start=fit_window[0], t_stop=fit_window[1]
        )
        ft_h = raw / measurement_filter_response(config, omegas)
        scale = float(disturbance.level(np.array([fit_window[1]]))[0])
        fd_h = np.array([h.phasor for h in disturbance.harmonics]) * scale
        iso = isolation_db(fd_h, ft_h)
    else:
        ft_h = np.zeros((final_gains.shape[0], 0), dtype=np.complex128)
        fd_h = np.zeros(0, dtype=np.complex128)
        iso = np.zeros((final_gains.shape[0], 0))
    return LoopResult(
        t=t,
        f_d=f_d,
        delta=traces.get("delta"),
        delta_measured=traces.get("delta_measured"),
        f_t=traces.get("f_t"),
        f_t_filtered=traces["f_t_filtered"],
        u=traces.get("u"),
        command=traces.get("command"),
        gains=gain_trace,
        final_gains=np.array(final_gains),
        fit_window=fit_window,
        fit_omegas=omegas,
        ft_harmonics=ft_h,
        fd_harmonics=fd_h,
        isolation_db=iso,
    )


class _Identifier:
    """Adapter from :class:`~triplex.loop.identification.OnlineIdentifier` to the loop's gains."""

    def __init__(self, ident: Any, batch: int) -> None:
        self._ident = ident
        ident.reset(batch)
        self._g = np.stack([ident.k_op, ident.c_op], axis=-1)
        self.last: Any = None

    def gains(self) -> FloatArray:
        return self._g

    def update(self, ft: FloatArray, delta: FloatArray) -> None:
        res = self._ident.update(ft, delta)
        self.last = res
        if res.updated:
            self._g = np.stack([res.k_op, res.c_op], axis=-1)


def identification_config(
    config: LoopConfig, actuator: ActuatorModel | None = None, **overrides: Any
) -> Any:
    """The identifier's settings for this loop: secondary path incl. the ``F_t`` filter.

    A branch adapts only while its harmonic of ``Delta`` exceeds ``min_excitation`` = 20 um
    (the paper's 1000 N at ``omega_b`` gives about 1.8 mm; the demodulated noise of 5 um sensors
    is about 0.6 um): a branch whose harmonic is absent from the disturbance would otherwise
    adapt on noise alone, dividing by a phasor near zero, and diverge (tested with the single
    1000 N sine, which has no ``2 omega_b`` component). ``actuator`` replaces ``G21`` in the
    secondary-path model (see :func:`triplex.loop.control.numerator_parts`).
    """
    from triplex.loop.identification import IdentificationConfig

    w = np.asarray(config.controller.omegas)
    h = secondary_path(config, actuator) * measurement_filter_response(config, w)
    kw: dict[str, Any] = {
        "secondary_path": tuple(complex(v) for v in h),
        "omegas": tuple(float(v) for v in w),
        "dt": config.controller.dt,
        "min_excitation": 2e-5,
    }
    kw.update(overrides)
    return IdentificationConfig(**kw)


def _make_identifier(config: LoopConfig, ident_cfg: Any, batch: int) -> _Identifier:
    from triplex.loop.identification import OnlineIdentifier

    cfg = identification_config(config) if ident_cfg is None else ident_cfg
    return _Identifier(OnlineIdentifier(cfg), batch)


# ------------------------------------------------------------------------------------------
# Frequency domain
# ------------------------------------------------------------------------------------------


def open_loop_response(config: LoopConfig, gains: ArrayLike, omega: ArrayLike) -> Any:
    """Loop gain ``G(jw)`` broken at the command (closed loop ``1/(1+G)``), complex (W,)."""
    w = as_array(omega, "omega", ndim=1)
    n = sampled_numerator(config, gains, w)
    p = config.plant
    s = 1j * w
    den = p.m_eff * s * s + p.c_p * s + p.k_p
    return (n - (p.k_p + p.c_p * s)) / den


def isolation_response(config: LoopConfig, gains: ArrayLike | None, omega: ArrayLike) -> FloatArray:
    """Isolation ``-20 log10 |F_t/F_d|`` of the sampled-data loop at ``omega`` (eq. 2), dB.

    ``F_t / F_d = (1/m) N / (m_r/m s^2 + N)``; ``gains=None`` is the passive isolator.
    """
    w = as_array(omega, "omega", ndim=1)
    p = config.plant
    s = 1j * w
    if gains is None:
        n = p.k_p + p.c_p * s
    else:
        n = sampled_numerator(config, gains, w)
    tr = np.abs((n / p.m) / (p.m_eff * s * s + n))
    with np.errstate(divide="ignore"):
        return np.asarray(-20.0 * np.log10(tr))


@dataclass(frozen=True)
class ClosedLoopPoles:
    """Poles of the sampled-data loop: ``z`` (discrete), ``s = ln(z)/T``, ``stable``."""

    z: Any
    s: Any
    stable: bool
    spectral_radius: float


def closed_loop_matrix(config: LoopConfig, gains: ArrayLike) -> FloatArray:
    """State matrix of the discrete closed loop: relative plant states plus controller states.

    The plant part ``[Delta, Delta', U]`` is discretised exactly over one period with the
    command held; the rigid-body motion and the measurement filter are left out (they are
    outside the loop).
    """
    g = as_array(gains, "gains", ndim=2, last=2)
    ctrl = DiscreteController(config.controller)
    if g.shape[0] != ctrl.n_branches:
        raise DimensionError(f"gains: expected shape ({ctrl.n_branches}, 2), got {g.shape}")
    a, b, _ = continuous_matrices(config.plant)
    r = list(RELATIVE_STATES)
    ar = a[np.ix_(r, r)]
    br = b[r, 0:1]
    n = len(r)
    phi, gam_m = zoh_matrices(ar, br, config.controller.dt)
    gam = gam_m[:, 0]
    ck = ctrl.cb + np.einsum("nk,nks->s", g, ctrl.cy)
    dk = ctrl.db + float(np.einsum("nk,nk->", g, ctrl.dy))
    nc = ctrl.n_states
    acl = np.zeros((n + nc, n + nc))
    acl[:n, :n] = phi
    acl[:n, 0] += gam * dk
    acl[:n, n:] = np.outer(gam, ck)
    acl[n:, 0] = ctrl.b
    acl[n:, n:] = ctrl.a
    return acl


def closed_loop_poles(config: LoopConfig, gains: ArrayLike) -> ClosedLoopPoles:
    """Eigenvalues of :func:`closed_loop_matrix`; stable if all ``|z| < 1``."""
    z = np.linalg.eigvals(closed_loop_matrix(config, gains))
    z = z[np.argsort(-np.abs(z))]
    rho = float(np.max(np.abs(z)))
    return ClosedLoopPoles(
        z=z,
        s=np.log(z.astype(np.complex128)) / config.controller.dt,
        stable=rho < 1.0,
        spectral_radius=rho,
    )
