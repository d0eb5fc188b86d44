"""The triplex system's configuration: the loop, the three planes' monitors and the gain words.

:class:`SystemConfig` is what every part of the system is built from (each channel, the voting
node and the physics build their own objects from it, so a channel in its own process needs
nothing else); :func:`servo_response` is the actuator model the processors design with.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from triplex._arrays import FloatArray, check_int, check_positive
from triplex.actuators.servovalve import ServovalveConfig
from triplex.errors import ConfigError
from triplex.health import HealthConfig
from triplex.loop.config import LoopConfig, reference_config
from triplex.loop.identification import IdentificationConfig
from triplex.sensors.monitor import SensorMonitorConfig
from triplex.system.words import WORD_BITS

__all__ = ["SystemConfig", "reference_system", "servo_response"]


@dataclass(frozen=True)
class SystemConfig:
    """The triplex system: the loop, the three planes' monitors and the gain words.

    ``loop`` is the closed-loop reference configuration
    (:func:`triplex.loop.config.reference_config`);
    ``monitor`` plane 1's sensor monitor; ``servo`` plane 3's triplex servovalve (its ``dt`` must
    be the controller period; the plant is integrated on its ``substeps``, so
    ``loop.plant_substeps`` must equal them: 4 in the reference system, 8 kHz);
    ``voter_threshold`` (LSB) and ``voter_persistence`` (frames) plane 2's voting node on the gain
    words; ``gain_bits`` (at most 12: every word on the links is 12-bit, as are the ADC and DAC
    words) and ``gain_span`` the gain words (:class:`~triplex.system.words.GainCodec`);
    ``identify`` runs the on-line identification in each processor (else the processors send the
    design gains) from ``identify_after`` seconds on (the start-up transient from rest would
    otherwise leak into the demodulated phasors and send the first updates the wrong way);
    a processor also freezes its adaptation for ``identify_hold`` seconds after any plane flags
    anything (a fault transient in the demodulation window would send the gains the wrong way:
    ``tests/test_system.py`` shows the hold lowering the residual after a hardover), and then until
    its ``Delta`` windows are steady, but at most ``identify_release`` seconds after the last flag.
    Flagged or not, every processor adapts only on a steady ``Delta`` window (a manoeuvre's
    transient sends the gains the wrong way as a fault's does: fault-free, a +2.53 g ramp at 203 N
    drove the gain words to their rails, where a ``compute`` fault is invisible to the
    identified-plant check; :mod:`triplex.system.channel`). 0.4 s: the two-fail-operative claim
    wants 40 dB again 0.75 s after the last isolation, and adaptation resumed from held gains takes
    about 0.3 s to get there, so a hold that a wrong held gain keeps alive (its loop rings, no
    window looks steady) must end by 0.45 s. With 1 s, two channels lost 26 ms apart at 268.8 N just
    after a -2.18 g manoeuvre kept the gains the manoeuvre had biased until 1.56 s: 27.2 dB in the
    window (the channel matrix's 4 silent runs of 2025, all in that disturbance); with 0.4 s, 49.4
    dB, and the same verdicts over 1080 other channel runs and 450 actuator runs, where the steady
    windows end every hold first (``python benchmarks/hold_release.py``, its ``--claim``; at 0.25 s,
    the fixed hold alone, row 33 has 2 silent runs of 27, 36.8 and 38.6 dB: adapting on the losses'
    transients).
    ``identification`` overrides its settings; ``failsafe_after`` (s) how long plane 1 may fail
    to vouch for ``Delta`` (all three pairs alarming) before the system goes fail-passive.

    ``wrap_frames``, ``plausibility_limit``, ``stuck_frames`` and ``stuck_lsb``: plane 2's
    fail-silent processor (:mod:`triplex.processors.output_check`, called by
    :class:`~triplex.system.channel.Channel`): a processor that fails a check withholds its gain
    frame from then on (the node sees an omission).

    - ``wrap_frames`` (frames, 0: off): the wrap-around, every gain word sent read back against
      the word intended; this many frames in a row with a difference withhold. 1 (the default):
      a healthy output stage sends exactly the intended word (the codec saturates the intended
      word itself, the read-back is digital), so there is no noise to wait out, and an offset or
      a bit flip of any size, even 1 LSB, is withheld at its onset frame.
    - ``plausibility_limit`` (inf: off): the intended gains' small-gain ratio ``sup_w |Delta
      G| / |1 + G_0|`` against the design loop on the processor's model; above it, withheld.
      Below 1 the loop is stable whatever the ratio's direction (the small-gain theorem;
      ``tests/test_output_check.py`` checks it with the exact closed-loop poles, and finds the
      bound nearly tight: lowering ``K_op,1`` or ``K_op,2`` alone goes unstable at a ratio of
      1.05). Fault-free, the identification moves the gains off the design (the second
      harmonic's words go to their rail when that harmonic is absent), and the ratio reaches
      0.2306 at most over the claims' disturbance space (``python -m benchmarks.fail_silent ff
      48 8 1``: 48 disturbances x 8 runs x 3 processors, the maximum over every frame of 3 s).
      0.5 is twice that and half the stability bound: no fault-free trip, and no processor
      ever sends gains within a factor 2 of destabilising the loop it models. (At the
      default ``gain_span`` of 0.5 no words reach a ratio of 1: the largest, ``K_op`` at the
      bottom rail and ``C_op`` at the top on both harmonics, is 0.504; the limit matters for a
      wider span.)
    - ``identified_limit`` (inf: off): the change of the intended gains since the frame before
      against the change the identification's law gives at the plant it measured
      (:class:`~triplex.processors.output_check.IdentifiedPlant`), as a share of the plant's
      own numerator of eq. 2 at the harmonic, every word within 1 LSB of the law's counted as
      the law's (its rounding); above it, withheld. Healthy it is 0 exactly: measured 0 at
      every frame (``python -m benchmarks.fail_silent ff 6 4 18``: 6 disturbances x 4 runs x
      3 processors, every frame of 3 s; and no processor flagged in the 1000 runs of
      ``scenarios/nominal.yaml``); before the dead band the rounding was judged and reached
      1.12e-3 of a one-lane plant's numerator. 1e-3 is about three times one LSB's share of the
      three-lane plant's numerator and
      a sixth of the voter's threshold (24 LSB, 5.9e-3 of the design gains): a ``compute``
      fault the node's comparison would flag is withheld by its own processor at its onset
      frame first.
    - ``stuck_frames`` and ``stuck_lsb``: with the wrap-around off, a sent word unchanged for
      ``stuck_frames`` frames in a row while the intended one moved ``stuck_lsb`` LSB or more
      since the sent word took its value is stuck (a word at a rail, 0 or the top word, is
      saturated and not judged). With the wrap-around on, it sees every such word first (at
      the first frame the intended word leaves it). The defaults are the most sensitive that
      make sense: 1 LSB, and 4 frames (2 ms, the voter's persistence), which costs nothing: the
      identifier moves the gains in steps once per blade period (93 frames), so a stuck word
      shows at the first update that moves its gain (``python benchmarks/stuck_words.py``:
      stuck words at random onsets in 0.35-1.2 s, 96 runs: all detected and isolated, none
      wrongly, delay p50 20.4 ms and p99 48.6 ms, about one update period; comparison alone,
      whose 24 LSB threshold misses the small late moves, detected 40 %, p99 206.5 ms).
      ``stuck_frames = 0`` turns the check off.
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
    identify_release: float = 0.4
    failsafe_after: float = 0.02
    identification: IdentificationConfig | None = None
    stuck_frames: int = 4
    stuck_lsb: int = 1
    wrap_frames: int = 1
    plausibility_limit: float = 0.5
    identified_limit: float = 1e-3
    health: HealthConfig = field(default_factory=HealthConfig)
    agreement: bool = True

    def __post_init__(self) -> None:
        for name, kind in (
            ("loop", LoopConfig),
            ("monitor", SensorMonitorConfig),
            ("servo", ServovalveConfig),
            ("health", HealthConfig),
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
        check_int(self.gain_bits, "gain_bits", 2, WORD_BITS)
        cv = self.loop.converters
        for name in ("adc_bits", "dac_bits"):
            if getattr(cv, name) > WORD_BITS:
                raise ConfigError(
                    f"loop.converters.{name}: expected at most {WORD_BITS} bits (the words the "
                    f"channels exchange are {WORD_BITS}-bit), got {getattr(cv, name)}"
                )
        span = check_positive(self.gain_span, "gain_span")
        if span > 10.0:
            raise ConfigError(
                f"gain_span: expected a fraction of the design gain <= 10, got {span}"
            )
        check_positive(self.failsafe_after, "failsafe_after")
        check_int(self.stuck_frames, "stuck_frames", 0)
        check_int(self.stuck_lsb, "stuck_lsb", 1, 2**self.gain_bits - 1)
        check_int(self.wrap_frames, "wrap_frames", 0)
        for name in ("plausibility_limit", "identified_limit"):
            lim = getattr(self, name)
            if isinstance(lim, bool) or not isinstance(lim, int | float) or not lim > 0.0:
                raise ConfigError(f"{name}: expected a ratio > 0 (inf: no check), got {lim!r}")
        if not (math.isfinite(self.identify_hold) and self.identify_hold >= 0.0):
            raise ConfigError(
                f"identify_hold: expected a time >= 0 (s), got {self.identify_hold!r}"
            )
        if not (
            math.isfinite(self.identify_release) and self.identify_release >= self.identify_hold
        ):
            raise ConfigError(
                f"identify_release: expected a time >= identify_hold = {self.identify_hold!r} "
                f"(s), got {self.identify_release!r}"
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
