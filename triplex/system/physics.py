"""The physics around the three channels: the plant, the triplex servovalve and the noise streams.

Per controller frame ``k`` the physics is read once (:meth:`Physics.sense`: the displacement
``Delta`` every sensor sees, each sensor's noise draw, the measured transmitted force and the
lane monitor's flag of the previous frame) and advanced once (:meth:`Physics.actuate`: the
servovalve with the three command words, then the plant of eq. 1-2 integrated exactly on the
servovalve's substeps, ``U`` and ``F_d`` held over each substep).

The actuator faults of :mod:`faults` act on the servo lanes here. A lane whose own channel's
command word did not arrive (the channel is down, or the frame failed its CRC) has no command for
that frame: its amplifier input goes to zero (the ``loss_of_command`` state: the lane's
electronics still close their loop on the actuator output, driving it to zero against the other
two), so the lane monitor shuts a lane that keeps missing down like any other failed lane, within
its confirmation time (its command wrap-around sees the zero input whenever the mid-value command
exceeds ``command_threshold``, whatever the demand). (A de-energised coil, ``open_coil``, would
be the other choice; it is latent at the reference operating point, ``tests/test_system.py``, so a
dead channel's lane would stay in service unseen.) The lanes' select takes only the words that
arrived (:func:`~triplex.actuators.servovalve.select_arrived`: of three the mid value, of two
their mean, of one that one), so the last channel drives the actuator alone.

Noise: every run has its own generator, a child of ``numpy.random.SeedSequence(seed)`` (or of
the run's own ``SeedSequence``, e.g. a campaign's ``SeedSequence(entropy, spawn_key=(case, run))``)
(``spawn(2)[0]`` for the sensors' noise, ``spawn(2)[1]`` for the draws of the ``noise`` fault
kind), drawn in time blocks of one call per run: the same numbers alone or in any batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

import triplex.system._physics_kernels as pk
from faults import FaultInjector, LaneFaultArrays
from triplex._arrays import BoolArray, FloatArray, IntArray, as_words
from triplex.actuators.servovalve import (
    LaneFaults,
    ServovalveOutput,
    ServovalveState,
    TriplexServovalve,
)
from triplex.errors import ConfigError, DimensionError
from triplex.health import EventCounter
from triplex.loop.closed_loop import Disturbance
from triplex.loop.config import LoopConfig
from triplex.loop.plant import N_STATES, continuous_matrices, zoh_matrices
from triplex.quantizer import Quantizer
from triplex.rare.signature import SignatureTilt
from triplex.rare.tilt import Tilt
from triplex.system.config import SystemConfig
from triplex.system.warmup import warm_up

Seed = int | np.random.SeedSequence
"""A run's seed: an integer, or its own :class:`numpy.random.SeedSequence`."""

__all__ = ["Physics", "PhysicsReport", "plant_substep"]


class PhysicsReport(NamedTuple):
    """What the physics shows at the start of frame ``k`` (each array over runs)."""

    delta: FloatArray
    """Relative displacement ``Delta`` (B,) (m), what every displacement sensor measures."""
    noise: FloatArray
    """Standard normal draws of the three sensors' noise (B, 3)."""
    fault_noise: FloatArray
    """Standard normal draws for the ``noise`` fault kind (B, 3)."""
    f_t: FloatArray
    """Transmitted force ``F_t`` (B,) (N)."""
    f_meas: FloatArray
    """``F_t`` after the 300 Hz measurement filter (B,) (N): what the processors identify on."""
    servo_flag: BoolArray
    """The lane monitor miscompared in the previous frame (B,): it freezes the adaptation."""


_INPUT_DTYPES = tuple(
    np.dtype(t) for t in (np.int64, np.bool_, np.int64, np.float64, np.bool_, np.bool_, np.bool_)
)
"""dtypes of :meth:`Physics.actuate`'s inputs the compiled step takes as they are (command
words, missing, then the lane faults' fields)."""


def _children(seed: Seed) -> list[np.random.SeedSequence]:
    """The two child seed sequences of a run (sensor noise, fault noise).

    ``seed`` is an integer (``SeedSequence(seed)``) or a :class:`numpy.random.SeedSequence`,
    e.g. ``SeedSequence(entropy, spawn_key=(case, run))`` of a campaign; it is copied first, so
    spawning never changes the caller's object and a restart gets the same children again.
    """
    if isinstance(seed, np.random.SeedSequence):
        root = np.random.SeedSequence(
            seed.entropy, spawn_key=seed.spawn_key, pool_size=seed.pool_size
        )
    else:
        root = np.random.SeedSequence(int(seed))
    return root.spawn(2)


class _Streams:
    """Per-run standard normal streams, drawn in time blocks (one generator per run).

    Each run's block is drawn straight into its row of a buffer kept from block to block
    (``out=``: no stacking, no new pages), ``(B, block, width)``; the block shrinks for large
    batches so that a buffer stays near 32 MiB. The values do not depend on the block size: a
    generator fills element after element.
    """

    def __init__(
        self,
        seeds: Sequence[Seed],
        width: int,
        block: int = 512,
        fault_draws: bool = True,
        tilt: Tilt | SignatureTilt | None = None,
    ) -> None:
        self.seeds = tuple(seeds)
        # importance sampling (triplex.rare): the sensors' draws tilted, each run by its own
        # component of the mixture (the fault noise never)
        self.tilt = tilt
        self.component = None if tilt is None else tilt.prepare(self.seeds)
        self.fault_draws = fault_draws  # False: no fault needs draws, the fault stream is zero
        kids = [_children(s) for s in self.seeds]
        self._gens = [np.random.default_rng(k[0]) for k in kids]
        self._fault_gens = [np.random.default_rng(k[1]) for k in kids]
        self.width = width
        b = max(1, len(self.seeds))
        self.block = max(16, min(block, (1 << 22) // (b * width)))
        if tilt is not None and tilt.whole_run:  # a tilt of whole intervals: the run in one block
            self.block = max(self.block, tilt.steps)
        self._k0 = 0
        self._n = 0  # valid steps in the buffers
        self._buf = np.zeros((len(seeds), self.block, width))
        # the fault stream's buffer only if a fault draws from it (zeros otherwise)
        self._fbuf = np.zeros((len(seeds), self.block if fault_draws else 1, width))
        self._fzero = np.zeros((len(seeds), width))

    def draw(self, k: int) -> tuple[FloatArray, FloatArray]:
        """Sensor-noise and fault-noise draws ``(B, width)`` for step ``k`` (k increasing)."""
        i = k - self._k0
        if i >= self._n:
            self._k0 = k
            i = 0
            n = self.block
            shape = (n, self.width)
            # One call per run and block: setup cost, not a loop over runs per time step.
            for b, g in enumerate(self._gens):
                g.standard_normal(shape, out=self._buf[b])
            if self.tilt is not None:
                self.tilt.apply_block(self._buf, k, n, self.component)  # type: ignore[arg-type]
            if self.fault_draws:  # its own generators: the other draws do not depend on it
                for b, fg in enumerate(self._fault_gens):
                    fg.standard_normal(shape, out=self._fbuf[b])
            self._n = n
        fault = np.ascontiguousarray(self._fbuf[:, i]) if self.fault_draws else self._fzero
        return np.ascontiguousarray(self._buf[:, i]), fault

    def restart(self, mask: BoolArray, k: int) -> None:
        """Restart the streams of the runs in ``mask`` so that step ``k`` gets their first
        draws (a loop over the restarted runs: set-up, as building the generators is)."""
        if self.tilt is not None and np.any(mask):
            raise ConfigError("tilt: a run under importance sampling cannot be restarted")
        i = k - self._k0
        for b in np.flatnonzero(mask):
            kids = _children(self.seeds[b])
            self._gens[b] = np.random.default_rng(kids[0])
            self._fault_gens[b] = np.random.default_rng(kids[1])
            n = self._n - i
            if 0 <= i and n > 0:
                self._buf[b, i : self._n] = self._gens[b].standard_normal((n, self.width))
                if self.fault_draws:
                    self._fbuf[b, i : self._n] = self._fault_gens[b].standard_normal(
                        (n, self.width)
                    )


def plant_substep(cfg: LoopConfig, h: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Exact ZOH matrices of the plant over one substep ``h`` with ``U`` an external input.

    The plant's own actuator state (index 4) is frozen (zero row): the physics writes the
    servovalve's force there before each substep, so the other states integrate with ``U``
    held exactly. Returns ``(Phi_h, Gamma_d, C)``: ``x+ = Phi_h x + F_d Gamma_d``, ``y = C x``.
    """
    a, b, c = continuous_matrices(cfg.plant)
    a = a.copy()
    a[4, :] = 0.0
    phi, gam = zoh_matrices(a, b[:, 1:2], h)
    return phi, np.asarray(gam[:, 0]), c


class Physics:
    """The plant, the servovalve and the noise streams of ``len(seeds)`` runs."""

    def __init__(
        self,
        system: SystemConfig,
        seeds: Sequence[Seed],
        disturbance: Disturbance | Sequence[Disturbance],
        injector: FaultInjector,
        n_steps: int,
        which: IntArray | None = None,
        tilt: Tilt | SignatureTilt | None = None,
    ) -> None:
        warm_up()  # compiled kernels loaded now, not in the first frame
        cfg = system.loop
        self.system = system
        self.batch = len(seeds)
        self.dt = cfg.controller.dt
        self.substeps = system.servo.substeps
        h = self.dt / self.substeps
        self._phi, self._gam, self._c = (np.ascontiguousarray(a) for a in plant_substep(cfg, h))
        self._servo = TriplexServovalve(system.servo)
        self._dac = Quantizer(cfg.converters.dac_bits, cfg.converters.dac_full_scale)
        # the fault-noise stream is drawn only if a fault needs it (the noise kind)
        if tilt is not None and (tilt.width != 3 or tilt.steps > n_steps):
            raise ConfigError(
                f"tilt: expected the three sensors' noise (width 3) within the run's {n_steps} "
                f"frames, got width {tilt.width} up to frame {tilt.steps}"
            )
        self._streams = _Streams(
            seeds, 3, fault_draws=any(f.kind == "noise" for f in injector.faults), tilt=tilt
        )
        self._injector = injector
        t = np.arange(n_steps, dtype=np.float64) * self.dt
        self.t = t
        t_sub = t[:, None] + (np.arange(self.substeps) + 0.5) * h
        # one table of F_d per distinct disturbance (G, T, m); ``which`` (B,) picks each run's
        dists = [disturbance] if isinstance(disturbance, Disturbance) else list(disturbance)
        self._fd = np.stack([d.force(t_sub, cfg.plant.m_r) for d in dists])
        self._which = np.zeros(self.batch, dtype=np.int64) if which is None else np.asarray(which)
        self._which = np.ascontiguousarray(self._which, dtype=np.int64)
        self.x: FloatArray = np.zeros((self.batch, N_STATES))
        self.servo_state: ServovalveState = self._servo.initial_state(self.batch)
        self._lane_events = EventCounter(system.health, self.dt, self.batch)
        self._flag = np.zeros(self.batch, dtype=np.bool_)
        self._next = 0  # the next frame
        # the compiled steps loaded now, not in the first frame (no rows: nothing changes)
        par = self.batch > pk.PARALLEL_ROWS  # chunks of runs on every core (the same bits)
        self._sense_kernel: Any = pk.sense_par if par else pk.sense_step
        self._actuate_kernel: Any = pk.actuate_par if par else pk.actuate_step
        b, z3 = self.batch, np.zeros((self.batch, 3), dtype=np.bool_)
        self._sense_kernel(0, 0, self.x, self._c, np.empty((b, self._c.shape[0])))
        pk.words_in_range(np.zeros((b, 3), dtype=np.int64), self._dac.max_word)
        self._actuate(0, 0, np.zeros((b, 3), np.int64), z3, np.zeros((b, 3), np.int64),
                      np.zeros((b, 3)), z3, z3, z3)  # fmt: skip

    def reset(self, mask: BoolArray) -> None:
        """Restart the runs in ``mask`` (B,) at the next frame: plant at rest, servovalve at rest
        with three lanes, their noise streams from their first draw; the others go on."""
        m = np.asarray(mask, dtype=np.bool_)
        if m.shape != (self.batch,):
            raise DimensionError(f"mask: expected shape ({self.batch},), got {m.shape}")
        self.x[m] = 0.0
        # in place (the compiled step's state arrays), as TriplexServovalve.reset would
        fresh = self._servo.initial_state(self.batch)
        for arr, new in zip(self.servo_state[:-1], fresh[:-1], strict=True):
            arr[m] = new[m]
        self._lane_events.reset(m)
        self._flag = self._flag & ~m
        self._streams.restart(m, self._next)

    def sense(self, k: int) -> PhysicsReport:
        """The signals of frame ``k`` (call once per frame, ``k`` increasing)."""
        self._next = k + 1
        y = np.empty((self.batch, self._c.shape[0]))  # delta, delta', f_t, f_t filt., u, x_r, x_f
        self._sense_kernel(0, self.batch, self.x, self._c, y)  # y = C x (compiled)
        noise, fnoise = self._streams.draw(k)
        return PhysicsReport(
            delta=y[:, 0],
            noise=noise,
            fault_noise=fnoise,
            f_t=y[:, 2],
            f_meas=y[:, 3],
            servo_flag=self._flag,
        )

    def decode_commands(self, words: IntArray) -> FloatArray:
        """The lane commands (N) of the three command words ``(B, 3)`` (the channels' DACs)."""
        return self._dac.decode(words)

    def actuate(self, k: int, command_words: IntArray, missing: BoolArray) -> ServovalveOutput:
        """Drive the servovalve with the command words ``(B, 3)`` (``missing`` ``(B, 3)``: words
        that did not arrive, already read as ``0x000``) and advance the plant one frame."""
        lane = self._injector.actuator(float(self.t[k]))
        b = self.batch
        args: tuple[np.ndarray, ...] = (command_words, missing, *lane)
        fast = all(
            type(a) is np.ndarray and a.shape == (b, 3) and a.dtype == t and a.flags.c_contiguous
            for a, t in zip(args, _INPUT_DTYPES, strict=True)
        ) and pk.words_in_range(command_words, self._dac.max_word)
        if not fast:  # the checks (and conversions) of the classes' own paths, their errors
            args = self._checked(command_words, missing, lane)
        return self._actuate(b, k, *args)

    def _checked(
        self, command_words: IntArray, missing: BoolArray, lane: LaneFaultArrays
    ) -> tuple[np.ndarray, ...]:
        """The inputs of :meth:`actuate` checked as the DAC, :class:`LaneFaults` and
        :meth:`TriplexServovalve.step` check them, as the compiled step's arrays."""
        faults = LaneFaults._checked(
            np.asarray(lane.hardover, dtype=np.int64),
            np.asarray(lane.drift_rate, dtype=np.float64),
            np.asarray(lane.loss_of_command | missing, dtype=np.bool_),
            np.asarray(lane.open_coil, dtype=np.bool_),
            np.asarray(lane.loss_of_supply, dtype=np.bool_),
            self.batch,
        )
        arrived = ~missing
        _, _, got = self._servo._check_inputs(
            self.servo_state, self.decode_commands(command_words), faults, arrived
        )
        assert got is not None  # arrived was given
        a = np.ascontiguousarray
        return (
            a(as_words(command_words, "words", self._dac.bits, runs=False)), a(~got),
            a(faults.hardover), a(faults.drift_rate), a(faults.loss_of_command),
            a(faults.open_coil), a(faults.loss_of_supply),
        )  # fmt: skip

    def _actuate(
        self, rows: int, k: int, words: IntArray, missing: BoolArray, hardover: IntArray,
        drift_rate: FloatArray, loss_of_command: BoolArray, open_coil: BoolArray,
        loss_of_supply: BoolArray,
    ) -> ServovalveOutput:  # fmt: skip
        """The compiled step on runs ``0..rows-1`` (all of them, or none to load it)."""
        b, st, sv, ev = self.batch, self.servo_state, self._servo, self._lane_events
        status = np.empty(b, dtype=np.int64)
        current, flow = np.empty((b, 3)), np.empty((b, 3))
        miscompare = np.empty((b, 3), dtype=np.bool_)
        y_sub = np.empty((b, self.substeps))
        flag = np.empty(b, dtype=np.bool_)
        # the servovalve (its select of the words that arrived, a missing word a loss of
        # command), the lane event count and the plant's substeps: one compiled step
        # (triplex.system._physics_kernels)
        self._actuate_kernel(
            0, rows, self.x, st.y, st.q, st.q_model, st.drift, st.active, st.miscompare_count,
            st.shut_down_at, ev.count, ev.since, ev.previous, ev.tripped, k, st.k, words,
            missing, hardover, drift_rate, loss_of_command, open_coil, loss_of_supply,
            self._dac.mid_word, self._dac.lsb, sv._gain3, sv._bias3, sv._par, ev.window,
            ev.config.events, ev.config.enabled, self._phi, self._gam, self._fd, self._which,
            status, current, flow, miscompare, y_sub, flag,
        )  # fmt: skip
        if rows == 0:
            return ServovalveOutput(st.y, st.active, st.shut_down_at, status, current, flow,
                                    miscompare, y_sub)  # fmt: skip
        self.servo_state = st._replace(k=st.k + 1)
        self._flag = flag
        return ServovalveOutput(
            y=st.y.copy(),
            active=st.active.copy(),
            shut_down_at=st.shut_down_at.copy(),
            status=status,
            current=current,
            flow=flow,
            miscompare=miscompare,
            y_substeps=y_sub,
        )
