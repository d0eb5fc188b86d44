"""The triplex system: three segregated channels around one plant (the paper's figure 14).

Per controller sample ``t_k`` (2 kHz), for a whole batch of runs at once:

1. **Sensor lanes** (plane 1). Channel ``c``'s displacement sensor reads ``Delta(t_k)`` plus its
   own white noise (per-run stream), the sensor faults of :mod:`faults` act on that reading, and
   the channel's 12-bit ADC turns it into a word. The three words are exchanged; every channel
   runs the same :class:`~triplex.sensor_monitor.SensorMonitor` on the same three words and takes
   its ``selected`` value (the mid value of the three, or the mean of the two left after an
   isolation). Because the three copies see identical words and are deterministic, triplex
   evaluates the monitor once per run and gives its result to all three channels; when channels
   run in separate processes (or receive different words, as in Byzantine injection) each will
   run its own copy: the monitor is already batched, so that is one more batch axis.
2. **Processors** (plane 2). Each channel's processor runs its own
   :class:`~triplex.identification.OnlineIdentifier` (its own state, batch ``3B``) on the
   measured transmitted force and the selected ``Delta``, starting from the model-based HDC gains
   (:func:`~triplex.control.solve_hdc_gains` for the servovalve's response,
   :func:`servo_response`). It sends ``K_op, C_op`` of every harmonic as
   12-bit words (:class:`GainCodec`); the controller faults act on those words. A
   :class:`~triplex.voting.MajorityVoter` per gain word selects one value that goes identically
   to all three channels.
3. **Controllers**. Each channel's controller (HDC with the voted gains, CDC, G3, its own BPF
   states; batch ``3B``) gives the channel's command, which its 12-bit DAC turns into a word.
4. **Servo lanes** (plane 3). The three command words drive the three lanes of the
   :class:`~triplex.servovalve.TriplexServovalve` (each lane takes the mid value of the three),
   with the actuator faults acting on the lanes; the lane monitor shuts a bad lane down.
5. **Plant**. The servovalve's force ``U`` and the disturbance ``F_d`` drive the two-mass plant
   of eq. 1-2, integrated exactly on the servovalve's substeps (``U`` and ``F_d`` held over each
   substep).

Only 12-bit words cross between channels (sensor words, gain words, command words); every other
array is one channel's own state.

Gain words. A 12-bit word over the full range of a gain would limit the notch: a step of
``1/4096`` of the range leaves a residual transmitted force of order ``LSB * |Delta|``. The words
therefore carry the gain relative to the model-based design value, ``g = g_ref (1 + x span)``
with ``x`` in ``[-1, 1)`` coded in offset binary (``span = 0.5`` by default: +/-50 % of the design
gain, one LSB is 0.024 % of it). The identifier cannot be voted outside that window: the words
saturate, which also bounds what a runaway processor can command.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from faults.inject import FaultInjector
from faults.model import Fault, FaultError

from ._arrays import FloatArray, IntArray, check_int, check_positive, row_matmul
from .config import LoopConfig, reference_config
from .control import DiscreteController, solve_hdc_gains
from .errors import ConfigError, ScenarioError
from .identification import IdentificationConfig, OnlineIdentifier
from .loop import Disturbance, Harmonic, Manoeuvre, identification_config
from .loop import measurement_filter_response as _filter_response
from .parity import isolate
from .plant import N_STATES, continuous_matrices
from .quantizer import Quantizer
from .sensor_monitor import SensorMonitor, SensorMonitorConfig, SensorStatus
from .servovalve import ServoStatus, ServovalveConfig, TriplexServovalve
from .voting import MajorityVoter, VoterStatus

__all__ = [
    "PLANES",
    "GainCodec",
    "SimulationResult",
    "SystemConfig",
    "fault_labels",
    "reference_system",
    "servo_response",
    "simulate",
]

PLANES = ("sensor", "controller", "actuator")

OMEGA_B = 135.72


@dataclass(frozen=True)
class SystemConfig:
    """The triplex system: the loop, the three planes' monitors and the gain words.

    ``loop`` is the closed-loop reference configuration (:func:`triplex.config.reference_config`);
    ``monitor`` plane 1's sensor monitor; ``servo`` plane 3's triplex servovalve (its ``dt`` must
    be the controller period; the plant is integrated on its ``substeps``, so
    ``loop.plant_substeps`` must equal them: 4 in the reference system, 8 kHz);
    ``voter_threshold`` (LSB) and ``voter_persistence`` (frames) plane 2's voting node on the gain
    words; ``gain_bits`` and ``gain_span`` the gain words (see the module docstring);
    ``identify`` runs the on-line identification in each processor (else the processors send the
    design gains) from ``identify_after`` seconds on (the start-up transient from rest would
    otherwise leak into the demodulated phasors and send the first updates the wrong way);
    a processor also freezes its adaptation for ``identify_hold`` seconds after any plane flags
    anything (a fault transient in the demodulation window would send the gains the wrong way:
    ``tests/test_system.py`` shows the hold lowering the residual after a hardover);
    ``identification`` overrides its settings; ``failsafe_after`` (s) how long plane 1 may fail
    to vouch for ``Delta`` (pair alarms that single out no sensor) before the system goes
    fail-passive.
    """

    loop: LoopConfig = field(default_factory=lambda: reference_config().replace(plant_substeps=4))
    monitor: SensorMonitorConfig = field(default_factory=SensorMonitorConfig)
    servo: ServovalveConfig = field(default_factory=ServovalveConfig)
    voter_threshold: float = 24.0
    voter_persistence: int = 4
    gain_bits: int = 12
    gain_span: float = 0.5
    identify: bool = True
    identify_after: float = 0.3
    identify_hold: float = 0.25
    failsafe_after: float = 0.02
    identification: IdentificationConfig | None = None

    def __post_init__(self) -> None:
        for name, kind in (
            ("loop", LoopConfig),
            ("monitor", SensorMonitorConfig),
            ("servo", ServovalveConfig),
        ):
            if not isinstance(getattr(self, name), kind):
                raise ConfigError(f"{name}: expected a {kind.__name__}")
        dt = self.loop.controller.dt
        if self.loop.plant_substeps != self.servo.substeps:
            raise ConfigError(
                f"loop.plant_substeps: expected {self.servo.substeps} (servo.substeps): the "
                "system integrates the plant on the servovalve's substeps, got "
                f"{self.loop.plant_substeps}"
            )
        if not math.isclose(self.servo.dt, dt, rel_tol=1e-9):
            raise ConfigError(
                f"servo.dt: expected the controller period {dt} s, got {self.servo.dt}"
            )
        if not math.isclose(self.monitor.dt, dt, rel_tol=1e-9):
            raise ConfigError(
                f"monitor.dt: expected the controller period {dt} s, got {self.monitor.dt}"
            )
        if self.loop.sensors.count != 3:
            raise ConfigError(
                "loop.sensors.count: the triplex system has 3 sensors, got "
                f"{self.loop.sensors.count}"
            )
        check_positive(self.voter_threshold, "voter_threshold")
        check_int(self.voter_persistence, "voter_persistence", 1)
        check_int(self.gain_bits, "gain_bits", 2, 16)
        span = check_positive(self.gain_span, "gain_span")
        if span > 10.0:
            raise ConfigError(
                f"gain_span: expected a fraction of the design gain <= 10, got {span}"
            )
        check_positive(self.failsafe_after, "failsafe_after")
        if not (math.isfinite(self.identify_hold) and self.identify_hold >= 0.0):
            raise ConfigError(
                f"identify_hold: expected a time >= 0 (s), got {self.identify_hold!r}"
            )
        if not (math.isfinite(self.identify_after) and self.identify_after >= 0.0):
            raise ConfigError(
                f"identify_after: expected a time >= 0 (s), got {self.identify_after!r}"
            )
        if self.identification is not None and not isinstance(
            self.identification, IdentificationConfig
        ):
            raise ConfigError("identification: expected an IdentificationConfig or None")


def reference_system() -> SystemConfig:
    """The reference triplex system: the paper's loop with the three planes' default monitors.

    >>> s = reference_system()
    >>> s.loop.controller.rate_hz, s.voter_threshold, s.servo.confirmation_time
    (2000.0, 24.0, 0.01)
    >>> import dataclasses
    >>> dataclasses.replace(s, voter_persistence=8).voter_persistence
    8
    """
    return SystemConfig()


@dataclass(frozen=True)
class GainCodec:
    """The 12-bit words a processor sends for its HDC gains, relative to the design gains.

    ``reference`` (n, 2) are the design ``[K_op, C_op]`` per harmonic; a word codes
    ``x = (g / g_ref - 1) / span`` over ``[-1, 1)`` in offset binary.

    >>> c = GainCodec(np.array([[-1.0e5, -800.0]]), span=0.5, bits=12)
    >>> w = c.encode(np.array([[[-1.0e5, -800.0]]]))
    >>> w.tolist(), c.decode(w).tolist()
    ([[[2048, 2048]]], [[[-100000.0, -800.0]]])
    """

    reference: FloatArray
    span: float = 0.5
    bits: int = 12

    @property
    def quantizer(self) -> Quantizer:
        """The offset-binary quantizer of the normalised gain."""
        return Quantizer(bits=self.bits, full_scale=1.0)

    @property
    def scale(self) -> FloatArray:
        """Gain per unit of ``x``: ``span * |g_ref|`` (1 where the design gain is 0)."""
        mag = np.abs(self.reference)
        return np.asarray(self.span * np.where(mag > 0, mag, 1.0), dtype=np.float64)

    def encode(self, gains: FloatArray) -> IntArray:
        """Gains ``(..., n, 2)`` to words of the same shape (saturating)."""
        return self.quantizer.encode((gains - self.reference) / self.scale)

    def decode(self, words: Any) -> FloatArray:
        """Words (integers, or the voter's float output in word units) back to gains."""
        q = self.quantizer
        w = np.asarray(words, dtype=np.float64)
        return np.asarray(self.reference + self.scale * (w - q.mid_word) * q.lsb)


@dataclass(frozen=True)
class SimulationResult:
    """What :func:`simulate` returns.

    ``metrics`` maps each metric name to an array over runs ``(B,)`` (see :func:`simulate`);
    ``traces`` holds time traces ``(B, T)`` when asked for (``t`` is ``(T,)``), else is empty;
    ``seeds`` and ``faults`` are what was simulated, ``labels`` the faults' metric names.
    """

    metrics: dict[str, FloatArray]
    seeds: tuple[int, ...]
    faults: tuple[Fault, ...]
    labels: tuple[str, ...]
    duration: float
    traces: dict[str, FloatArray] = field(default_factory=dict)

    def run(self, i: int) -> dict[str, float]:
        """The metrics of run ``i`` as plain floats."""
        return {k: float(v[i]) for k, v in self.metrics.items()}


class _Streams:
    """Per-run standard normal streams, drawn in time blocks (one generator per run)."""

    def __init__(self, seeds: Sequence[int], width: int, block: int = 512) -> None:
        self._gens = [
            np.random.default_rng(np.random.SeedSequence(int(s)).spawn(2)[0]) for s in seeds
        ]
        self._fault_gens = [
            np.random.default_rng(np.random.SeedSequence(int(s)).spawn(2)[1]) for s in seeds
        ]
        self.width = width
        self.block = block
        self._k0 = 0
        self._buf = np.zeros((0, len(seeds), width))
        self._fbuf = np.zeros((0, len(seeds), width))

    def draw(self, k: int) -> tuple[FloatArray, FloatArray]:
        """Sensor-noise and fault-noise draws ``(B, width)`` for step ``k`` (k increasing)."""
        i = k - self._k0
        if i >= self._buf.shape[0]:
            self._k0 = k
            i = 0
            n = self.block
            # One call per run and block: setup cost, not a loop over runs per time step.
            self._buf = np.stack([g.standard_normal((n, self.width)) for g in self._gens], 1)
            self._fbuf = np.stack([g.standard_normal((n, self.width)) for g in self._fault_gens], 1)
        return self._buf[i], self._fbuf[i]


def _check_seeds(seeds: Any) -> tuple[int, ...]:
    """Seeds: a non-empty sequence of integers >= 0 (one run each)."""
    if isinstance(seeds, str | bytes) or not isinstance(seeds, Sequence | range | np.ndarray):
        raise ConfigError(
            f"seeds: expected a sequence of integers >= 0 (one run each), got {seeds!r}"
        )
    out = []
    for i, s in enumerate(seeds):
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or int(s) < 0:
            raise ConfigError(f"seeds[{i}]: expected an integer >= 0, got {s!r}")
        out.append(int(s))
    if not out:
        raise ConfigError("seeds: expected at least one seed")
    return tuple(out)


def _check_faults(faults: Any, system: SystemConfig) -> tuple[Fault, ...]:
    """Faults: a sequence of :class:`faults.Fault` that fit this system's words."""
    if isinstance(faults, Fault) or not isinstance(faults, Sequence):
        raise FaultError(f"faults: expected a list of Fault, got {type(faults).__name__}")
    top = 2**system.gain_bits - 1
    for i, f in enumerate(faults):
        if not isinstance(f, Fault):
            raise FaultError(f"faults[{i}]: expected a Fault, got {type(f).__name__}")
        if (
            f.plane == "controller"
            and f.kind == "bitflip"
            and np.any(f.params["bit"] >= system.gain_bits)
        ):
            raise FaultError(
                f"faults[{i}] ({f.label}): bit expected 0..{system.gain_bits - 1} for "
                f"{system.gain_bits}-bit gain words"
            )
        if (
            f.plane == "controller"
            and f.kind == "offset"
            and np.any(np.abs(f.params["size"]) > top)
        ):
            raise FaultError(
                f"faults[{i}] ({f.label}): size expected within +/-{top} LSB for "
                f"{system.gain_bits}-bit gain words"
            )
    return tuple(faults)


def fault_labels(faults: Sequence[Any]) -> list[str]:
    """Metric names of the faults: ``plane.channel.kind``, then ``#2``, ``#3`` for repeats."""
    seen: dict[str, int] = {}
    out = []
    for f in faults:
        n = seen.get(f.label, 0) + 1
        seen[f.label] = n
        out.append(f.label if n == 1 else f"{f.label}#{n}")
    return out


def _disturbance(disturbance: Any) -> Disturbance:
    if disturbance is None:
        return Disturbance.sine(1000.0, OMEGA_B)
    if isinstance(disturbance, Disturbance):
        return disturbance
    if isinstance(disturbance, Harmonic | Manoeuvre):
        disturbance = [disturbance]
    if isinstance(disturbance, str | bytes | Mapping) or not isinstance(disturbance, Sequence):
        raise ScenarioError(
            "disturbance: expected a list of Harmonic and at most one Manoeuvre (or None for "
            f"the paper's 1000 sin(135.72 t) N), got {type(disturbance).__name__}"
        )
    harmonics: list[Harmonic] = []
    manoeuvre: Manoeuvre | None = None
    for i, d in enumerate(disturbance):
        if isinstance(d, Harmonic):
            harmonics.append(d)
        elif isinstance(d, Manoeuvre):
            if manoeuvre is not None:
                raise ScenarioError(f"disturbance[{i}]: at most one Manoeuvre")
            manoeuvre = d
        else:
            raise ScenarioError(
                f"disturbance[{i}]: expected Harmonic or Manoeuvre, got {type(d).__name__}"
            )
    return Disturbance(harmonics=tuple(harmonics), manoeuvre=manoeuvre)


def servo_response(servo: ServovalveConfig) -> Callable[[FloatArray], Any]:
    """Command-to-force response of the triplex servovalve as the system integrates it.

    ``1 / ((tau s + 1)(tau_f s + 1))``: the servovalve's dominant and spool poles, the same
    with 3, 2 or 1 lanes thanks to the gain rescale. (The plant sees ``U`` held per substep at
    its mean over the substep: no net delay, unlike a zero-order hold of samples, so no hold
    factor.) The processors design their HDC
    gains and model their identification's secondary path with it, so the design gains already
    null the numerator of eq. 2 for this actuator and the identification only refines them.
    """
    tau, tau_f = servo.tau, servo.tau_fast

    def response(omega: FloatArray) -> Any:
        s = 1j * np.asarray(omega, dtype=np.float64)
        return 1.0 / ((tau * s + 1.0) * (tau_f * s + 1.0))

    return response


def _plant_substep(cfg: LoopConfig, h: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Exact ZOH matrices of the plant over one substep ``h`` with ``U`` an external input.

    The plant's own actuator state (index 4) is frozen (zero row): the system writes the
    servovalve's force there before each substep, so the other states integrate with ``U``
    held exactly.
    """
    a, b, c = continuous_matrices(cfg.plant)
    a = a.copy()
    a[4, :] = 0.0
    bd = b[:, 1:2]
    n = N_STATES
    big = np.zeros((n + 1, n + 1))
    big[:n, :n] = a * h
    big[:n, n:] = bd * h
    e = scipy.linalg.expm(big)
    return np.asarray(e[:n, :n]), np.asarray(e[:n, n]), c


def _windowed_fit(
    y: FloatArray, t: FloatArray, omega: float, t0: FloatArray, t1: FloatArray
) -> FloatArray:
    """Least-squares amplitude of ``omega`` in ``y`` (B, T) over per-run windows ``[t0, t1)``.

    Fits an offset, a cosine and a sine; NaN where the window holds fewer than two periods.
    """
    mask = (t[None, :] >= t0[:, None]) & (t[None, :] < t1[:, None])
    basis = np.stack([np.ones_like(t), np.cos(omega * t), np.sin(omega * t)], axis=0)  # (3, T)
    gram = np.einsum("it,jt,bt->bij", basis, basis, mask.astype(np.float64))
    rhs = np.einsum("it,bt->bi", basis, np.where(mask, y, 0.0))
    enough = (t1 - t0) >= 2.0 * (2.0 * math.pi / omega)
    gram = np.where(enough[:, None, None], gram, np.eye(3))
    coef = np.linalg.solve(gram, rhs[..., None])[..., 0]
    amp = np.hypot(coef[:, 1], coef[:, 2])
    return np.asarray(np.where(enough, amp, np.nan))


def _whole_periods(t0: FloatArray, t1: FloatArray, omega: float) -> FloatArray:
    period = 2.0 * math.pi / omega
    n = np.floor((t1 - t0) / period)
    return np.asarray(t0 + n * period)


def simulate(
    system: SystemConfig,
    faults: Sequence[Fault] = (),
    duration: float = 3.0,
    seeds: Sequence[int] = (0,),
    disturbance: Any = None,
    traces: bool = False,
) -> SimulationResult:
    """Run a batch of the triplex system, one run per seed, and measure what faults did.

    ``faults`` is a list of :class:`faults.Fault` (times and sizes may be arrays over runs);
    ``disturbance`` a list of :class:`~triplex.loop.Harmonic` and at most one
    :class:`~triplex.loop.Manoeuvre` (default: the paper's ``1000 sin(135.72 t)`` N).

    Metrics (arrays over runs), per plane ``p`` and channel ``c`` (1-3):

    - ``p.c.detected_at`` (s, NaN if never): first sample at which the plane's monitor flagged
      channel ``c`` (sensor: exactly the two pairs containing it alarmed; controller: a
      miscompare of one of its gain words, ``L_c``; actuator: the lane monitor's miscompare);
    - ``p.c.isolated`` (0/1) and ``p.c.isolated_at`` (s, NaN): latched isolation / shutdown;
    - ``p.c.false_alarms``: times the plane flagged channel ``c`` while no fault of that plane
      and channel had begun;
    - ``p.status`` (final status code of the plane: :class:`~triplex.sensor_monitor.SensorStatus`,
      :class:`~triplex.voting.VoterStatus` (the worst over the gain words),
      :class:`~triplex.servovalve.ServoStatus`) and ``p.failed_at`` (s, NaN): when the plane
      declared it could no longer vouch for its output;
    - ``isolation_db``: ``20 log10(|F_d| / |F_t|)`` at ``omega_b`` over the whole periods in the
      last 0.5 s (``F_t`` after the 300 Hz measurement filter, whose gain is divided out);
    - for each fault ``f`` (named ``plane.channel.kind``, then ``#2``, ``#3`` for repeats of the
      same name): ``f.isolation_db_before`` over whole periods in the 0.25 s before its onset
      (NaN for an onset before 0.3 s), ``f.isolation_db_after`` from 0.3 s after its onset
      to the next fault's onset (or the end); ``f.peak_force_n``, the peak ``|F_t|`` (raw) in
      the 0.3 s after onset; ``f.detection_delay`` (s): ``p.c.detected_at - at`` (NaN if never
      detected or detected before ``at``); isolation figures are NaN for a fault that never
      happens in a run, and all of them are NaN if the disturbance has no ``omega_b`` part;
    - ``system.failsafe_at`` (s, NaN): when the system went fail-passive (every channel commands
      zero force) because plane 1 could no longer vouch for ``Delta``: a second sensor fault it
      detected but could not locate, or pair alarms that single out no sensor for
      ``failsafe_after`` (two sensors failing at once);
    - ``peak_force_n``: peak ``|F_t|`` after the first fault's onset (NaN without faults);
      ``peak_displacement_m``: peak ``|Delta|`` over the run.

    A batch of runs gives, run for run, exactly the numbers of the same seeds run alone.
    """
    if not isinstance(system, SystemConfig):
        raise ConfigError("system: expected a SystemConfig (see triplex.reference_system())")
    duration = check_positive(duration, "duration")
    seeds_t = _check_seeds(seeds)
    fault_list = _check_faults(faults, system)
    batch = len(seeds_t)
    injector = FaultInjector(fault_list, batch)
    dist = _disturbance(disturbance)

    cfg = system.loop
    cc = cfg.controller
    dt = cc.dt
    n_steps = round(duration / dt)
    if n_steps < 2:
        raise ConfigError(f"duration: expected at least 2 controller periods, got {duration}")
    m = system.servo.substeps
    h = dt / m
    phi_h, gam_d, cmat = _plant_substep(cfg, h)

    n_br = len(cc.harmonics)
    actuator = servo_response(system.servo)
    design = solve_hdc_gains(cfg, actuator)
    codec = GainCodec(design.gains, span=system.gain_span, bits=system.gain_bits)
    cv = cfg.converters
    adc = Quantizer(cv.adc_bits, cv.adc_full_scale)
    dac = Quantizer(cv.dac_bits, cv.dac_full_scale)
    noise_std = cfg.sensors.noise_std

    monitor = SensorMonitor(system.monitor)
    voter = MajorityVoter(system.voter_threshold, system.voter_persistence, bits=system.gain_bits)
    ctrl = DiscreteController(cc)
    servo = TriplexServovalve(system.servo)
    ident: OnlineIdentifier | None = None
    if system.identify:
        icfg = system.identification or identification_config(cfg, actuator)
        ident = OnlineIdentifier(icfg)
        ident.reset(
            3 * batch,
            k_op=np.tile(design.k_op, (3 * batch, 1)),
            c_op=np.tile(design.c_op, (3 * batch, 1)),
        )
    streams = _Streams(seeds_t, 3)

    x = np.zeros((batch, N_STATES))
    xc = ctrl.initial_state(3 * batch)
    sv = servo.initial_state(batch)
    own = np.broadcast_to(design.gains, (batch, 3, n_br, 2)).copy()  # each processor's gains
    voted = np.broadcast_to(design.gains, (batch, n_br, 2)).copy()

    t = np.arange(n_steps, dtype=np.float64) * dt
    t_sub = t[:, None] + (np.arange(m) + 0.5) * h
    fd_sub = dist.force(t_sub, cfg.plant.m_r)  # (T, m), the same in every run

    # Per-step records for the metrics.
    first_flag = {p: np.full((batch, 3), -1, dtype=np.int64) for p in PLANES}
    iso_at = {p: np.full((batch, 3), -1, dtype=np.int64) for p in PLANES}
    false_alarms = {p: np.zeros((batch, 3), dtype=np.int64) for p in PLANES}
    prev_flag = {p: np.zeros((batch, 3), dtype=np.bool_) for p in PLANES}
    failed_at = {p: np.full(batch, -1, dtype=np.int64) for p in PLANES}
    onset = {p: np.full((batch, 3), np.inf) for p in PLANES}
    for f in injector.faults:
        onset[f.plane][:, f.channel] = np.minimum(onset[f.plane][:, f.channel], f.at)
    ft_raw = np.empty((batch, n_steps))
    ft_filt = np.empty((batch, n_steps))
    delta_tr = np.empty((batch, n_steps))
    keep = traces
    u_tr = np.empty((batch, n_steps)) if keep else None
    cmd_tr = np.empty((batch, n_steps, 3)) if keep else None
    sensor_status = np.zeros(batch, dtype=np.int64)
    voter_status = np.zeros(batch, dtype=np.int64)
    servo_status = np.zeros(batch, dtype=np.int64)
    words_per = n_br * 2
    hold_until = np.zeros(batch)  # identification frozen until then (after any flag)
    failsafe_at = np.full(batch, -1, dtype=np.int64)
    invalid_for = np.zeros(batch, dtype=np.int64)
    failsafe_steps = max(1, round(system.failsafe_after / dt))

    def record_flags(plane: str, k: int, flag: np.ndarray, isolated_idx: np.ndarray) -> None:
        new = flag & (first_flag[plane] < 0)
        first_flag[plane] = np.where(new, k, first_flag[plane])
        rising = flag & ~prev_flag[plane]
        false_alarms[plane] += rising & (t[k] < onset[plane])
        prev_flag[plane] = flag
        iso_at[plane] = np.where((iso_at[plane] < 0) & (isolated_idx >= 0), k, iso_at[plane])

    for k in range(n_steps):
        tk = t[k]
        y = row_matmul(x, cmat)  # delta, delta', f_t, f_t filtered, u, x_r, x_f
        delta = y[:, 0]
        ft_raw[:, k] = y[:, 2]
        ft_filt[:, k] = y[:, 3]
        delta_tr[:, k] = delta
        noise, fnoise = streams.draw(k)

        # 1. Sensor lanes -> 12-bit words -> the monitor (plane 1).
        lanes = delta[:, None] + noise_std * noise
        lanes = injector.sensor(tk, lanes, fnoise)
        readings = adc.quantize(lanes)
        mon = monitor.update(readings)
        selected = mon.selected
        pa = mon.pair_alarm  # pairs (1,2), (2,3), (3,1)
        # Sensor c is flagged when exactly the two pairs that contain it alarm (eq. 11).
        sflag = np.asarray(isolate(pa))
        record_flags("sensor", k, sflag, np.where(mon.isolated, 1, -1))
        sensor_status = mon.status
        failed_at["sensor"] = np.where(
            (failed_at["sensor"] < 0) & (mon.status == SensorStatus.FAILED), k, failed_at["sensor"]
        )

        # 2. Processors: identification, gain words, faults on the words, voting (plane 2).
        f_meas = y[:, 3]
        if ident is not None and tk >= system.identify_after:
            adapt = np.repeat((tk >= hold_until) & (failsafe_at < 0), 3)
            r = ident.update(np.repeat(f_meas, 3), np.repeat(selected, 3), adapt)
            own = np.stack([r.k_op, r.c_op], axis=-1).reshape(batch, 3, n_br, 2)
        words = codec.encode(own)  # (B, 3, n, 2)
        words = words.reshape(batch, 3, words_per).transpose(0, 2, 1)  # (B, words, 3)
        words = injector.controller(tk, words, bits=system.gain_bits)
        vote = voter.vote(words.reshape(batch * words_per, 3))
        voted = codec.decode(vote.output.reshape(batch, n_br, 2))
        lk = np.asarray(isolate(vote.flags).reshape(batch, words_per, 3).any(axis=1))
        viso = vote.isolated.reshape(batch, words_per, 3).any(axis=1)
        record_flags("controller", k, lk, np.where(viso, 1, -1))
        vst = vote.status.reshape(batch, words_per).max(axis=1)
        voter_status = vst
        failed_at["controller"] = np.where(
            (failed_at["controller"] < 0) & (vst == VoterStatus.FAILED), k, failed_at["controller"]
        )

        # 3. Each channel's controller with the voted gains, then its 12-bit DAC.
        g3 = np.repeat(voted, 3, axis=0)
        xc, command = ctrl.step(xc, np.repeat(selected, 3), g3)
        # Fail-passive: once plane 1 cannot vouch for Delta (a second sensor fault it can
        # detect but not locate, or pair alarms that single out no sensor for failsafe_after,
        # e.g. two sensors failing at once), every channel commands zero force: the actuator
        # holds U = 0 and the elastomeric mount isolates passively (system.failsafe_at).
        invalid_for = np.where(mon.valid, 0, invalid_for + 1)
        lost = (mon.status == SensorStatus.FAILED) | (invalid_for >= failsafe_steps)
        failsafe_at = np.where((failsafe_at < 0) & lost, k, failsafe_at)
        engaged = np.repeat(failsafe_at < 0, 3)
        command = np.where(engaged, command, 0.0)
        commands = dac.quantize(command.reshape(batch, 3))

        # 4. Servo lanes (plane 3).
        lane_faults = injector.actuator(tk)
        sv, out = servo.step(sv, commands, lane_faults)
        record_flags("actuator", k, out.miscompare, np.where(out.active, -1, 1))
        servo_status = out.status
        failed_at["actuator"] = np.where(
            (failed_at["actuator"] < 0) & (out.status == ServoStatus.FAILED),
            k,
            failed_at["actuator"],
        )

        # Anything a plane flags, except what an isolated channel keeps showing, freezes the
        # processors' adaptation for identify_hold.
        iso_s = mon.isolated
        pair_in_use = ~(iso_s | np.roll(iso_s, -1, axis=1))  # pair p = sensors (p, p+1)
        event = (
            (pa & pair_in_use).any(axis=1) | (lk & ~viso).any(axis=1) | out.miscompare.any(axis=1)
        )
        hold_until = np.where(event, tk + system.identify_hold, hold_until)

        # 5. Plant over the servovalve's substeps.
        for j in range(m):
            x[:, 4] = out.y_substeps[:, j]
            x = row_matmul(x, phi_h) + fd_sub[k, j] * gam_d
        if u_tr is not None and cmd_tr is not None:
            u_tr[:, k] = out.y
            cmd_tr[:, k] = commands

    metrics = _metrics(
        system,
        injector,
        t,
        ft_raw,
        ft_filt,
        delta_tr,
        first_flag,
        iso_at,
        false_alarms,
        failed_at,
        {"sensor": sensor_status, "controller": voter_status, "actuator": servo_status},
        dist,
        duration,
    )
    metrics["system.failsafe_at"] = np.where(failsafe_at >= 0, failsafe_at * dt, np.nan)
    tr: dict[str, FloatArray] = {}
    if keep:
        tr = {
            "t": t,
            "f_t": ft_raw,
            "f_t_filtered": ft_filt,
            "delta": delta_tr,
            "f_d": dist.force(t, cfg.plant.m_r),
        }
        if u_tr is not None and cmd_tr is not None:
            tr["u"] = u_tr
            tr["commands"] = cmd_tr
    return SimulationResult(
        metrics=metrics,
        seeds=seeds_t,
        faults=fault_list,
        labels=tuple(fault_labels(fault_list)),
        duration=duration,
        traces=tr,
    )


def _metrics(
    system: SystemConfig,
    injector: FaultInjector,
    t: FloatArray,
    ft_raw: FloatArray,
    ft_filt: FloatArray,
    delta: FloatArray,
    first_flag: dict[str, IntArray],
    iso_at: dict[str, IntArray],
    false_alarms: dict[str, IntArray],
    failed_at: dict[str, IntArray],
    status: dict[str, IntArray],
    dist: Disturbance,
    duration: float,
) -> dict[str, FloatArray]:
    cfg = system.loop
    dt = cfg.controller.dt
    wb = cfg.controller.omega_b
    batch = ft_raw.shape[0]

    def when(idx: np.ndarray) -> FloatArray:
        return np.asarray(np.where(idx >= 0, idx * dt, np.nan), dtype=np.float64)

    out: dict[str, FloatArray] = {}
    for p in PLANES:
        for c in range(3):
            out[f"{p}.{c + 1}.detected_at"] = when(first_flag[p][:, c])
            out[f"{p}.{c + 1}.isolated"] = (iso_at[p][:, c] >= 0).astype(np.float64)
            out[f"{p}.{c + 1}.isolated_at"] = when(iso_at[p][:, c])
            out[f"{p}.{c + 1}.false_alarms"] = false_alarms[p][:, c].astype(np.float64)
        out[f"{p}.status"] = status[p].astype(np.float64)
        out[f"{p}.failed_at"] = when(failed_at[p])

    # Isolation at omega_b, F_t after the measurement filter (its gain divided out).
    gain = float(np.abs(_filter_response(cfg, np.array([wb]))[0]))
    fd_amp = sum((h.amplitude for h in dist.harmonics if math.isclose(h.omega, wb)), 0.0)
    fd_amp *= float(dist.level(np.array([duration]))[0])

    def iso(t0: FloatArray, t1: FloatArray) -> FloatArray:
        """Isolation over per-run windows; NaN where a window is undefined (a fault that never
        happens in that run) or shorter than two periods."""
        ok = np.isfinite(t0) & np.isfinite(t1) & (t1 > t0)
        a0 = np.where(ok, t0, 0.0)
        a1 = np.where(ok, _whole_periods(a0, np.where(ok, t1, 0.0), wb), 0.0)
        amp = _windowed_fit(ft_filt, t, wb, a0, a1) / gain
        if fd_amp <= 0:
            return np.full(batch, np.nan)
        with np.errstate(divide="ignore"):
            db = 20.0 * np.log10(fd_amp / np.maximum(amp, 1e-300))
        return np.asarray(np.where(ok, db, np.nan))

    end = np.full(batch, t[-1] + dt)
    out["isolation_db"] = iso(np.maximum(end - 0.5, end / 2), end)

    onsets = [np.where(np.isfinite(f.at), f.at, np.inf) for f in injector.faults]
    first = np.min(np.stack(onsets), axis=0) if onsets else np.full(batch, np.inf)
    absf = np.abs(ft_raw)
    after_first = t[None, :] >= first[:, None]
    peak = np.where(after_first, absf, -np.inf).max(axis=1)
    out["peak_force_n"] = np.where(np.isfinite(first), peak, np.nan)
    out["peak_displacement_m"] = np.abs(delta).max(axis=1)

    for i, (f, label) in enumerate(
        zip(injector.faults, fault_labels(injector.faults), strict=True)
    ):
        later = [o for j, o in enumerate(onsets) if j != i]
        nxt = np.full(batch, np.inf)
        for o in later:
            nxt = np.where((o > f.at) & (o < nxt), o, nxt)
        stop = np.minimum(nxt, end)
        before = iso(f.at - 0.25, np.minimum(f.at, end))
        out[f"{label}.isolation_db_before"] = np.where(f.at >= 0.3, before, np.nan)
        out[f"{label}.isolation_db_after"] = iso(f.at + 0.3, stop)
        window = (t[None, :] >= f.at[:, None]) & (t[None, :] < f.at[:, None] + 0.3)
        pk = np.where(window, absf, -np.inf).max(axis=1)
        out[f"{label}.peak_force_n"] = np.where(np.isfinite(pk), pk, np.nan)
        det = out[f"{f.plane}.{f.channel + 1}.detected_at"]
        # NaN if never detected, or detected before this fault began (by an earlier one)
        out[f"{label}.detection_delay"] = np.where(det >= f.at, det - f.at, np.nan)
    return out
