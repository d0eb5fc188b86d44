"""Apply faults inside the step where they belong, batched over runs.

:class:`FaultInjector` compiles a list of :class:`~faults.model.Fault` for a batch of ``B`` runs
(every time and size broadcast to ``(B,)``) and offers one method per plane, each called by the
system inside its own step:

- :meth:`FaultInjector.sensor` on the displacement readings ``(B, 3)`` before the ADC;
- :meth:`FaultInjector.controller` on the 12-bit words ``(B, 3)`` a processor sends;
- :meth:`FaultInjector.actuator` giving the servo lanes' fault arrays for this step.

The only state is what a fault itself remembers (the value a ``stuck`` sensor or word froze at),
kept in plain arrays. Random draws (the ``noise`` kind) are not made here: the caller passes
standard normal draws from each run's own stream, so a run gives the same numbers alone or in a
batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from triplex._arrays import BoolArray, FloatArray, IntArray
from triplex.servovalve import LaneFaults

from .model import Fault, FaultError

__all__ = ["CompiledFault", "FaultInjector"]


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

    def active(self, t: float) -> BoolArray:
        """Runs in which the fault is present at time ``t``."""
        return np.asarray((t >= self.at) & (t < self.until), dtype=np.bool_)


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
                )
            )
        self.faults: tuple[CompiledFault, ...] = tuple(compiled)
        self.reset()

    def reset(self) -> None:
        """Forget what stuck faults froze at."""
        n = len(self.faults)
        self._held: dict[int, FloatArray] = {}
        self._caught = np.zeros((n, self.batch), dtype=np.bool_)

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

    def sensor(self, t: float, readings: FloatArray, noise: FloatArray | None = None) -> FloatArray:
        """Readings ``(B, 3)`` (m) with the sensor faults present at ``t`` applied.

        ``noise`` ``(B, 3)`` are standard normal draws for the ``noise`` kind (required only if
        such a fault is present).
        """
        x = np.array(readings, dtype=np.float64, copy=True)
        for i, f in enumerate(self.faults):
            if f.plane != "sensor":
                continue
            a = f.active(t)
            c = f.channel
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

    def controller(self, t: float, words: IntArray, *, bits: int = 12) -> IntArray:
        """12-bit words ``(B, ..., 3)`` as sent, with the controller faults at ``t`` applied.

        A fault acts on every word its processor sends (the middle axes, e.g. one word per
        gain).
        """
        w = np.array(words, dtype=np.int64, copy=True)
        top = 2**bits - 1
        extra = (1,) * (w.ndim - 2)
        for i, f in enumerate(self.faults):
            if f.plane != "controller":
                continue
            active = f.active(t)
            a = active.reshape(active.shape + extra)
            c = f.channel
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

    def actuator(self, t: float) -> LaneFaults:
        """The servo lanes' faults present at ``t``, as :class:`triplex.servovalve.LaneFaults`.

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
        return LaneFaults(hardover=hardover, drift_rate=drift, batch=b, **flags)


_LANE_FLAGS = ("loss_of_command", "open_coil", "loss_of_supply")
