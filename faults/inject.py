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

The only state is what a fault itself remembers (the value a ``stuck`` sensor or word froze at),
kept in plain arrays. Random draws (the ``noise`` kind) are not made here: the caller passes
standard normal draws from each run's own stream, so a run gives the same numbers alone or in a
batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .model import BURST_TOLERANCE, Fault, FaultError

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
    """A fault with every time and parameter as an array over the batch, shape ``(B,)``."""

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
        on = (t >= self.at) & (t < self.until)
        if self.every is not None and self.width is not None and on.any():
            with np.errstate(invalid="ignore"):
                since = np.where(on, t - self.at, 0.0)
                n = np.floor(since / self.every + BURST_TOLERANCE)
                on &= since - n * self.every < self.width - BURST_TOLERANCE
        return np.asarray(on, dtype=np.bool_)


def _broadcast(a: np.ndarray, batch: int, name: str, label: str) -> FloatArray:
    try:
        return np.broadcast_to(np.asarray(a, dtype=np.float64), (batch,)).copy()
    except ValueError as e:
        raise FaultError(
            f"{label}: {name} has shape {np.shape(a)}; expected a scalar or shape ({batch},)"
        ) from e


class FaultInjector:
    """The faults of one batch of runs, ready to be applied step by step."""

    def __init__(self, faults: Sequence[Fault], batch: int) -> None:
        if batch < 1:
            raise FaultError(f"batch: expected >= 1 run, got {batch}")
        self.batch = batch
        compiled: list[CompiledFault] = []
        for f in faults:
            if not isinstance(f, Fault):
                raise FaultError(f"faults: expected Fault objects, got {type(f).__name__}")
            until = np.inf if f.until is None else f.until
            compiled.append(
                CompiledFault(
                    plane=f.plane,
                    channel=f.channel - 1,
                    kind=f.kind,
                    at=_broadcast(f.at, batch, "at", f.label),
                    until=_broadcast(np.asarray(until), batch, "until", f.label),
                    params={k: _broadcast(v, batch, k, f.label) for k, v in f.params.items()},
                    label=f.label,
                    every=None if f.every is None else _broadcast(f.every, batch, "every", f.label),
                    width=None if f.width is None else _broadcast(f.width, batch, "width", f.label),
                )
            )
        self.faults: tuple[CompiledFault, ...] = tuple(compiled)
        self.reset()

    def reset(self) -> None:
        """Forget what stuck faults froze at."""
        n = len(self.faults)
        self._held: dict[int, FloatArray] = {}
        self._caught = np.zeros((n, self.batch), dtype=np.bool_)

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

    def _hold(self, i: int, active: BoolArray, current: FloatArray) -> FloatArray:
        """Value frozen at the first active step of fault ``i`` (per run; ``current`` may have
        trailing axes, e.g. one value per gain word)."""
        held = self._held.get(i)
        if held is None or held.shape != current.shape:
            held = np.zeros_like(current, dtype=np.float64)
        a = active.reshape(active.shape + (1,) * (current.ndim - 1))
        first = a & ~self._caught[i].reshape(a.shape)
        held = np.where(first, current, held)
        self._held[i] = held
        self._caught[i] |= active
        return np.asarray(held, dtype=np.float64)

    def _ports(
        self, plane: str, channels: Sequence[int], kinds: Sequence[str] | None = None
    ) -> list[tuple[int, CompiledFault, int]]:
        """``(index, fault, column)`` of the faults of ``plane`` on the given channels."""
        out = []
        for i, f in enumerate(self.faults):
            if f.plane == plane and f.channel in channels and (kinds is None or f.kind in kinds):
                out.append((i, f, list(channels).index(f.channel)))
        return out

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
        x = np.array(readings, dtype=np.float64, copy=True)
        for i, f, c in self._ports("sensor", channels):
            if f.kind == "asymmetric":
                continue  # on the words as sent: asymmetric()
            a = f.active(t)
            if f.kind == "bias":
                x[:, c] = np.where(a, x[:, c] + f.params["size"], x[:, c])
            elif f.kind == "zero":
                x[:, c] = np.where(a, 0.0, x[:, c])
            elif f.kind == "stuck":
                x[:, c] = np.where(a, self._hold(i, a, x[:, c]), x[:, c])
            elif f.kind == "drift":
                since = np.where(a, t - f.at, 0.0)
                x[:, c] = np.where(a, x[:, c] + f.params["rate"] * since, x[:, c])
            elif f.kind == "noise":
                if noise is None:
                    raise FaultError(f"{f.label}: the noise kind needs standard normal draws")
                x[:, c] = np.where(a, x[:, c] + f.params["std"] * noise[:, c], x[:, c])
            elif f.kind == "intermittent":
                since = np.where(a, t - f.at, 0.0)  # at may be inf (never) in some runs
                phase = np.mod(since, f.params["period"]) / f.params["period"]
                on = a & (phase < f.params["duty"])
                x[:, c] = np.where(on, x[:, c] + f.params["size"], x[:, c])
        return x

    def asymmetric(
        self, t: float, words: IntArray, *, bits: int = 12, channels: Sequence[int] = ALL_CHANNELS
    ) -> IntArray:
        """Sensor words ``(B, len(channels), 3)`` as each channel sends them to receivers 1-3,
        with the ``asymmetric`` sensor faults at ``t`` applied (``to1..to3`` LSB, saturating)."""
        w = np.array(words, dtype=np.int64, copy=True)
        top = 2**bits - 1
        for _, f, c in self._ports("sensor", channels, ("asymmetric",)):
            a = f.active(t)[:, None]
            off = np.stack([f.params[f"to{j}"] for j in (1, 2, 3)], axis=1).astype(np.int64)
            w[:, c, :] = np.where(a, np.clip(w[:, c, :] + off, 0, top), w[:, c, :])
        return w

    def controller(
        self, t: float, words: IntArray, *, bits: int = 12, channels: Sequence[int] = ALL_CHANNELS
    ) -> IntArray:
        """12-bit words ``(B, ..., len(channels))`` as sent, with the controller faults at ``t``.

        A fault acts on every word its processor sends (the middle axes, e.g. one word per
        gain).
        """
        w = np.array(words, dtype=np.int64, copy=True)
        top = 2**bits - 1
        extra = (1,) * (w.ndim - 2)
        for i, f, c in self._ports("controller", channels):
            active = f.active(t)
            a = active.reshape(active.shape + extra)
            col = w[..., c]
            if f.kind == "offset":
                size = f.params["size"].astype(np.int64).reshape(a.shape)
                w[..., c] = np.where(a, np.clip(col + size, 0, top), col)
            elif f.kind == "stuck":
                held = self._hold(i, active, col.astype(np.float64)).astype(np.int64)
                w[..., c] = np.where(a, held, col)
            elif f.kind == "bitflip":
                mask = np.left_shift(1, f.params["bit"].astype(np.int64)).reshape(a.shape)
                w[..., c] = np.where(a, np.bitwise_xor(col, mask), col)
            elif f.kind == "omission":
                w[..., c] = np.where(a, 0, col)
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
        g = np.array(gains, dtype=np.float64, copy=True)
        ref = np.abs(np.asarray(design, dtype=np.float64))[None, :, :]
        for _, f, c in self._ports("controller", channels, ("compute",)):
            a = f.active(t)[:, None, None]
            size = f.params["size"][:, None, None]
            g[..., c] = np.where(a, g[..., c] + size * ref, g[..., c])
        return g

    def omitting(self, t: float, channels: Sequence[int] = ALL_CHANNELS) -> BoolArray:
        """Processors ``(B, len(channels))`` whose controller ``omission`` is active at ``t``:
        their gain frame does not arrive (the bus knows it; the words read ``0x000``)."""
        out = np.zeros((self.batch, len(channels)), dtype=np.bool_)
        for _, f, c in self._ports("controller", channels, ("omission",)):
            out[:, c] |= f.active(t)
        return out

    def silent(self, t: float, channels: Sequence[int] = ALL_CHANNELS) -> BoolArray:
        """Channels ``(B, len(channels))`` that are down at ``t`` (``kill`` or ``hang`` begun):
        they send nothing from then on."""
        out = np.zeros((self.batch, len(channels)), dtype=np.bool_)
        for _, f, c in self._ports("channel", channels, ("kill", "hang")):
            out[:, c] |= t >= f.at
        return out

    def garbled(self, t: float, channels: Sequence[int] = ALL_CHANNELS) -> BoolArray:
        """Channels ``(B, len(channels))`` whose frames are garbled at ``t``."""
        out = np.zeros((self.batch, len(channels)), dtype=np.bool_)
        for _, f, c in self._ports("channel", channels, ("garble",)):
            out[:, c] |= f.active(t)
        return out

    def actuator(self, t: float) -> LaneFaultArrays:
        """The servo lanes' faults present at ``t`` (the fields of the servovalve's
        ``LaneFaults``).

        A ``drift`` fault gives its rate (mA/s) while active; the servovalve integrates it into
        the lane's coil current.
        """
        b = self.batch
        hardover = np.zeros((b, 3), dtype=np.int64)
        drift = np.zeros((b, 3))
        flags = {k: np.zeros((b, 3), dtype=np.bool_) for k in _LANE_FLAGS}
        for f in self.faults:
            if f.plane != "actuator":
                continue
            a = f.active(t)
            c = f.channel
            if f.kind == "hardover":
                pol = f.params["polarity"].astype(np.int64)
                hardover[:, c] = np.where(a, pol, hardover[:, c])
            elif f.kind == "drift":
                drift[:, c] = np.where(a, drift[:, c] + f.params["rate"], drift[:, c])
            else:
                flags[f.kind][:, c] |= a
        return LaneFaultArrays(hardover=hardover, drift_rate=drift, **flags)


_LANE_FLAGS = ("loss_of_command", "open_coil", "loss_of_supply")
