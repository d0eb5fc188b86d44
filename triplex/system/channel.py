"""One segregated channel of the paper's figure 14: sensor lane, monitor, processor, controller.

A :class:`Channel` holds only its own state and talks to the rest of the system through words
(:mod:`triplex.system.words`). Per controller frame ``k`` it runs three phases, each a method
that takes the frame's inputs and returns the words it sends:

1. :meth:`Channel.sense` (from the physics: ``Delta``, its sensor's noise): the channel's sensor
   lane (the sensor faults of :mod:`faults` act on the reading, before the ADC) and its 12-bit
   ADC; it returns the sensor word it sends to each of the three receivers (the ``asymmetric``
   fault makes them differ).
2. :meth:`Channel.process` (the three sensor words it received, the measured force): **its own**
   :class:`~triplex.sensors.monitor.SensorMonitor` on those words (plane 1: the mid value of
   three, the mean of the two left after an isolation, or the one left, ``SIMPLEX``), its
   processor's :class:`~triplex.loop.identification.OnlineIdentifier` and the gain words it
   sends to the voting node (the controller faults act on those words; the processor checks
   what it sent, below).
3. :meth:`Channel.command` (the voted frame from the node): its controller (HDC with the voted
   gains, CDC, G3, its own band-pass filters) and its 12-bit DAC: the command word it sends to
   the servo lanes.

The same class runs one channel (``ids=(c,)``, in a process of its own) or several stacked on
an axis (``ids=(0, 1, 2)``, the batched engine): every array is ``(B, len(ids), ...)`` and the
library parts inside run on a batch of ``B * len(ids)`` rows, run-major. Every operation is
row-wise, so channel ``c`` of run ``b`` gives the same bits in either layout.

**One monitor for three identical ones.** Stacked channels receive the same three sensor words
in every frame unless an ``asymmetric`` fault makes the senders' words differ per receiver (an
omission reads ``0x000`` for every receiver). Their monitors are then the same computation on
the same inputs, so a stacked :class:`Channel` evaluates it once per run and gives the result to
each channel (``share_monitor``, on by default when no ``asymmetric`` fault is in the batch),
and checks every frame that the words are indeed identical. The processors' identification and
the controllers then see the same inputs too (the monitor's value, the measured force, the voted
gains) under the same hold (every flag is the shared monitor's or the voted frame's), so they run
once per run as well (checked every frame: the holds are equal); only what the processors send
(the controller and compute faults) and their own checks of it stay per channel. The process
engine, where every channel runs its own monitor, identification and controller, gives the same
bits (``tests/test_engines.py``).

**Fail-passive** (per channel): once the channel's monitor cannot vouch for ``Delta`` (a second
sensor fault it detects but cannot locate, status ``FAILED``, or all three pairs alarming for
``failsafe_after``, e.g. two sensors failing at once), the channel commands zero
force from then on. With two channels fail-passive the servo lanes' mid value is zero: the
actuator holds ``U = 0`` and the elastomeric mount isolates passively.

**Fail-silent gain output** (per processor, :mod:`triplex.processors.output_check`): before
it sends its gain words the processor checks the gains they code against the loop it designed
for (the small-gain ratio ``sup_w |Delta G| / |1 + G_0|`` above ``plausibility_limit``: gains
that might destabilise it) and their change since the frame before against the change its
identification's law gives at the plant it measured (``identified_limit``), then reads back
every word it sent (after the controller faults:
its own output) against the word it intended: a word that differs (``wrap_frames``, one frame)
or, with the wrap-around off, one stuck while the intended one moves (``stuck_frames``,
``stuck_lsb``). A processor that fails any check withholds its gain frame from that frame on
(latched until :meth:`Channel.reset`). The node sees exactly an omission (``0x000`` words,
marked missing, ``ChannelReport.gain_withheld``) and isolates it by omission after its
persistence; with two processors withheld, the third runs alone (``SIMPLEX``). So an offset,
a bit flip or a stuck word is located by the processor that makes it, whatever the other two
do; a ``compute`` fault (the identification's result corrupted before the words are formed)
sends what it intends and is located by the plausibility check only when it is large enough,
else by the node's comparison while three processors are in service.

**Adaptation hold**: anything the planes flag (an alarm of a pair of sensors still in use, the
node's miscompare of a channel it has not isolated, the lane monitor's miscompare) freezes the
processor's adaptation for ``identify_hold``: a fault transient in the demodulation window would
send the gains the wrong way. A gain frame that did not arrive holds nothing: the node never
votes a missing word, so it cannot reach the loop (a channel that is down also stops its sensor
and command words, which their own planes flag). Holding on it only froze the gains where the
loop needed them: processor 2's ``compute`` fault, then processor 3 stuck at 1.395 s in a
+2.36 g manoeuvre ramped from 1.354 s (337 N) withheld its frame, the hold lasted until 1.82 s
and isolation 1 s after the isolation was 38.7 dB (the controller matrix's one silent run of
5625; ``python benchmarks/hold_release.py --claim two-fail-operative-controller --rows 15``:
silent at every release from 0.4 to 1 s before, operative now).

The hold ends at the first update after that whose ``Delta`` window is the second steady one
in a row (:data:`IDENTIFY_MAX_MISFIT`, :data:`IDENTIFY_STEADY_UPDATES`), and at that update a
branch adapts only on a harmonic well above the window's misfit (:data:`IDENTIFY_MIN_SIGNAL`):
a transient can outlast the fixed hold (the isolator mode rings for about 1 s after two
hardovers). Every processor, flagged or not, adapts only on a steady window: a manoeuvre's
transient sends the gains the wrong way as a fault's does (fault-free, a +2.53 g ramp at 203 N
drove the gain words to their rails, and a ``compute`` fault at a rail is invisible to the
processor's identified-plant check: the controller matrix's one explicit run on issue 19's
code; ``python benchmarks/manoeuvre_gains.py --row 24 --cell stuck,compute,2``). The cost: the
adaptation starts at the first steady window (frame 878 in ``tests/test_health.py``'s run, not
692).

**No unbounded hold.** A flag's hold, the fixed one and the wait for steady windows in a row, ends
``identify_release`` (0.4 s) after the last flag whatever the windows (``k - last flag >=
identify_release / dt`` frames, exact in frames); from then on the processor adapts as a fault-free
one does, on its next steady window: a flag that never confirms cannot freeze the adaptation, and
every flag also counts toward its unit's isolation (:mod:`triplex.health`). So, whatever the pattern
of bursts of one unit: bursts at most ``health.window`` (2 s) apart isolate the unit at the third
(planes 2 and 3; its flags then hold nothing), after which the adaptation is held at most
``identify_release``; bursts further apart each hold it at most ``identify_release`` (0.4 s), so it
is free to adapt (on its steady windows, as fault-free) at least 80 % of the time between them, and
each burst is one transient shorter than its plane's confirmation, like a single glitch. In plane 1
a pair alarm names two sensors: a
sensor is located when its two pairs' events (3 within the window, each pair at least one) come
while the third pair has none (:class:`~triplex.health.PairEventLocator`, eq. 11 over the
window) and isolated at the monitor's next update; until then its bursts are masked by the
mid value. Claims ``intermittent-*`` search the patterns (2-50 bursts, 5 ms to 0.5 s apart).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from faults import FaultInjector
from triplex._arrays import BoolArray, FloatArray, IntArray
from triplex.errors import ConfigError, DimensionError
from triplex.health import PairEventLocator
from triplex.loop.closed_loop import identification_config
from triplex.loop.control import DiscreteController, solve_hdc_gains
from triplex.loop.identification import OnlineIdentifier
from triplex.processors.output_check import GainOutputCheck, IdentifiedPlant, small_gain_bound
from triplex.processors.parity import isolate
from triplex.quantizer import Quantizer
from triplex.sensors.analytical import AnalyticalModel
from triplex.sensors.monitor import SensorMonitor, SensorStatus
from triplex.system._channel_kernels import (
    adapt_rows,
    after_identification,
    after_monitor,
    flag_events,
)
from triplex.system.agreement import agree
from triplex.system.config import SystemConfig, servo_response
from triplex.system.warmup import warm_up
from triplex.system.words import OMITTED, GainCodec, flagged_in_service

__all__ = [
    "IDENTIFY_MAX_MISFIT",
    "IDENTIFY_MIN_SIGNAL",
    "IDENTIFY_STEADY_UPDATES",
    "Channel",
    "ChannelReport",
]

IDENTIFY_MAX_MISFIT = 0.05
"""Every processor adapts only on a steady ``Delta`` window, and one whose adaptation a flag has
held resumes only on such windows: the fit's misfit at most 5 % of the largest harmonic
(:attr:`~triplex.loop.identification.IdentificationConfig.max_misfit`, applied to every row; before
issue 19's last change to the held rows only). Fault-free from 0.6 s (the earliest a hold can end:
first faults from 0.35 s plus ``identify_hold``) the misfit is the sensors' noise: at most 0.0077
over 12 steady disturbances drawn as the claims draw them, up to 0.0508 during a manoeuvre's ramp
(242 N, 1.9 g), which is no offset either and leaks into the phasors too (``python
benchmarks/misfit.py --disturbances 12``).
Two hardovers within one confirmation window (measured when the current check took the flows' 10 ms;
its own 2.5 ms now makes the kick four times smaller,
``ServovalveConfig.current_confirmation_time``) ring the isolator mode (8-12 Hz, about 300 N of
``F_t`` at 200 N), which one period of ``omega_b`` does not tell from an offset plus ``omega_b``:
the misfit is 0.19-0.55 at 200 N and under 0.05 only 0.9 s later. Adapting on it when the fixed hold
ended ran the ``2 omega_b`` gain to its rail and left 17.6-20.2 dB 1 s after the second shutdown at
200 N (``isolation_db_recovered``); held, 41.7-49.7 dB."""

IDENTIFY_MIN_SIGNAL = 5.0
"""At every update (before issue 19's last change: at the one that ends a hold), a branch adapts
only if its harmonic of ``Delta`` is at least 5 times the window's misfit (RMS;
:attr:`~triplex.loop.identification.IdentificationConfig.min_signal`). A harmonic the
disturbance does not excite demodulates to the transient's leak: after two hardovers at
448 N with no second harmonic, ``|Delta_2|`` was 1.9-2.4 times the misfit on the windows that
passed :data:`IDENTIFY_MAX_MISFIT`, and updates on them ran the ``2 omega_b`` gain from -56e3
to its rail (-7.1e5) in 0.9 s; an excited harmonic is tens of times the steady misfit (at most
0.0077 of the largest harmonic)."""

IDENTIFY_STEADY_UPDATES = 2
"""A held processor resumes adapting only on the second steady window in a row
(:data:`IDENTIFY_MAX_MISFIT`), 2 updates = 93 ms: after two lanes shut down, the one-lane
loop's isolator mode (about 10 Hz, near ``omega_b / 2``) rings for about 1 s with a period of
two windows, so the misfit alternates (0.04-0.05 and 0.09-0.39 at 448 N): the first steady
window (the old rule) was half a ring period, its ``omega_b`` phasor twice the steady one, and
the gains moved 35 % off (20.2 dB 1 s after the second shutdown; 43.9 dB with this rule and
:data:`IDENTIFY_MIN_SIGNAL`). Three in a row held the adaptation so long that an identification
held before it had converged (a first fault at 0.37 s) was still below 40 dB 1 s later."""


class ChannelReport(NamedTuple):
    """What a channel reports of one frame to the recorders (arrays ``(B, len(ids), ...)``).

    These are observations of the channel's state for metrics and traces, not data the other
    channels see.
    """

    pair_alarm: BoolArray
    """The channel's monitor: pairs (1,2), (2,3), (3,1) alarming (B, n, 3)."""
    sensor_flag: BoolArray
    """Sensors singled out by exactly the two pairs containing them (eq. 11), isolated by
    the analytical check (from its isolation on: its detection), or proven two-faced by the
    agreement in this frame (B, n, 3)."""
    sensor_isolated: BoolArray
    """Sensors the channel's monitor has isolated (latched) (B, n, 3)."""
    sensor_status: IntArray
    """:class:`~triplex.sensors.monitor.SensorStatus` of the channel's monitor (B, n)."""
    failsafe: BoolArray
    """The channel has gone fail-passive (B, n)."""
    gain_withheld: BoolArray
    """The processor withholds its gain frame: its intended gains implausible, a sent word not
    the intended one, or stuck while its identifier moves (latched) (B, n); the node receives
    an omission."""
    sender_proven: BoolArray
    """Senders 1-3 the channel's agreement proved two-faced in this frame (they signed two
    different sensor words for it: :mod:`triplex.system.agreement`) (B, n, 3)."""

    @staticmethod
    def fields() -> tuple[tuple[str, int], ...]:
        """``(name, values per channel)`` in order (a flat int8 layout for byte transport)."""
        return (
            ("pair_alarm", 3),
            ("sensor_flag", 3),
            ("sensor_isolated", 3),
            ("sensor_status", 1),
            ("failsafe", 1),
            ("gain_withheld", 1),
            ("sender_proven", 3),
        )

    def pack(self) -> np.ndarray:
        """The report as ``int8`` ``(B, n, 12)``."""
        shape = self.failsafe.shape
        cols = [np.asarray(getattr(self, f)).reshape(*shape, w) for f, w in self.fields()]
        return np.concatenate(cols, axis=-1).astype(np.int8)

    @classmethod
    def unpack(cls, packed: np.ndarray) -> ChannelReport:
        """Inverse of :meth:`pack`."""
        out: dict[str, np.ndarray] = {}
        i = 0
        for f, w in cls.fields():
            part = packed[..., i : i + w]
            i += w
            if f == "sensor_status":
                out[f] = part[..., 0].astype(np.int64)
            elif w == 1:
                out[f] = part[..., 0].astype(np.bool_)
            else:
                out[f] = part.astype(np.bool_)
        return cls(**out)


class Channel:
    """The channels ``ids`` (0-based) of a batch of ``batch`` runs; see the module docstring."""

    def __init__(
        self,
        system: SystemConfig,
        batch: int,
        injector: FaultInjector,
        ids: Sequence[int] = (0, 1, 2),
        share_monitor: bool | None = None,
    ) -> None:
        warm_up()  # compiled kernels loaded now, not in the first frame
        self.system = system
        self.ids = tuple(int(c) for c in ids)
        self.batch = batch
        n = len(self.ids)
        self.n = n
        rows = batch * n
        cfg = system.loop
        cc = cfg.controller
        self.dt = cc.dt
        self._injector = injector
        cv = cfg.converters
        self._adc = Quantizer(cv.adc_bits, cv.adc_full_scale)
        self._dac = Quantizer(cv.dac_bits, cv.dac_full_scale)
        self._noise_std = cfg.sensors.noise_std
        actuator = servo_response(system.servo)
        design = solve_hdc_gains(cfg, actuator)
        self.codec = GainCodec(design.gains, span=system.gain_span, bits=system.gain_bits)
        self.n_branches = len(cc.harmonics)
        self.n_words = 2 * self.n_branches
        plant = cfg.plant
        self._model = AnalyticalModel(
            plant.k_p, plant.c_p, plant.measurement_filter_hz, system.servo.tau,
            system.servo.tau_fast, self.dt,
        )  # fmt: skip
        self._monitor = SensorMonitor(system.monitor, self._model)
        # plane 1's analytical check: the command the servo followed over the frame before (the
        # controller's, after the DAC, before fail-passive zeroes it) and the lane monitor's flag
        self._applied = np.zeros(rows)
        self._servo_flag = np.zeros(batch, dtype=np.bool_)
        if share_monitor is None:
            share_monitor = n > 1 and not any(f.kind == "asymmetric" for f in injector.faults)
        elif share_monitor and any(f.kind == "asymmetric" for f in injector.faults):
            raise ConfigError(
                "share_monitor: an asymmetric fault gives each receiver its own words"
            )
        self.share_monitor = bool(share_monitor)
        mon_rows = batch if self.share_monitor else rows
        # plane 1's intermittent-fault accounting: eq. 11 over the health window
        self._pairs = PairEventLocator(system.health, self.dt, mon_rows)
        self._located = np.zeros((mon_rows, 3), dtype=np.bool_)
        self._ctrl = DiscreteController(cc)
        self._ident: OnlineIdentifier | None = None
        # identification and controller once per run where the monitor is (see the docstring)
        loop_rows = batch if self.share_monitor else rows
        if system.identify:
            icfg = system.identification or identification_config(
                cfg, actuator, max_misfit=IDENTIFY_MAX_MISFIT, min_signal=IDENTIFY_MIN_SIGNAL
            )
            self._ident = OnlineIdentifier(icfg)
            self._ident.reset(
                loop_rows,
                k_op=np.tile(design.k_op, (loop_rows, 1)),
                c_op=np.tile(design.c_op, (loop_rows, 1)),
            )
        self._design = design
        self._xc = self._ctrl.initial_state(loop_rows)
        self._own = np.broadcast_to(design.gains, (rows, self.n_branches, 2)).copy()
        self._k0 = np.zeros(rows, dtype=np.int64)  # the frame each row (re)started at
        self._hold_until = np.zeros(rows)
        self._await_steady = np.zeros(rows, dtype=np.bool_)  # held: resume on steady windows
        self._steady_run = np.zeros(rows, dtype=np.int64)  # steady updates in a row, while held
        self._event = np.zeros(rows, dtype=np.bool_)  # flagged in the frame before
        self._last_event = np.full(rows, -(2**40), dtype=np.int64)  # frame of the last flag
        self._release_frames = round(system.identify_release / self.dt)
        self._failsafe = np.zeros(rows, dtype=np.bool_)
        self._invalid_for = np.zeros(rows, dtype=np.int64)
        self._failsafe_steps = max(1, round(system.failsafe_after / self.dt))
        self._selected = np.zeros(rows)
        self._pair_in_use_alarm = np.zeros(rows, dtype=np.bool_)
        # plane 2's own checks of the gain words it sends (fail-silent processor)
        self._check = GainOutputCheck(
            rows,
            self.n_words,
            bits=system.gain_bits,
            stuck_frames=system.stuck_frames,
            stuck_lsb=system.stuck_lsb,
            wrap_frames=system.wrap_frames,
            bound=small_gain_bound(cfg, design.gains, self.codec.decode, actuator),
            limit=system.plausibility_limit,
            plant=None if self._ident is None else IdentifiedPlant(
                self._ident.config.secondary_path, np.asarray(cc.omegas),
                self._ident.config.min_excitation, self._ident.config.mu,
                self._ident.config.leakage, design.gains, self.codec.encode, self.codec.decode,
                system.gain_bits,
            ),
            plant_limit=system.identified_limit,
        )  # fmt: skip
        self._voted_words = self.codec.encode(self._own).reshape(rows, self.n_words)
        # the identifier's E_n, D_n (rows, n), whether it updated, the rows it let adapt
        self._phasors: tuple[Any, Any, bool, BoolArray] | None = None

    @property
    def _withheld(self) -> BoolArray:
        """Rows whose processor withholds its gain frame (latched) (rows,)."""
        return self._check.withheld

    def reset(self, mask: BoolArray, k: int) -> None:
        """Restart the runs in ``mask`` (B,) from frame ``k`` on, as at the start: every
        sensor re-admitted, the design gains, the controller at rest, the identification
        starting again ``identify_after`` after ``k``; the other runs go on."""
        m = np.asarray(mask, dtype=np.bool_)
        if m.shape != (self.batch,):
            raise DimensionError(f"mask: expected shape ({self.batch},), got {m.shape}")
        rows = np.repeat(m, self.n)
        loop = m if self.share_monitor else rows  # the monitor's, identification's rows
        self._monitor.reset(loop)
        self._pairs.reset(loop)
        self._located[loop] = False
        if self._ident is not None:
            d = self._design
            self._ident.reset(mask=loop, k_op=d.k_op, c_op=d.c_op)
        self._xc = self._ctrl.reset(self._xc, loop)
        self._own[rows] = self._design.gains
        self._k0[rows] = k
        self._hold_until[rows] = 0.0
        self._await_steady[rows] = False
        self._steady_run[rows] = 0
        self._event[rows] = False
        self._last_event[rows] = -(2**40)
        self._failsafe[rows] = False
        self._invalid_for[rows] = 0
        self._selected[rows] = 0.0
        self._pair_in_use_alarm[rows] = False
        self._applied[rows] = 0.0
        self._servo_flag[m] = False
        self._check.reset(rows)
        self._voted_words[rows] = self.codec.encode(self._design.gains).reshape(-1)

    # -- phase 1 ----------------------------------------------------------------------------
    def sense(self, k: int, delta: FloatArray, noise: FloatArray, fault_noise: FloatArray,
              servo_flag: BoolArray) -> IntArray:  # fmt: skip
        """Sensor words ``(B, n, 3)`` this frame: what channel ``ids[i]`` sends to receivers
        1-3. ``delta`` (B,), ``noise`` and ``fault_noise`` (B, n) the channels' sensor draws,
        ``servo_flag`` (B,) the lane monitor's miscompare in the previous frame."""
        tk = k * self.dt
        # The previous frame's flags (own monitor, node; lane monitor as it arrives now).
        self._servo_flag = np.ascontiguousarray(servo_flag, dtype=np.bool_)
        flag_events(
            0, self.batch * self.n, self.n, k, self.dt, self.system.identify_hold, self._event,
            self._servo_flag, self._hold_until, self._await_steady, self._steady_run,
            self._last_event,
        )  # fmt: skip
        lanes = delta[:, None] + self._noise_std * noise
        lanes = self._injector.sensor(tk, lanes, fault_noise, channels=self.ids)
        self.readings = lanes  # (B, n): kept for the traces (TraceRecorder), never read here
        own = self._adc.encode(lanes)  # (B, n)
        words = np.repeat(own[:, :, None], 3, axis=2)
        return self._injector.asymmetric(tk, words, bits=self._adc.bits, channels=self.ids)

    def pair_statistic(self) -> FloatArray:
        """``(B, n, 3)``: each channel's monitor's GLR statistic of pairs (1,2), (2,3), (3,1)
        over its threshold in the frame just processed (for the traces: computed on request, so
        a run without traces does not pay for it)."""
        b, n = self.batch, self.n
        return np.repeat(self._statistic, self._rep, axis=0).reshape(b, n, 3)

    # -- phase 2 ----------------------------------------------------------------------------
    def process(
        self,
        k: int,
        received: IntArray,
        f_meas: FloatArray,
        copies: tuple[IntArray, BoolArray] | None = None,
    ) -> tuple[IntArray, ChannelReport]:
        """Gain words ``(B, n_words, n)`` this frame, from the sensor words ``received``
        ``(B, n, 3)`` (receiver ``ids[i]``'s words from senders 1-3) and ``f_meas`` (B,).

        ``copies``: with the agreement on (``SystemConfig.agreement``), the signed copies each
        receiver holds after the relay, ``(B, n, 3, 3)`` (receiver, sender, addressee) and
        their validity (:func:`~triplex.system.agreement.agree`); the agreed words replace
        ``received`` and a sender proven two-faced is isolated by the monitor."""
        b, n = self.batch, self.n
        tk = k * self.dt
        proven = np.zeros((b, n, 3), dtype=np.bool_)
        if copies is not None:
            ag = agree(*copies)
            received, proven = ag.words, ag.proven
        mon, rep = self._monitor_step(received, f_meas, proven)
        selected = np.repeat(mon.selected, rep)
        pa = np.repeat(mon.pair_alarm, rep, axis=0)
        iso_s = np.repeat(mon.isolated, rep, axis=0)
        status = np.repeat(mon.status, rep)
        self._selected = selected
        # the pairs in use that alarm (their adaptation hold); fail-passive once the monitor
        # cannot vouch for Delta (see the module docstring)
        after_monitor(
            0, b * n, rep, int(SensorStatus.FAILED), self._failsafe_steps, mon.pair_alarm,
            mon.isolated, mon.status, mon.valid, self._pair_in_use_alarm, self._invalid_for,
            self._failsafe,
        )  # fmt: skip
        if self._ident is not None and tk >= self.system.identify_after:
            self._adapt(k, f_meas, selected)
        intended = self._intended(tk)  # (B, n_words, n)
        words = self._injector.controller(
            tk, intended, bits=self.system.gain_bits, channels=self.ids
        )
        self._check_gain_output(intended, words, self._injector.omitting(tk, channels=self.ids))
        words = np.where(self._withheld.reshape(b, n)[:, None, :], OMITTED, words)
        report = ChannelReport(
            pair_alarm=pa.reshape(b, n, 3),
            sensor_flag=(
                np.asarray(isolate(pa))
                | np.repeat(mon.isolated_by_model, rep, axis=0)
                | proven.reshape(b * n, 3)
            ).reshape(b, n, 3),
            sensor_isolated=iso_s.reshape(b, n, 3),
            sensor_status=status.reshape(b, n),
            failsafe=self._failsafe.reshape(b, n).copy(),
            gain_withheld=self._withheld.reshape(b, n).copy(),
            sender_proven=proven,
        )
        return words, report

    def _monitor_step(
        self, received: IntArray, f_meas: FloatArray, proven: BoolArray
    ) -> tuple[Any, int]:
        """Plane 1 in each channel (or once for all, ``share_monitor``): the monitor's result
        and how many channels each of its rows stands for; then the pair events' locator,
        whose located sensors the monitor isolates at its next update."""
        b, n = self.batch, self.n
        if self.share_monitor:
            if not np.array_equal(received, np.broadcast_to(received[:, :1], received.shape)):
                raise RuntimeError(
                    "internal error: share_monitor with receivers whose sensor words differ"
                )
            applied = self._applied.reshape(b, n)
            if not np.array_equal(applied, np.broadcast_to(applied[:, :1], applied.shape)):
                raise RuntimeError(
                    "internal error: share_monitor with channels whose commands differ"
                )
            mon = self._monitor.update(
                self._adc.decode(received[:, 0]), f_meas, applied[:, 0], self._servo_flag,
                proven[:, 0] | self._located,
            )  # fmt: skip
            rep = n
        else:
            mon = self._monitor.update(
                self._adc.decode(received.reshape(b * n, 3)), np.repeat(f_meas, n),
                self._applied, np.repeat(self._servo_flag, n),
                proven.reshape(b * n, 3) | self._located,
            )  # fmt: skip
            rep = 1
        self._statistic, self._rep = mon.pair_statistic, rep  # for pair_statistic()
        own_in_use = ~(mon.isolated | np.roll(mon.isolated, -1, axis=1))
        self._located = self._pairs.update(mon.pair_alarm, own_in_use)
        return mon, rep

    def _adapt(self, k: int, f_meas: FloatArray, selected: FloatArray) -> None:
        """The processors' identification for this frame, under the adaptation hold (the
        module docstring): the gains they will code, and what the plausibility check needs."""
        assert self._ident is not None
        n = self.n
        rows = self.batch * n
        adapt, only = np.empty(rows, dtype=np.bool_), np.empty(rows, dtype=np.bool_)
        # past the hold, not fail-passive, started identify_after ago (rows restarted by
        # reset(): the same arithmetic as a fresh row's); no unbounded hold: identify_release
        # after the last flag a held row no longer waits (a flag that never confirms cannot
        # freeze it); a held row adapts only on the last of IDENTIFY_STEADY_UPDATES steady
        # windows in a row (the identifier judges this update's window, the count the ones
        # before it)
        adapt_rows(
            0, rows, k, self.dt, self.system.identify_after, self._release_frames,
            IDENTIFY_STEADY_UPDATES - 1, self._hold_until, self._failsafe, self._k0,
            self._last_event, self._await_steady, self._steady_run, adapt, only,
        )  # fmt: skip
        # every row adapts only on a steady window (a manoeuvre's transient, not only a
        # fault's, sends the gains the wrong way); a held row also needs the ones before it
        if self.share_monitor:
            # the three processors of a run identify the same plant from the same inputs
            # under the same hold (every flag is the shared monitor's or the voted frame's)
            if not np.array_equal(adapt.reshape(-1, n), np.repeat(adapt[::n, None], n, axis=1)):
                raise RuntimeError("internal error: shared identification with holds that differ")
            r = self._ident.update(f_meas, selected[::n], adapt[::n], np.ones(self.batch, bool))
        else:
            r = self._ident.update(np.repeat(f_meas, n), selected, adapt, np.ones_like(only))
        rep = n if self.share_monitor else 1
        if r.updated:  # the hold is over once the identifier adapted on a steady window
            after_identification(
                0, rows, rep, np.ascontiguousarray(r.misfit_ratio, dtype=np.float64),
                self._ident.config.max_misfit, only, adapt, self._steady_run, self._await_steady,
            )  # fmt: skip
        self._own = np.repeat(np.stack([r.k_op, r.c_op], axis=-1), rep, axis=0)
        # the rows the identifier really adapted: those it let adapt that passed its
        # steady-window gate (a held row on an unsteady window keeps its gains, and the
        # plausibility check must expect no change there, or a healthy processor withholds)
        self._phasors = (
            np.repeat(r.ft_phasor, rep, axis=0), np.repeat(r.delta_phasor, rep, axis=0),
            r.updated, np.repeat(r.allowed, rep, axis=0),
        )  # fmt: skip

    def _intended(self, tk: float) -> IntArray:
        """The gain words ``(B, n_words, n)`` the processors intend: their identification's
        gains (after a ``compute`` fault corrupts them inside the processor) coded as words."""
        b, n = self.batch, self.n
        own = self._own.reshape(b, n, self.n_branches, 2).transpose(0, 2, 3, 1)
        own = self._injector.compute(tk, own, self._design.gains, channels=self.ids)
        gains = own.transpose(0, 3, 1, 2).reshape(b * n, self.n_branches, 2)
        return self.codec.encode(gains).reshape(b, n, self.n_words).transpose(0, 2, 1)

    def _check_gain_output(self, intended: IntArray, sent: IntArray, omitted: BoolArray) -> None:
        """Plane 2's own checks (:mod:`triplex.processors.output_check`) of the gain words
        ``(B, n_words, n)``: the intended words' plausibility before they are sent, then the
        words sent read back against them (a frame an ``omission`` keeps off the bus, ``omitted``
        (B, n), is skipped); latches the rows that withhold their frame."""
        rows = self.batch * self.n
        meant = intended.transpose(0, 2, 1).reshape(rows, self.n_words)
        self._check.plausible(meant)
        if self._phasors is None:
            self._check.identified(meant, self._voted_words, None, None)
        else:
            self._check.identified(meant, self._voted_words, *self._phasors)
        now = sent.transpose(0, 2, 1).reshape(rows, self.n_words)
        self._check.read_back(meant, now, np.asarray(omitted).reshape(rows))

    # -- phase 3 ----------------------------------------------------------------------------
    def command(self, k: int, voted: IntArray) -> IntArray:
        """Command words ``(B, n)`` from the node's frame ``voted`` ``(B, n_words + 1)``: the
        voted gain words, then the node's status word."""
        b, n = self.batch, self.n
        gains = self.codec.decode(voted[:, : self.n_words].reshape(b, self.n_branches, 2))
        self._voted_words = np.repeat(voted[:, : self.n_words], n, axis=0)
        flagged = flagged_in_service(voted[:, self.n_words]).any(axis=1)
        if self.share_monitor:  # one controller per run: the same state, inputs and gains
            self._xc, one = self._ctrl.step(self._xc, self._selected[::n], gains)
            command = np.repeat(one, n)
        else:
            self._xc, command = self._ctrl.step(
                self._xc, self._selected, np.repeat(gains, n, axis=0)
            )
        self._applied = self._dac.decode(self._dac.encode(command))
        command = np.where(self._failsafe, 0.0, command)
        self._event = self._pair_in_use_alarm | np.repeat(flagged, n)
        return self._dac.encode(command.reshape(b, n))
