"""Plane 3: the triplex electrohydraulic servovalve with lane monitor (paper section 7.c).

Three lanes drive one flow-summed actuator. Lane ``k`` forms the mid value ``c`` of the three
lane commands (the three band-pass filter outputs of fig 14), closes an electrical feedback loop
on the actuator output ``y`` and drives its coil::

    i_k = sat(K_e g_k s (c_k - y) + b_k + d_k)          |i_k| <= i_max      (coil current)
    tau_v q_k' = i_k - q_k                                                  (spool, first order)
    y' = K_q sum_k active_k supply_k q_k                                    (flow summing)

``g_k`` and ``b_k`` are the lane's gain and null-bias tolerances, ``d_k`` a drift, and
``s = 3 / n_active`` rescales the gain of the remaining lanes after a shutdown (the paper's "high
gain of the electrical feedback from the remaining good channels"), so that the total loop gain
``K_q K_e sum_k s = 3 K_q K_e = g`` is the same with 3, 2 or 1 lanes. With nominal lanes the
command-to-output transfer function is::

    y / c = g / (tau_v s^2 + s + g),   g = (tau - tau_v) / tau^2
          = 1 / ((tau s + 1) (tau_f s + 1)),   tau_f = tau tau_v / (tau - tau_v)

so the dominant pole is exactly the reference actuator ``G11 = G21 = 1 / (tau s + 1)`` of the
paper's eq. 1 and 2, and the spool adds a fast real pole (``tau_f`` = 0.23 ms at the defaults;
``tau_v = 0`` gives exactly the first order). Both are tested against the exact zero-order-hold
discretisation.

**Faults** (:class:`LaneFaults`, each per run and per lane): hardover (the coil current goes to
``+/- i_max``), drift (a ramp added to the coil current), loss of command (the lane's amplifier
input after its mid-value select goes to zero, so the lane drives the output to zero), open coil
(``i_k = 0``) and loss of hydraulic supply (the lane's flow is zero). A fault on one of the three
*commands* (a bad band-pass filter output) needs no lane shutdown: every lane's mid-value select
masks it.

**Monitor** (sampled once per step): the monitored signal of lane ``k`` is its flow
``supply_k q_k`` (spool position and supply pressure). With three lanes active it is compared with
the mid value of the three; with two or one left, the mid value of two is ambiguous, so each lane
is compared with the monitor's model of a healthy lane (the same spool lag driven by
``sat(K_e s (c - y))`` from the mid-value command and the measured output); the good lane then
matches to within its tolerances and only the faulty one is shut down. A miscompare
``|difference| > monitor_threshold`` (or a supply pressure switch, ``supply_monitor``, or a lane
failing its own checks: its coil current against its own demand, ``current_monitor``, and its
amplifier's input against its own mid-value select, ``command_monitor``) that
persists for ``confirmation_steps`` consecutive samples shuts the lane down (latched: flow cut,
coil de-energised). After two shutdowns the last lane drives the actuator alone (two-fail
operative). A third detected failure shuts the last lane down too: status ``FAILED``, the actuator
goes to bypass (output force decays to zero with time constant ``tau``; the elastomeric mount then
carries the load passively). Two failures in the same confirmation window are outside the design
case (the mid value of three may then be a failed lane).

**Hardover bound**: while a hardover lane is opposed by two good lanes whose fault-free current
stays within ``u_max <= i_max / 3`` (fault-free servo error <= 260 N at the defaults: commands up
to about 900 N at 21.6 Hz), the output stays within ``(i_max + u_max) / (2 K_e)`` of the
fault-free output (:meth:`ServovalveConfig.single_failure_bound`: 389 N at the defaults plus half
the largest fault-free servo error); it holds for every single lane failure modelled here and is
tested. A hardover of one of the last two lanes is opposed by one good lane only, which
saturates: the transient is then larger, and lasts until the in-lane current check shuts the
lane down (``current_confirmation_time``, 2.5 ms): at most 383 N with a 1000 N, 21.6 Hz command
(1300 N with the flows' 10 ms; ``python benchmarks/bench_servovalve.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import (
    BoolArray,
    FloatArray,
    IntArray,
    as_array,
    as_flags,
    as_input,
    check_int,
    check_positive,
)
from triplex.actuators._servovalve_kernels import parameters, servo_step
from triplex.errors import ConfigError, DimensionError, ScenarioError
from triplex.midvalue import mid_value_select

__all__ = [
    "FaultKind",
    "LaneFaultSchedule",
    "LaneFaults",
    "ServoRun",
    "ServoStatus",
    "ServovalveConfig",
    "ServovalveOutput",
    "ServovalveState",
    "TriplexServovalve",
    "select_arrived",
    "simulate_servovalve",
]


class ServoStatus(IntEnum):
    """Redundancy status of a triplex servovalve (one value per run)."""

    OPERATIVE = 0
    ONE_LANE_DOWN = 1
    TWO_LANES_DOWN = 2
    FAILED = 3


class FaultKind(IntEnum):
    """Kinds of lane fault a :class:`LaneFaultSchedule` can inject."""

    NONE = 0
    HARDOVER_POS = 1
    HARDOVER_NEG = 2
    DRIFT = 3
    LOSS_OF_COMMAND = 4
    OPEN_COIL = 5
    LOSS_OF_SUPPLY = 6


def _tuple3(value: tuple[float, float, float], name: str) -> tuple[float, float, float]:
    a = as_array(value, name, ndim=1, last=3)
    return (float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True)
class ServovalveConfig:
    """Parameters of the triplex servovalve; units are s, N (actuator force) and mA (coil).

    >>> cfg = ServovalveConfig()
    >>> round(cfg.loop_gain, 3), cfg.confirmation_steps, round(cfg.force_fight_offset, 1)
    (577.778, 20, 389.4)
    """

    tau: float = 1.5e-3
    """Time constant of the reference actuator ``1 / (tau s + 1)`` (s)."""
    tau_v: float = 0.2e-3
    """Spool (flow stage) time constant (s); ``0 <= tau_v < tau / 2``; 0 makes the spool static."""
    dt: float = 5e-4
    """Sample time of :meth:`TriplexServovalve.step` (s): the 2 kHz controller rate."""
    substeps: int = 4
    """Fixed-step RK4 substeps per sample (1..1000)."""
    i_max: float = 10.0
    """Rated coil current (mA): the current limit and the hardover level."""
    lane_rate: float = 1.5e5
    """Output rate one supplied lane gives at rated current (N/s), ``K_q i_max``. One lane alone
    must follow the command: it needs about ``amplitude * omega`` (1.36e5 N/s for 1000 N at
    21.6 Hz). The hardover transient grows with it (``force_fight_offset``)."""
    monitor_threshold: float = 1.0
    """Lane miscompare threshold on the monitored flow (mA-equivalent of spool position)."""
    confirmation_time: float = 10e-3
    """A miscompare must persist this long (s) before the lane is shut down."""
    confirmation_leak: int = 32
    """Confirm with an up-down count: up ``confirmation_leak`` per miscompare sample, down 1 per
    pass, shut down at ``confirmation_leak * confirmation_steps`` (0: consecutive samples, the
    count reset by a pass). A persistent miscompare trips at exactly the same sample either way;
    with the count, a lane that miscompares in more than ``1 / (confirmation_leak + 1)`` of its
    samples (3 % at 32) trips too. An open coil at a demand near the threshold (1441 N)
    miscompares only at the peaks of each cycle (7.5 % of samples): with consecutive samples it
    never confirmed, and every flag held the identification, 35 dB of isolation (claim
    ``open-coil``, ``triplex claims``)."""
    lane_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Electrical gain tolerance of each lane's amplifier (1.0 = nominal, each in 0.5..1.5)."""
    lane_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Null bias of each lane's coil current (mA), each ``|b| < monitor_threshold``."""
    supply_monitor: bool = True
    """A supply pressure switch per lane: loss of supply miscompares whatever the command."""
    rescale_gain: bool = True
    """Rescale the remaining lanes' gain by ``3 / n_active`` after a shutdown."""
    current_monitor: bool = True
    """The in-lane check: each lane compares its coil current with its own amplifier's demand
    (``|i_k - sat(K_e g_k s (c_k - y) + b_k)| > current_threshold``, the same confirmation).
    It sees a hardover, a drift and an open coil in the lane itself, so two latent open coils
    cannot outvote the good lane; while a lane fails it, the flows are compared with the model
    of a healthy lane instead of their mid value. With it, a lane that delivers less than a
    quarter of the model's flow while that exceeds the threshold miscompares (starved: what two
    open coils leave the good lane to carry makes the model's flow large). (An open coil is seen
    only while its lane's demand exceeds ``current_threshold``, or the model's flow
    ``monitor_threshold``.)"""
    current_confirmation_time: float = 2.5e-3
    """Confirmation of the in-lane current check alone (s; its samples must divide
    ``confirmation_steps``): a sample whose coil current misses its own demand counts
    ``confirmation_steps / current_confirmation_steps`` miscompares, so a lane failing only
    that check is shut down after ``current_confirmation_steps`` samples (5 at the defaults,
    the flows' 20). The check compares two signals of the same lane, equal to the current
    monitor's accuracy in health whatever the other lanes do, so there is no inter-lane
    tolerance transient to wait out (what the flows' 10 ms are for); five samples still let
    no single glitch trip it. Mechanism (the thorough matrix, code ad3eda5): two hardovers of
    the same polarity at the same sample leave one good lane against two rated currents, the
    output runs at ``lane_rate`` for the whole confirmation (1500 N in 10 ms) and the kick
    rings in the loop's slowest mode (10.4 Hz, sigma 7.17 /s): 34.5 dB 1 s after at 283 N.
    With 5 ms the same run recovers to 50.1 dB, with 2.5 ms to 71.6 dB."""
    current_threshold: float = 0.1
    """The in-lane current check's threshold (mA): 1 % of ``i_max``, the accuracy a coil
    current monitor (sense resistor and amplifier tracking) is built to; the model's currents
    have no sensing error, so a healthy lane's current equals its demand exactly and never
    trips it. The flows' ``monitor_threshold`` (1 mA) left an open coil latent while its lane's
    demand stayed under 1 mA (about 1441 N of command): with one lane shut down and an open coil
    latent at 635 N, one lane carried the flow two were scaled for and isolation took over 1 s
    to come back (31-39 dB 1 s after the shutdown, 20 of 270 open-coil runs of the matrix, seed
    77, all under that disturbance); at 0.1 mA an open coil miscompares whenever its demand
    exceeds 0.1 mA, half of every cycle at a 200 N command, and the lane is shut down."""
    command_monitor: bool = True
    """The command wrap-around, in-lane: each lane reads back its amplifier's input and compares
    it with its own mid-value select's output (``|c_k - c| > command_threshold`` miscompares,
    the same confirmation). A loss of command announces itself there whatever the demand: the
    flows alone see it ``K_e s (c - 0)`` apart from the others, which at a small demand stays
    under ``monitor_threshold`` in most samples. Without the wrap-around, a loss of command at a
    408 N disturbance (a 75 N command) miscompared in 0.5-2 % of the samples, never confirmed,
    and every flag held the identification: 24.5 dB of isolation
    (``scenarios/counterexample-faults-in-different-planes.yaml``). A lane whose command word
    did not arrive has the same zero input (:mod:`triplex.system.physics`)."""
    command_threshold: float = 5.0
    """Wrap-around threshold (N of command: 10 LSB of the 12-bit +-1000 N command word). A loss
    of command is seen while ``|c|`` exceeds it."""

    def __post_init__(self) -> None:
        tau = check_positive(self.tau, "tau")
        try:
            tau_v = float(self.tau_v)
        except (TypeError, ValueError) as e:
            raise ConfigError(f"tau_v: expected a number, got {self.tau_v!r}") from e
        if not math.isfinite(tau_v) or tau_v < 0.0 or tau_v >= tau / 2.0:
            raise ConfigError(
                f"tau_v: expected 0 <= tau_v < tau / 2 = {tau / 2.0!r}, got {self.tau_v!r}"
            )
        check_positive(self.dt, "dt")
        check_int(self.substeps, "substeps", 1, 1000)
        check_int(self.confirmation_leak, "confirmation_leak", 0, 10_000)
        check_positive(self.i_max, "i_max")
        check_positive(self.lane_rate, "lane_rate")
        check_positive(self.monitor_threshold, "monitor_threshold")
        check_positive(self.command_threshold, "command_threshold")
        check_positive(self.current_threshold, "current_threshold")
        check_positive(self.confirmation_time, "confirmation_time")
        check_positive(self.current_confirmation_time, "current_confirmation_time")
        if self.confirmation_steps % self.current_confirmation_steps:
            raise ConfigError(
                f"current_confirmation_time: expected a whole divisor of confirmation_steps = "
                f"{self.confirmation_steps} samples, got {self.current_confirmation_steps} "
                f"samples ({self.current_confirmation_time!r} s)"
            )
        gains = _tuple3(self.lane_gain, "lane_gain")
        if any(not 0.5 <= g <= 1.5 for g in gains):
            raise ConfigError(f"lane_gain: expected three values in 0.5..1.5, got {gains}")
        biases = _tuple3(self.lane_bias, "lane_bias")
        if any(abs(b) >= self.monitor_threshold for b in biases):
            raise ConfigError(
                f"lane_bias: expected |bias| < monitor_threshold = {self.monitor_threshold}, "
                f"got {biases}"
            )
        object.__setattr__(self, "lane_gain", gains)
        object.__setattr__(self, "lane_bias", biases)
        for name in ("supply_monitor", "rescale_gain", "current_monitor", "command_monitor"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name}: expected True or False, got {getattr(self, name)!r}")
        if self.substep_stiffness > 2.0:
            raise ConfigError(
                f"substeps: dt / substeps = {self.dt / self.substeps!r} s is too long for "
                f"tau_v = {tau_v!r} s (RK4 needs h / tau_v <= 2); raise substeps"
            )

    @property
    def loop_gain(self) -> float:
        """Total loop gain ``g = 3 K_e K_q = (tau - tau_v) / tau^2`` (1/s)."""
        return (self.tau - self.tau_v) / self.tau**2

    @property
    def k_q(self) -> float:
        """Flow gain ``K_q = lane_rate / i_max`` (N/s per mA of one lane's flow)."""
        return self.lane_rate / self.i_max

    @property
    def k_e(self) -> float:
        """Electrical feedback gain of one lane with three lanes active (mA/N)."""
        return self.loop_gain / (3.0 * self.k_q)

    @property
    def tau_fast(self) -> float:
        """Time constant of the spool's fast closed-loop pole, ``tau tau_v / (tau - tau_v)``."""
        return self.tau * self.tau_v / (self.tau - self.tau_v)

    @property
    def confirmation_steps(self) -> int:
        """Consecutive miscompare samples that shut a lane down, ``ceil(confirmation_time/dt)``."""
        return max(1, math.ceil(self.confirmation_time / self.dt - 1e-9))

    @property
    def current_confirmation_steps(self) -> int:
        """Samples of the in-lane current check that shut a lane down,
        ``ceil(current_confirmation_time / dt)``."""
        return max(1, math.ceil(self.current_confirmation_time / self.dt - 1e-9))

    @property
    def force_fight_offset(self) -> float:
        """``i_max / (2 K_e)`` (N): the output error at which two good lanes cancel a hardover."""
        return self.i_max / (2.0 * self.k_e)

    @property
    def substep_stiffness(self) -> float:
        """``h / tau_v`` of the RK4 substep (0 if ``tau_v == 0``)."""
        return 0.0 if self.tau_v == 0.0 else self.dt / self.substeps / self.tau_v

    def single_failure_bound(self, fault_free_error: float) -> float:
        """Bound on ``|y - y_fault_free|`` after any one lane failure (N), nominal lanes.

        ``fault_free_error`` is the largest servo error ``|c - y|`` (N) of the fault-free run in
        continuous time, i.e. just after each command update
        (:attr:`ServoRun.fault_free_error_peak`).
        With ``u_max = K_e fault_free_error`` the bound is ``(i_max + u_max) / (2 K_e)``
        ``= force_fight_offset + fault_free_error / 2``: the error obeys
        ``e = K_q / (tau_v s^2 + s + 2 K_q K_e) (i_max - u)`` while a hardover fights two good
        lanes, an overdamped filter of DC gain ``1 / (2 K_e)`` whose impulse response is
        positive, so ``|e| <= sup |i_max - u| / (2 K_e)``. The other failures give less (loss of
        command ``|c| / 3``, open coil or loss of supply ``fault_free_error / 2``, a drift at most
        a hardover). It needs ``u_max <= i_max / 3`` (the good lanes do not saturate), so a
        larger ``fault_free_error`` is an error.
        """
        e = float(fault_free_error)
        if not math.isfinite(e) or not 0.0 <= self.k_e * e <= self.i_max / 3.0:
            raise ConfigError(
                f"fault_free_error: expected 0..i_max / (3 K_e) = {self.i_max / 3.0 / self.k_e!r}"
                f" N, got {fault_free_error!r}"
            )
        return self.force_fight_offset + 0.5 * e


def _lane_array(x: ArrayLike | None, name: str, batch: int, dtype: type) -> FloatArray:
    if x is None:
        return np.zeros((batch, 3), dtype=dtype)
    a = as_array(x, name, dtype=dtype)
    if a.ndim not in (0, 1, 2) or (a.ndim >= 1 and a.shape[-1] != 3):
        raise DimensionError(f"{name}: expected shape (3,) or ({batch}, 3), got {a.shape}")
    if a.ndim == 2 and a.shape[0] != batch:
        raise DimensionError(f"{name}: expected shape ({batch}, 3), got {a.shape}")
    return np.broadcast_to(a, (batch, 3)).copy()


@dataclass(frozen=True)
class LaneFaults:
    """Faults active during one step, each ``(B, 3)`` (a ``(3,)`` array applies to every run).

    ``hardover``: -1, 0 or +1 (coil current at ``hardover * i_max``); ``drift_rate``: mA/s added
    to the coil current's accumulated drift each step; ``loss_of_command``: the lane's amplifier
    input is zero; ``open_coil``: ``i_k = 0``; ``loss_of_supply``: the lane's flow is zero.
    Build with :meth:`none` and keyword overrides, e.g. ``LaneFaults.none(2, hardover=[1, 0, 0])``.
    """

    hardover: IntArray
    drift_rate: FloatArray
    loss_of_command: BoolArray
    open_coil: BoolArray
    loss_of_supply: BoolArray
    batch: int = field(default=0)

    def __post_init__(self) -> None:
        arrays = {
            "hardover": (self.hardover, np.int64),
            "drift_rate": (self.drift_rate, np.float64),
            "loss_of_command": (self.loss_of_command, np.bool_),
            "open_coil": (self.open_coil, np.bool_),
            "loss_of_supply": (self.loss_of_supply, np.bool_),
        }
        batch = int(self.batch)
        if batch <= 0:
            shapes = [np.shape(v) for v, _ in arrays.values()]
            batch = max([s[0] for s in shapes if len(s) == 2] or [1])
        for name, (value, dtype) in arrays.items():
            object.__setattr__(self, name, _lane_array(value, name, batch, dtype))
        object.__setattr__(self, "batch", batch)
        if np.any(np.abs(self.hardover) > 1):
            raise ConfigError("hardover: expected values in -1, 0, +1")

    @classmethod
    def _checked(
        cls, hardover: IntArray, drift_rate: FloatArray, loss_of_command: BoolArray,
        open_coil: BoolArray, loss_of_supply: BoolArray, batch: int,
    ) -> LaneFaults:  # fmt: skip
        """Lane faults from arrays already ``(batch, 3)`` of the right dtypes (the fault
        injector's, every step): no conversion, no copy."""
        self = object.__new__(cls)
        for name, value in (
            ("hardover", hardover), ("drift_rate", drift_rate),
            ("loss_of_command", loss_of_command), ("open_coil", open_coil),
            ("loss_of_supply", loss_of_supply), ("batch", batch),
        ):  # fmt: skip
            if name != "batch" and np.shape(value) != (batch, 3):
                raise DimensionError(f"{name}: expected shape ({batch}, 3), got {np.shape(value)}")
            object.__setattr__(self, name, value)
        return self

    @classmethod
    def none(cls, batch: int, **overrides: ArrayLike) -> LaneFaults:
        """No fault in any lane of ``batch`` runs, except the given keyword fields."""
        check_int(batch, "batch", 1)
        names = ("hardover", "drift_rate", "loss_of_command", "open_coil", "loss_of_supply")
        unknown = sorted(set(overrides) - set(names))
        if unknown:
            raise ScenarioError(f"LaneFaults: unknown fields {unknown}; known: {list(names)}")
        values: dict[str, ArrayLike] = {n: np.zeros((batch, 3)) for n in names}
        values.update(overrides)
        return cls(
            hardover=np.asarray(values["hardover"]),
            drift_rate=np.asarray(values["drift_rate"]),
            loss_of_command=np.asarray(values["loss_of_command"]),
            open_coil=np.asarray(values["open_coil"]),
            loss_of_supply=np.asarray(values["loss_of_supply"]),
            batch=batch,
        )


@dataclass(frozen=True)
class LaneFaultSchedule:
    """Ground truth of a fault campaign: per run and lane a kind, an onset step, a drift rate.

    ``kind`` holds :class:`FaultKind` values ``(B, 3)``; ``onset`` the first step index at which
    the fault acts (it stays from then on); ``drift_rate`` (mA/s) is used by ``DRIFT`` only.

    >>> s = LaneFaultSchedule.single(batch=1, lane=2, kind=FaultKind.HARDOVER_NEG, onset=4)
    >>> s.at(3).hardover.tolist(), s.at(4).hardover.tolist()
    ([[0, 0, 0]], [[0, 0, -1]])
    """

    kind: IntArray
    onset: IntArray
    drift_rate: FloatArray

    def __post_init__(self) -> None:
        kind = as_array(self.kind, "kind", ndim=2, last=3, dtype=np.int64)
        batch = kind.shape[0]
        if np.any((kind < 0) | (kind > max(FaultKind))):
            raise ScenarioError(
                f"kind: expected FaultKind values {[k.name for k in FaultKind]}, got "
                f"{sorted(set(kind.ravel().tolist()))}"
            )
        onset = _lane_array(self.onset, "onset", batch, np.int64)
        if np.any(onset < 0):
            raise ScenarioError("onset: expected step indices >= 0")
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "onset", onset)
        object.__setattr__(
            self, "drift_rate", _lane_array(self.drift_rate, "drift_rate", batch, float)
        )

    @property
    def batch(self) -> int:
        """Number of runs."""
        return int(self.kind.shape[0])

    @classmethod
    def single(
        cls, batch: int, lane: int, kind: FaultKind, onset: int, drift_rate: float = 0.0
    ) -> LaneFaultSchedule:
        """The same single fault in lane ``lane`` (0..2) of every run."""
        check_int(batch, "batch", 1)
        check_int(lane, "lane", 0, 2)
        check_int(onset, "onset", 0)
        k = np.zeros((batch, 3), dtype=np.int64)
        k[:, lane] = int(FaultKind(kind))
        rate = np.zeros((batch, 3))
        rate[:, lane] = drift_rate
        return cls(kind=k, onset=np.full((batch, 3), onset, dtype=np.int64), drift_rate=rate)

    def at(self, k: int) -> LaneFaults:
        """The :class:`LaneFaults` acting during step ``k``."""
        on = self.onset <= k
        kind = np.where(on, self.kind, FaultKind.NONE)
        hardover = (kind == FaultKind.HARDOVER_POS).astype(np.int64) - (
            kind == FaultKind.HARDOVER_NEG
        ).astype(np.int64)
        return LaneFaults(
            hardover=hardover,
            drift_rate=np.where(kind == FaultKind.DRIFT, self.drift_rate, 0.0),
            loss_of_command=kind == FaultKind.LOSS_OF_COMMAND,
            open_coil=kind == FaultKind.OPEN_COIL,
            loss_of_supply=kind == FaultKind.LOSS_OF_SUPPLY,
            batch=self.batch,
        )


class ServovalveState(NamedTuple):
    """State of ``B`` triplex servovalves (plain arrays; ``step`` returns a new one)."""

    y: FloatArray
    """Actuator output force (B,) (N)."""
    q: FloatArray
    """Spool positions (B, 3), in mA of steady-state coil current."""
    q_model: FloatArray
    """The monitor's model of a healthy lane's spool (B,)."""
    drift: FloatArray
    """Accumulated drift of each coil current (B, 3) (mA)."""
    active: BoolArray
    """Lanes not shut down (B, 3)."""
    miscompare_count: IntArray
    """Each lane's confirmation count (B, 3): the up-down count of ``confirmation_leak``
    (consecutive miscompare samples with 0)."""
    shut_down_at: IntArray
    """Step index at whose end each lane was shut down, -1 if active (B, 3)."""
    k: int
    """Index of the next step."""


class ServovalveOutput(NamedTuple):
    """Outputs of one :meth:`TriplexServovalve.step`, at the end of the step."""

    y: FloatArray
    """Actuator output force (B,) (N)."""
    active: BoolArray
    """Lanes not shut down (B, 3)."""
    shut_down_at: IntArray
    """Step index of each lane's shutdown, -1 if active (B, 3)."""
    status: IntArray
    """:class:`ServoStatus` per run (B,)."""
    current: FloatArray
    """Coil currents (B, 3) (mA); 0 in a shut-down lane."""
    flow: FloatArray
    """Monitored lane flows ``supply_k q_k`` (B, 3) (mA-equivalent)."""
    miscompare: BoolArray
    """Lanes that miscompared at this sample (B, 3)."""
    y_substeps: FloatArray
    """Mean output force over each integration substep (B, substeps) (N): the force a plant
    integrated on the same substeps sees (zero-order hold per substep)."""


@dataclass(frozen=True)
class _StepInputs:
    c_lane: FloatArray  # (B, 3) amplifier input of each lane
    c_mid: FloatArray  # (B,)
    gain: FloatArray  # (B, 3) electrical gain of each lane incl. rescale
    model_gain: FloatArray  # (B,)
    offset: FloatArray  # (B, 3) bias + drift
    forced: BoolArray  # (B, 3) current forced (hardover, open coil, shut down)
    forced_value: FloatArray  # (B, 3)
    effective: FloatArray  # (B, 3) 1.0 where the lane's flow reaches the actuator
    bypass: BoolArray  # (B,) no lane active


class TriplexServovalve:
    """Discrete-time triplex servovalve with lane monitor; see the module docstring.

    >>> sv = TriplexServovalve(ServovalveConfig(tau_v=0.0))
    >>> state = sv.initial_state(batch=1)
    >>> for _ in range(3):
    ...     state, out = sv.step(state, [[100.0, 100.0, 100.0]])
    >>> ref = 100.0 * (1.0 - np.exp(-3 * 5e-4 / 1.5e-3))
    >>> bool(abs(out.y[0] - ref) < 1e-3), ServoStatus(int(out.status[0])).name
    (True, 'OPERATIVE')
    """

    def __init__(self, config: ServovalveConfig | None = None) -> None:
        self.config = ServovalveConfig() if config is None else config
        if not isinstance(self.config, ServovalveConfig):
            raise ConfigError(
                f"config: expected a ServovalveConfig, got {type(self.config).__name__}"
            )
        self._gain = np.asarray(self.config.lane_gain, dtype=np.float64)
        self._bias = np.asarray(self.config.lane_bias, dtype=np.float64)
        # the kernel's: three lanes, contiguous and writable (one specialisation)
        self._gain3 = np.array(np.broadcast_to(self._gain, 3), dtype=np.float64)
        self._bias3 = np.array(np.broadcast_to(self._bias, 3), dtype=np.float64)
        cfg = self.config
        # the parameter tuple of the compiled row step (servo_rows, the physics' kernel)
        self._par = parameters(
            cfg.k_e, cfg.i_max, cfg.tau_v, cfg.tau, cfg.k_q, cfg.dt, cfg.substeps,
            cfg.rescale_gain, cfg.supply_monitor, cfg.monitor_threshold, cfg.confirmation_steps,
            cfg.current_monitor, cfg.confirmation_leak, cfg.command_monitor,
            cfg.command_threshold, cfg.current_threshold,
            cfg.confirmation_steps // cfg.current_confirmation_steps,
        )  # fmt: skip

    def initial_state(self, batch: int, y0: ArrayLike = 0.0) -> ServovalveState:
        """At rest at output ``y0`` (scalar or (B,)), all three lanes active."""
        check_int(batch, "batch", 1)
        y = np.broadcast_to(as_array(y0, "y0"), (batch,)).astype(np.float64)
        z = np.zeros((batch, 3))
        return ServovalveState(
            y=y.copy(),
            q=z.copy(),
            q_model=np.zeros(batch),
            drift=z.copy(),
            active=np.ones((batch, 3), dtype=np.bool_),
            miscompare_count=np.zeros((batch, 3), dtype=np.int64),
            shut_down_at=np.full((batch, 3), -1, dtype=np.int64),
            k=0,
        )

    def reset(self, state: ServovalveState, mask: ArrayLike) -> ServovalveState:
        """``state`` with the runs where ``mask`` (B,) is true back at rest with all three
        lanes active (:meth:`initial_state`); the step count goes on."""
        m = as_flags(mask, "mask", ndim=1)
        if m.shape[0] != state.y.shape[0]:
            raise DimensionError(f"mask: expected shape ({state.y.shape[0]},), got {m.shape}")
        fresh = self.initial_state(state.y.shape[0])

        def pick(new: np.ndarray, old: np.ndarray) -> np.ndarray:
            return np.where(m.reshape(-1, *([1] * (old.ndim - 1))), new, old)

        return ServovalveState(
            y=pick(fresh.y, state.y),
            q=pick(fresh.q, state.q),
            q_model=pick(fresh.q_model, state.q_model),
            drift=pick(fresh.drift, state.drift),
            active=pick(fresh.active, state.active),
            miscompare_count=pick(fresh.miscompare_count, state.miscompare_count),
            shut_down_at=pick(fresh.shut_down_at, state.shut_down_at),
            k=state.k,
        )

    # -- continuous dynamics -------------------------------------------------------------------

    def _currents(self, y: FloatArray, u: _StepInputs) -> FloatArray:
        i_max = self.config.i_max
        i = np.clip(u.gain * (u.c_lane - y[:, None]) + u.offset, -i_max, i_max)
        return np.where(u.forced, u.forced_value, i)

    def _model_current(self, y: FloatArray, u: _StepInputs) -> FloatArray:
        i_max = self.config.i_max
        return np.clip(u.model_gain * (u.c_mid - y), -i_max, i_max)

    def _rates(
        self, y: FloatArray, q: FloatArray, qm: FloatArray, u: _StepInputs
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        cfg = self.config
        i = self._currents(y, u)
        im = self._model_current(y, u)
        if cfg.tau_v == 0.0:
            flow, dq, dqm = i, np.zeros_like(q), np.zeros_like(qm)
        else:
            flow, dq, dqm = q, (i - q) / cfg.tau_v, (im - qm) / cfg.tau_v
        dy = cfg.k_q * np.sum(u.effective * flow, axis=-1)
        dy = np.where(u.bypass, -y / cfg.tau, dy)
        return dy, dq, dqm

    def dynamics(self, t: float, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """Continuous fault-free dynamics, python-control ``nlsys`` style (for ``solve_ivp``).

        ``x = [y, q_1, q_2, q_3]`` (..., 4) with all lanes active and supplied, ``u`` the three
        lane commands (..., 3); returns ``dx/dt``. Requires ``tau_v > 0``.
        """
        if self.config.tau_v == 0.0:
            raise ConfigError("dynamics: needs tau_v > 0 (with tau_v = 0 the spool is static)")
        xa = as_array(x, "x", min_ndim=1, last=4)
        ua = as_array(u, "u", min_ndim=1, last=3)
        shape = np.broadcast_shapes(xa.shape[:-1], ua.shape[:-1])
        xb = np.broadcast_to(xa, (*shape, 4)).reshape(-1, 4)
        ub = np.broadcast_to(ua, (*shape, 3)).reshape(-1, 3)
        n = xb.shape[0]
        inp = self._inputs(ub, LaneFaults.none(n), np.zeros((n, 3)), np.ones((n, 3), bool))
        dy, dq, _ = self._rates(xb[:, 0], xb[:, 1:], np.zeros(n), inp)
        return np.concatenate([dy[:, None], dq], axis=-1).reshape(*shape, 4)

    # -- discrete step -------------------------------------------------------------------------

    def _inputs(
        self, commands: FloatArray, faults: LaneFaults, drift: FloatArray, active: BoolArray
    ) -> _StepInputs:
        cfg = self.config
        n_active = np.sum(active, axis=-1)
        if cfg.rescale_gain:
            scale = 3.0 / np.maximum(n_active, 1)
        else:
            scale = np.ones(n_active.shape)
        c_mid = mid_value_select(commands)
        c_lane = np.where(faults.loss_of_command, 0.0, c_mid[:, None])
        forced = (faults.hardover != 0) | faults.open_coil | ~active
        forced_value = np.where(
            active & ~faults.open_coil, faults.hardover * cfg.i_max, 0.0
        ).astype(np.float64)
        return _StepInputs(
            c_lane=c_lane,
            c_mid=c_mid,
            gain=cfg.k_e * self._gain * scale[:, None],
            model_gain=cfg.k_e * scale,
            offset=self._bias + drift,
            forced=forced,
            forced_value=forced_value,
            effective=(active & ~faults.loss_of_supply).astype(np.float64),
            bypass=n_active == 0,
        )

    def _check_inputs(
        self,
        state: ServovalveState,
        commands: ArrayLike,
        faults: LaneFaults | None,
        arrived: ArrayLike | None,
    ) -> tuple[FloatArray, LaneFaults, BoolArray | None]:
        """:meth:`step`'s checks of its inputs: the commands, faults and arrived words."""
        batch = state.y.shape[0]
        c = as_input(commands, "commands", ndim=2, last=3, limit=math.inf)
        if c.shape[0] != batch:
            raise DimensionError(f"commands: expected shape ({batch}, 3), got {c.shape}")
        f = LaneFaults.none(batch) if faults is None else faults
        if f.batch != batch:
            raise DimensionError(f"faults: expected a batch of {batch}, got {f.batch}")
        if arrived is None:
            return c, f, None
        got = as_flags(arrived, "arrived", ndim=2)
        if got.shape != (batch, 3):
            raise DimensionError(f"arrived: expected shape ({batch}, 3), got {got.shape}")
        return c, f, got

    def step(
        self,
        state: ServovalveState,
        commands: ArrayLike,
        faults: LaneFaults | None = None,
        arrived: ArrayLike | None = None,
    ) -> tuple[ServovalveState, ServovalveOutput]:
        """Advance one sample ``dt`` with the three lane commands held (zero-order hold).

        ``commands`` (B, 3) are the lane commands in N (the band-pass filter outputs, e.g.
        decoded 12-bit DAC words); ``faults`` acts during this step (``None``: no fault).
        ``arrived`` (B, 3) bool (``None``: all of them) says which command words arrived: the
        lanes' select is :func:`select_arrived` of those (a missing word is no command, not a
        zero one).

        Every finite command is legal: the coil currents saturate at ``i_max`` (a 1e300 N
        command drives the lanes at their rated current, and every output stays finite). NaN
        and infinity are a :class:`~triplex.errors.NonFiniteError`; bool, complex, object and
        string arrays a :class:`DimensionError`. ``state`` is never modified (a refused step
        leaves it as it was).
        """
        cfg = self.config
        c, f, got = self._check_inputs(state, commands, faults, arrived)
        if got is not None:
            # The kernel takes the mid value of three: three copies of the select are that.
            c = np.where(np.all(got, axis=1)[:, None], c, select_arrived(c, got)[:, None])
        # The step inputs, RK4 substeps, coil currents and the lane monitor: one compiled
        # kernel, row by row (triplex.actuators._servovalve_kernels).
        a = np.ascontiguousarray
        (y, q, qm, drift, new_active, count, shut, status, current, flow, miscompare,
         y_sub) = servo_step(
            a(state.y, dtype=np.float64), a(state.q, dtype=np.float64),
            a(state.q_model, dtype=np.float64), a(state.drift, dtype=np.float64),
            a(state.active, dtype=np.bool_), a(state.miscompare_count, dtype=np.int64),
            a(state.shut_down_at, dtype=np.int64), int(state.k), a(c, dtype=np.float64),
            a(f.hardover, dtype=np.int64), a(f.drift_rate, dtype=np.float64),
            a(f.loss_of_command, dtype=np.bool_), a(f.open_coil, dtype=np.bool_),
            a(f.loss_of_supply, dtype=np.bool_), self._gain3, self._bias3, cfg.k_e, cfg.i_max,
            cfg.tau_v, cfg.tau, cfg.k_q,
            cfg.dt, cfg.substeps, cfg.rescale_gain, cfg.supply_monitor,
            cfg.monitor_threshold, cfg.confirmation_steps, cfg.current_monitor,
            cfg.confirmation_leak, cfg.command_monitor, cfg.command_threshold,
            cfg.current_threshold, cfg.confirmation_steps // cfg.current_confirmation_steps,
        )  # fmt: skip
        new_state = ServovalveState(
            y=y,
            q=q,
            q_model=qm,
            drift=drift,
            active=new_active,
            miscompare_count=count,
            shut_down_at=shut,
            k=state.k + 1,
        )
        out = ServovalveOutput(
            y=y,
            active=new_active,
            shut_down_at=shut,
            status=status,
            current=current,
            flow=flow,
            miscompare=miscompare,
            y_substeps=y_sub,
        )
        return new_state, out


def select_arrived(commands: FloatArray, arrived: BoolArray) -> FloatArray:
    """Each lane's command select ``(B,)`` over the command words that arrived (``commands``,
    ``arrived`` ``(B, 3)``): of three the mid value, of two their mean, of one that one, of
    none 0.

    A missing word is no information: read as ``0x000`` it took part in the mid value, and two
    missing words made it zero whatever the last channel commanded (the last channel could not
    drive the actuator). Of two the mean, not the lane's own word: with two words nothing says
    which is right; the mean halves the error of a wrong one and keeps every lane on the same
    command (the lanes' own words would differ by the channels' disagreement and fight, and the
    lane monitor would take that for a lane fault), as the mid value of three does.

    >>> c = np.array([[10.0, 20.0, 60.0]] * 4)
    >>> select_arrived(c, np.array([[1, 1, 1], [1, 0, 1], [0, 0, 1], [0, 0, 0]], bool)).tolist()
    [20.0, 35.0, 60.0, 0.0]
    """
    n = np.sum(arrived, axis=1)
    total = np.sum(np.where(arrived, commands, 0.0), axis=1)
    out = np.where(n == 2, 0.5 * total, np.where(n == 1, total, 0.0))
    return np.asarray(np.where(n == 3, mid_value_select(commands), out), dtype=np.float64)


class ServoRun(NamedTuple):
    """A simulated time series with its fault-free reference (same commands, same run)."""

    y: FloatArray
    """Output (T, B) (N)."""
    y_fault_free: FloatArray
    """Output of the same servovalve without faults (T, B) (N)."""
    status: IntArray
    """:class:`ServoStatus` (T, B)."""
    current: FloatArray
    """Coil currents (T, B, 3) (mA)."""
    current_fault_free: FloatArray
    """Coil currents of the fault-free reference (T, B, 3) (mA)."""
    shut_down_at: IntArray
    """Step index of each lane's shutdown, -1 if never (B, 3)."""
    transient_peak: FloatArray
    """``max_t |y - y_fault_free|`` over the whole run (B,) (N)."""
    time_to_shutdown: FloatArray
    """``(shut_down_at + 1 - onset) dt`` for faulted lanes (B, 3) (s); nan if no fault or not
    shut down."""
    false_shutdowns: IntArray
    """Lanes shut down without a scheduled fault, per run (B,)."""
    fault_free_error_peak: FloatArray
    """``max_k |c_k - y_{k-1}|`` of the fault-free run (B,) (N): the largest servo error, just
    after a command update (``c`` the mid value of the three commands); the argument of
    :meth:`ServovalveConfig.single_failure_bound`."""


def simulate_servovalve(
    config: ServovalveConfig,
    commands: ArrayLike,
    schedule: LaneFaultSchedule | None = None,
    *,
    y0: ArrayLike = 0.0,
    faults: Callable[[int], LaneFaults] | None = None,
) -> ServoRun:
    """Run ``T`` steps of ``B`` servovalves, with and without faults, and measure the transient.

    ``commands`` is (T, B, 3) (three lane commands) or (T, B) (the same command in every lane).
    Faults come from ``schedule`` (ground truth kept for ``time_to_shutdown``) or, for anything
    a schedule cannot express, from ``faults(k)``. The fault-free reference runs in the same
    batch, so ``transient_peak`` is the largest deviation the faults cause.
    """
    c = as_array(commands, "commands", min_ndim=2)
    if c.ndim == 2:
        c = np.repeat(c[:, :, None], 3, axis=-1)
    if c.ndim != 3 or c.shape[-1] != 3:
        raise DimensionError(f"commands: expected shape (T, B, 3) or (T, B), got {c.shape}")
    if schedule is not None and faults is not None:
        raise ScenarioError("simulate_servovalve: give schedule or faults, not both")
    n_t, batch = c.shape[0], c.shape[1]
    if schedule is not None and schedule.batch != batch:
        raise DimensionError(f"schedule: expected a batch of {batch}, got {schedule.batch}")
    sv = TriplexServovalve(config)
    y0a = np.broadcast_to(as_array(y0, "y0"), (batch,))
    state = sv.initial_state(2 * batch, np.concatenate([y0a, y0a]))
    free = LaneFaults.none(batch)
    y = np.empty((n_t, 2 * batch))
    status = np.empty((n_t, 2 * batch), dtype=np.int64)
    current = np.empty((n_t, 2 * batch, 3))
    for k in range(n_t):
        fk = schedule.at(k) if schedule is not None else faults(k) if faults is not None else free
        both = LaneFaults(
            hardover=np.concatenate([fk.hardover, free.hardover]),
            drift_rate=np.concatenate([fk.drift_rate, free.drift_rate]),
            loss_of_command=np.concatenate([fk.loss_of_command, free.loss_of_command]),
            open_coil=np.concatenate([fk.open_coil, free.open_coil]),
            loss_of_supply=np.concatenate([fk.loss_of_supply, free.loss_of_supply]),
            batch=2 * batch,
        )
        state, out = sv.step(state, np.concatenate([c[k], c[k]]), both)
        y[k], status[k], current[k] = out.y, out.status, out.current
    shut = state.shut_down_at[:batch]
    c_mid = mid_value_select(c)
    y_prev = np.concatenate([y0a[None, :], y[:-1, batch:]], axis=0)
    if schedule is not None:
        faulted = schedule.kind != FaultKind.NONE
        tts = np.where(faulted & (shut >= 0), (shut + 1 - schedule.onset) * config.dt, np.nan)
        false = np.sum(~faulted & (shut >= 0), axis=-1)
    else:
        tts = np.full((batch, 3), np.nan)
        false = np.zeros(batch, dtype=np.int64)
    return ServoRun(
        y=y[:, :batch],
        y_fault_free=y[:, batch:],
        status=status[:, :batch],
        current=current[:, :batch],
        current_fault_free=current[:, batch:],
        shut_down_at=shut,
        transient_peak=np.max(np.abs(y[:, :batch] - y[:, batch:]), axis=0, initial=0.0),
        time_to_shutdown=tts,
        false_shutdowns=false.astype(np.int64),
        fault_free_error_peak=np.max(np.abs(c_mid - y_prev), axis=0, initial=0.0),
    )
