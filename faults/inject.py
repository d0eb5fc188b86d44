"""Apply faults at the ports where they enter, batched over runs.

:class:`FaultInjector` compiles a list of :class:`~faults.model.Fault` for a batch of ``B`` runs
(every time and size broadcast to ``(B,)``) and offers one method per port, each called by the
part of the system that owns the port:

- :meth:`FaultInjector.sensor` on a channel's displacement readings before its ADC;
- :meth:`FaultInjector.asymmetric` on the sensor words a channel sends, per receiver;
- :meth:`FaultInjector.controller` on the 12-bit gain words a processor sends;
- :meth:`FaultInjector.compute` on the gains a processor's identification computed, before its
  words are formed (the ``compute`` controller fault);
- :meth:`FaultInjector.actuator` giving the servo lanes' fault arrays for this step;
- :meth:`FaultInjector.silent` and :meth:`FaultInjector.garbled`: the channel faults (a killed
  or hung channel sends nothing; a garbled frame fails its CRC), as masks over runs and channels.

Every port method takes ``channels``, the channel indices (0-based) of the columns it is given:
``(0, 1, 2)`` when the three channels are stacked in one process, ``(c,)`` in channel ``c``'s own
process. This package imports nothing from :mod:`triplex` (triplex imports it).

The faults are laid out as a table of plain arrays at construction (:attr:`FaultInjector.table`:
kind and channel codes, times ``(n, B)``, parameters ``(n, 3, B)``) and each port is one compiled
step over runs ``lo..hi-1`` (:mod:`faults._inject_kernels` lists their arguments), so that a
frame kernel can call the same steps inside its time loop; each method here checks its input,
copies it and calls its step in place. The only state is what a fault itself remembers (the value
a ``stuck`` sensor or word froze at: :attr:`~FaultInjector.held`,
:attr:`~FaultInjector.held_words`, :attr:`~FaultInjector.caught`). Random draws (the ``noise``
kind) are not made here: the caller passes standard normal draws from each run's own stream, so
a run gives the same numbers alone or in a batch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ._inject_kernels import (
    KIND_CODE,
    N_PARAMS,
    active_rows,
    actuator_step,
    asymmetric_step,
    compute_step,
    controller_step,
    garbled_step,
    omitting_step,
    sensor_step,
    silent_step,
    warm_up,
)
from .model import Fault, FaultError

__all__ = ["ALL_CHANNELS", "CompiledFault", "FaultInjector", "LaneFaultArrays"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

ALL_CHANNELS = (0, 1, 2)
"""The three channels stacked in one array (the batched engine)."""


class LaneFaultArrays(NamedTuple):
    """The servo lanes' faults at one step, each ``(B, 3)`` (the fields of the servovalve's
    ``LaneFaults``)."""

    hardover: IntArray
    drift_rate: FloatArray
    loss_of_command: BoolArray
    open_coil: BoolArray
    loss_of_supply: BoolArray


@dataclass(frozen=True)
class CompiledFault:
    """A fault with every time and parameter as an array over the batch, shape ``(B,)``.

    In a :class:`FaultInjector` the arrays are rows of its table (views): writing into them
    (as :meth:`FaultInjector.schedule` does) moves the fault for the compiled ports too.
    """

    plane: str
    channel: int  # 0-based
    kind: str
    at: FloatArray
    until: FloatArray
    params: dict[str, FloatArray]
    label: str
    every: FloatArray | None = None
    width: FloatArray | None = None

    def active(self, t: float) -> BoolArray:
        """Runs in which the fault is present at time ``t`` (within a burst, for a burst
        fault: :class:`~faults.model.Fault`)."""
        at, until = _c(self.at, np.float64), _c(self.until, np.float64)
        burst = self.every is not None and self.width is not None
        every = _c(self.every, np.float64) if burst else at
        width = _c(self.width, np.float64) if burst else at
        out = np.empty(at.shape, dtype=np.bool_)
        active_rows(float(t), at, until, burst, every, width, out)
        return out


def _c(a: object, dtype: type) -> np.ndarray[Any, Any]:
    """``a`` as a C-contiguous, writable array of ``dtype`` (the type the compiled steps were
    loaded for: no other specialisation is compiled in a frame)."""
    x: np.ndarray[Any, Any] = np.ascontiguousarray(a, dtype=dtype)
    return x if x.flags.writeable else x.copy()


def _broadcast(a: np.ndarray, batch: int, name: str, label: str) -> FloatArray:
    try:
        return np.broadcast_to(np.asarray(a, dtype=np.float64), (batch,)).copy()
    except ValueError as e:
        raise FaultError(
            f"{label}: {name} has shape {np.shape(a)}; expected a scalar or shape ({batch},)"
        ) from e


class FaultInjector:
    """The faults of one batch of runs, ready to be applied step by step.

    The faults are laid out as a table of arrays (:mod:`faults._inject_kernels` lists them;
    :attr:`table` is the tuple the compiled steps take) and each port is one compiled step
    over the runs; the methods check their input, copy it and call the step on the copy.
    """

    def __init__(self, faults: Sequence[Fault], batch: int) -> None:
        if batch < 1:
            raise FaultError(f"batch: expected >= 1 run, got {batch}")
        self.batch = batch
        checked: list[tuple[Fault, dict[str, FloatArray]]] = []
        for f in faults:
            if not isinstance(f, Fault):
                raise FaultError(f"faults: expected Fault objects, got {type(f).__name__}")
            until = np.inf if f.until is None else f.until
            arrays = {"at": _broadcast(f.at, batch, "at", f.label)}
            arrays["until"] = _broadcast(np.asarray(until), batch, "until", f.label)
            for k, v in f.params.items():
                arrays[f"param {k}"] = _broadcast(v, batch, k, f.label)
            if f.every is not None:
                arrays["every"] = _broadcast(f.every, batch, "every", f.label)
            if f.width is not None:
                arrays["width"] = _broadcast(f.width, batch, "width", f.label)
            checked.append((f, arrays))
        n = len(checked)
        self.kind = np.array([KIND_CODE[f.plane, f.kind] for f, _ in checked], dtype=np.int64)
        """``(n,)`` int64: each fault's kind code (:data:`faults._inject_kernels.KIND_CODE`)."""
        self.channel = np.array([f.channel - 1 for f, _ in checked], dtype=np.int64)
        self.at = np.zeros((n, batch))
        self.until = np.zeros((n, batch))
        self.burst = np.array([f.every is not None and f.width is not None for f, _ in checked],
                              dtype=np.bool_)  # fmt: skip
        self.every = np.zeros((n, batch))
        self.width = np.zeros((n, batch))
        self.params = np.zeros((n, N_PARAMS, batch))
        compiled: list[CompiledFault] = []
        for i, (f, arrays) in enumerate(checked):
            for name in ("at", "until", "every", "width"):
                if name in arrays:
                    getattr(self, name)[i] = arrays[name]
            for j, k in enumerate(f.params):
                self.params[i, j] = arrays[f"param {k}"]
            compiled.append(
                CompiledFault(
                    plane=f.plane,
                    channel=f.channel - 1,
                    kind=f.kind,
                    at=self.at[i],
                    until=self.until[i],
                    params={k: self.params[i, j] for j, k in enumerate(f.params)},
                    label=f.label,
                    every=self.every[i] if "every" in arrays else None,
                    width=self.width[i] if "width" in arrays else None,
                )
            )
        self.faults: tuple[CompiledFault, ...] = tuple(compiled)
        self.table = (self.kind, self.channel, self.at, self.until, self.burst, self.every,
                      self.width, self.params)  # fmt: skip
        """The table in the compiled steps' order: ``kind, channel, at, until, burst, every,
        width, params`` (the masks take all but ``params``)."""
        self.held = np.zeros((n, batch))
        """``(n, B)`` float64: what a stuck sensor froze at (state of the sensor step)."""
        self.caught = np.zeros((n, batch), dtype=np.bool_)
        """``(n, B)`` bool: the stuck fault has been active (its value is frozen)."""
        self.held_words = np.zeros((n, batch, 0))
        """``(n, B, W)`` float64: the words a stuck processor froze at (W words each:
        :meth:`prepare_words`)."""
        self._word_shape: tuple[int, ...] | None = None
        self._stuck_words = any(f.kind == "stuck" for f in self.faults if f.plane == "controller")
        self._ports_of: dict[tuple[str, tuple[int, ...]], tuple[IntArray, bool]] = {}
        warm_up()

    def reset(self) -> None:
        """Forget what stuck faults froze at."""
        self.held[:] = 0.0
        self.held_words[:] = 0.0
        self.caught[:] = False

    def schedule(self, i: int, at: float, until: float | None = None) -> None:
        """Move fault ``i``'s onset to ``at`` (and its end to ``until``, None: permanent) in every
        run, while the runs go on: a stateful test decides when to inject (the fault was given
        with its onset at infinity). Only the batched engine's injector is here; the process
        engine's channels hold their own copies."""
        if not 0 <= i < len(self.faults):
            raise FaultError(f"schedule: fault index expected 0..{len(self.faults) - 1}, got {i}")
        f = self.faults[i]
        if f.kind in ("kill", "hang") and until is not None:
            raise FaultError(f"schedule: {f.label}: until is not allowed: the process stays down")
        f.at[:] = at
        f.until[:] = np.inf if until is None else until

    def of_plane(self, plane: str) -> tuple[CompiledFault, ...]:
        """The compiled faults of one plane, in the order given."""
        return tuple(f for f in self.faults if f.plane == plane)

    def prepare_words(self, shape: tuple[int, ...]) -> FloatArray:
        """:attr:`held_words` for gain words ``(B, *shape, m)``, ``W = prod(shape)`` per
        processor: kept while the shape stays, zeros (a stuck processor's words forgotten) when
        it changes. :meth:`controller` calls it; a frame kernel calls it once before its loop."""
        shape = tuple(shape)
        if shape != self._word_shape:
            shape = tuple(int(s) for s in shape)
            w = math.prod(shape)
            self.held_words = np.zeros((len(self.faults), self.batch, w))
            self._word_shape = shape
        return self.held_words

    def _ports(self, port: str, channels: Sequence[int]) -> tuple[IntArray, bool]:
        """``channels`` as the int64 array the steps take, and whether a fault of ``port``
        (``sensor``, ``asymmetric``, ``controller``, ``compute``, ``omitting``, ``silent``,
        ``garbled``) acts on one of them (else the port returns its input)."""
        try:
            got = self._ports_of.get((port, channels))  # type: ignore[arg-type]
        except TypeError:  # channels not hashable (a list)
            got = None
        if got is None:
            key = tuple(int(c) for c in channels)
            plane, kinds = _PORTS[port]
            used = any(
                f.plane == plane and f.channel in key and (kinds is None or f.kind in kinds)
                for f in self.faults
            )
            got = (np.array(key, dtype=np.int64), used)
            if isinstance(channels, tuple):
                self._ports_of[port, channels] = got
        return got

    def _columns(self, name: str, shape: tuple[int, ...], channels: IntArray, axis: int) -> None:
        """A port's input must have the batch first and a column for each channel given."""
        if len(shape) <= axis or shape[0] != self.batch or shape[axis] < len(channels):
            raise FaultError(
                f"{name} has shape {shape}; expected ({self.batch}, ...) with "
                f"{len(channels)} channel(s) on axis {axis}"
            )

    def sensor(
        self,
        t: float,
        readings: FloatArray,
        noise: FloatArray | None = None,
        channels: Sequence[int] = ALL_CHANNELS,
    ) -> FloatArray:
        """Readings ``(B, len(channels))`` (m) with the sensor faults present at ``t`` applied.

        ``noise`` (same shape) are standard normal draws for the ``noise`` kind (required only
        if such a fault is present).
        """
        chans, used = self._ports("sensor", channels)
        if not used:
            return np.array(readings, dtype=np.float64, order="C")
        x = np.array(readings, dtype=np.float64, order="C")
        if x.ndim != 2:
            raise FaultError(f"readings has shape {x.shape}; expected ({self.batch}, m)")
        self._columns("readings", x.shape, chans, 1)
        has_noise = noise is not None
        z = _c(noise, np.float64) if has_noise else x
        if has_noise:
            self._columns("noise", z.shape, chans, 1)
        i = sensor_step(0, self.batch, float(t), *self.table, self.held, self.caught, x, z,
                        has_noise, chans, x)  # fmt: skip
        if i >= 0:
            raise FaultError(f"{self.faults[i].label}: the noise kind needs standard normal draws")
        return x

    def asymmetric(
        self, t: float, words: IntArray, *, bits: int = 12, channels: Sequence[int] = ALL_CHANNELS
    ) -> IntArray:
        """Sensor words ``(B, len(channels), 3)`` as each channel sends them to receivers 1-3,
        with the ``asymmetric`` sensor faults at ``t`` applied (``to1..to3`` LSB, saturating)."""
        chans, used = self._ports("asymmetric", channels)
        if not used:
            return np.array(words, dtype=np.int64, order="C")
        w = np.array(words, dtype=np.int64, order="C")
        if w.ndim != 3 or w.shape[2] != 3:
            raise FaultError(f"words has shape {w.shape}; expected ({self.batch}, m, 3)")
        self._columns("words", w.shape, chans, 1)
        asymmetric_step(0, self.batch, float(t), *self.table, int(2**bits - 1), w, chans, w)
        return w

    def controller(
        self, t: float, words: IntArray, *, bits: int = 12, channels: Sequence[int] = ALL_CHANNELS
    ) -> IntArray:
        """12-bit words ``(B, ..., len(channels))`` as sent, with the controller faults at ``t``.

        A fault acts on every word its processor sends (the middle axes, e.g. one word per
        gain).
        """
        chans, used = self._ports("controller", channels)
        if not used:
            return np.array(words, dtype=np.int64, order="C")
        w = np.array(words, dtype=np.int64, order="C")
        if w.ndim < 2:
            raise FaultError(f"words has shape {w.shape}; expected ({self.batch}, ..., m)")
        self._columns("words", w.shape, chans, w.ndim - 1)
        held = self.held_words
        if self._stuck_words:
            held = self.prepare_words(w.shape[1:-1])
        flat = w.reshape(self.batch, math.prod(w.shape[1:-1]), w.shape[-1])
        controller_step(0, self.batch, float(t), *self.table, int(2**bits - 1), held,
                        self.caught, flat, chans, flat)  # fmt: skip
        return w

    def compute(
        self,
        t: float,
        gains: FloatArray,
        design: FloatArray,
        channels: Sequence[int] = ALL_CHANNELS,
    ) -> FloatArray:
        """Gains ``(B, n, 2, len(channels))`` as the processors' identification computed them,
        with the ``compute`` faults at ``t``: every gain ``g`` of the channel becomes ``g + size
        |g_design|`` (``design`` (n, 2), the design gains).

        Why additive in units of the design gain: the gain words code ``g / g_design - 1``
        (:class:`triplex.system.words.GainCodec`), so a size is the same shift of every word,
        ``size / span`` of the full scale, whatever the gain has adapted to; and the same size
        means the same error in each gain, the unit the plausibility check and the voter's
        threshold are read in. A multiplicative error ``g (1 + e)`` is the same fault within the
        few per cent the identification moves the gains (``size = -e`` for the negative
        design gains).
        """
        ref = np.abs(np.asarray(design, dtype=np.float64))[None, :, :]
        chans, used = self._ports("compute", channels)
        if not used:
            return np.array(gains, dtype=np.float64, order="C")
        g = np.array(gains, dtype=np.float64, order="C")
        if g.ndim < 2:
            raise FaultError(f"gains has shape {g.shape}; expected ({self.batch}, ..., m)")
        self._columns("gains", g.shape, chans, g.ndim - 1)
        ref_k = ref[0]
        if ref_k.shape != g.shape[1:-1]:
            try:
                ref_k = _c(np.broadcast_to(ref_k, g.shape[1:-1]), np.float64)
            except ValueError as e:
                raise FaultError(
                    f"design has shape {ref.shape[1:]}; expected {g.shape[1:-1]}"
                ) from e
        ref_k = ref_k.reshape(-1)
        flat = g.reshape(self.batch, math.prod(g.shape[1:-1]), g.shape[-1])
        compute_step(0, self.batch, float(t), *self.table, flat, ref_k, chans, flat)
        return g

    def _mask(self, port: str, t: float, channels: Sequence[int]) -> BoolArray:
        out = np.zeros((self.batch, len(channels)), dtype=np.bool_)
        chans, used = self._ports(port, channels)
        if used:
            _MASKS[port](0, self.batch, float(t), *self.table[:7], chans, out)
        return out

    def omitting(self, t: float, channels: Sequence[int] = ALL_CHANNELS) -> BoolArray:
        """Processors ``(B, len(channels))`` whose controller ``omission`` is active at ``t``:
        their gain frame does not arrive (the bus knows it; the words read ``0x000``)."""
        return self._mask("omitting", t, channels)

    def silent(self, t: float, channels: Sequence[int] = ALL_CHANNELS) -> BoolArray:
        """Channels ``(B, len(channels))`` that are down at ``t`` (``kill`` or ``hang`` begun):
        they send nothing from then on."""
        return self._mask("silent", t, channels)

    def garbled(self, t: float, channels: Sequence[int] = ALL_CHANNELS) -> BoolArray:
        """Channels ``(B, len(channels))`` whose frames are garbled at ``t``."""
        return self._mask("garbled", t, channels)

    def actuator(self, t: float) -> LaneFaultArrays:
        """The servo lanes' faults present at ``t`` (the fields of the servovalve's
        ``LaneFaults``).

        A ``drift`` fault gives its rate (mA/s) while active; the servovalve integrates it into
        the lane's coil current.
        """
        b = self.batch
        hardover = np.zeros((b, 3), dtype=np.int64)
        drift = np.zeros((b, 3))
        flags = [np.zeros((b, 3), dtype=np.bool_) for _ in range(3)]
        if self._ports("actuator", ALL_CHANNELS)[1]:
            actuator_step(0, b, float(t), *self.table, hardover, drift, *flags)
        return LaneFaultArrays(hardover, drift, *flags)


_PORTS: dict[str, tuple[str, tuple[str, ...] | None]] = {
    "sensor": ("sensor", ("bias", "zero", "stuck", "drift", "noise", "intermittent")),
    "asymmetric": ("sensor", ("asymmetric",)),
    "controller": ("controller", ("offset", "stuck", "bitflip", "omission")),
    "compute": ("controller", ("compute",)),
    "omitting": ("controller", ("omission",)),
    "silent": ("channel", ("kill", "hang")),
    "garbled": ("channel", ("garble",)),
    "actuator": ("actuator", None),
}
"""Each port's plane and the kinds that act on it (None: all)."""

_MASKS = {"omitting": omitting_step, "silent": silent_step, "garbled": garbled_step}
