"""The invariants checked at every step of every run (the stateful claims).

:class:`InvariantRecorder` is a :class:`~triplex.system.recorders.Recorder`: fed every frame, it
checks each run of the batch and keeps the first violation of each (its frame and what was
violated). The same recorder serves the batched claims search (every example of every claim is
checked at every step) and the hypothesis state machine (:mod:`triplex.testing.machine`).

The invariants, per run and frame:

- **isolation latches**: a sensor a channel's monitor has isolated stays isolated (unless the
  analytical check revises the comparison's verdict: a sensor outvoted by two agreeing faulty
  ones is re-admitted in the frame one or both of them are isolated, so never with no other
  sensor isolated); a processor
  the node has isolated stays isolated; a servo lane shut down stays down; a channel gone
  fail-passive stays so;
- **status consistent with what is isolated**: each channel's sensor monitor reports
  ``ALL_GOOD`` or ``DISAGREEMENT_UNRESOLVED`` with nothing isolated, ``ONE_ISOLATED`` (or
  ``FAILED``) with one, ``SIMPLEX`` (or ``FAILED``) with two, ``FAILED`` with three; the node
  reports ``DEGRADED`` or worse once a processor is isolated and never ``DEGRADED`` or
  ``SIMPLEX`` with none; the servo reports as many lanes down as are shut down (or ``FAILED``);
- **no isolated channel in the output**: the node's status word shows exactly the processors it
  has isolated (every channel reads it to know whom to trust), and a lane shut down in an
  earlier step carries no coil current (the step that trips it still ran with its current: the
  monitor samples at the end of the step).
"""

from __future__ import annotations

import numpy as np

from triplex.actuators.servovalve import ServoStatus
from triplex.processors.voting import VoterStatus
from triplex.sensors.monitor import SensorStatus
from triplex.system.recorders import Frame

__all__ = ["INVARIANTS", "InvariantRecorder"]

INVARIANTS = (
    "sensor isolation latches",
    "processor isolation latches",
    "servo shutdown latches",
    "fail-passive latches",
    "sensor status consistent with the sensors isolated",
    "voter status consistent with the processors isolated",
    "servo status consistent with the lanes shut down",
    "status word shows the processors isolated",
    "a lane shut down carries no current from the next step",
)
"""The invariants, by index (the ``code`` of a violation)."""

_SIMPLEX = getattr(SensorStatus, "SIMPLEX", None)


def _sensor_status_ok(status: np.ndarray, n_iso: np.ndarray) -> np.ndarray:
    s = SensorStatus
    failed = status == s.FAILED
    ok0 = (n_iso == 0) & ((status == s.ALL_GOOD) | (status == s.DISAGREEMENT_UNRESOLVED) | failed)
    ok1 = (n_iso == 1) & ((status == s.ONE_ISOLATED) | failed)
    ok2 = (n_iso == 2) & (failed | ((status == _SIMPLEX) if _SIMPLEX is not None else False))
    ok3 = (n_iso == 3) & failed
    return np.asarray(ok0 | ok1 | ok2 | ok3)


class InvariantRecorder:
    """First violation per run of :data:`INVARIANTS` over a batch of ``batch`` runs.

    ``first_at[b]`` is the first frame with a violation (-1: none), ``code[b]`` the index of the
    invariant violated there; :meth:`violation` says it in words.
    """

    def __init__(self, batch: int, dt: float = 5e-4) -> None:
        self.batch = batch
        self.dt = dt
        self.first_at = np.full(batch, -1, dtype=np.int64)
        self.code = np.full(batch, -1, dtype=np.int64)
        self._sensor_iso: np.ndarray | None = None
        self._node_iso = np.zeros((batch, 3), dtype=np.bool_)
        self._down = np.zeros((batch, 3), dtype=np.bool_)
        self._failsafe = np.zeros((batch, 3), dtype=np.bool_)

    def record(self, frame: Frame) -> None:
        ch, nd, sv = frame.channels, frame.node, frame.servo
        up = np.asarray(frame.up, dtype=np.bool_)  # (B, 3)
        s_iso = np.asarray(ch.sensor_isolated, dtype=np.bool_)  # (B, n, 3)
        if self._sensor_iso is None:
            self._sensor_iso = np.zeros_like(s_iso)
        down = ~np.asarray(sv.active, dtype=np.bool_)
        fs = np.asarray(ch.failsafe, dtype=np.bool_)
        n_iso = s_iso.sum(axis=2)
        node_n = nd.isolated.sum(axis=1)
        v = VoterStatus
        node_ok = np.where(
            node_n == 0,
            (nd.status != v.DEGRADED) & (nd.status != v.SIMPLEX),
            nd.status >= v.DEGRADED,
        )
        n_down = down.sum(axis=1)
        servo_ok = (sv.status == np.minimum(n_down, ServoStatus.FAILED)) | (
            sv.status == ServoStatus.FAILED
        )
        word = np.asarray(nd.frame[:, -1], dtype=np.int64)
        shown = ((word[:, None] >> (3 + np.arange(3))) & 1).astype(np.bool_)
        checks = (
            ((self._sensor_iso & ~s_iso).any(axis=2) & (n_iso == 0) & up).any(axis=1),
            (self._node_iso & ~nd.isolated).any(axis=1),
            (self._down & ~down).any(axis=1),
            (self._failsafe & ~fs & up).any(axis=1),
            (~_sensor_status_ok(np.asarray(ch.sensor_status), n_iso) & up).any(axis=1),
            ~node_ok,
            ~servo_ok,
            (shown != nd.isolated).any(axis=1),
            (self._down & (np.asarray(sv.current) != 0.0)).any(axis=1),
        )
        new = self.first_at < 0
        for code, bad in enumerate(checks):
            hit = new & np.asarray(bad, dtype=np.bool_)
            self.first_at[hit] = frame.k
            self.code[hit] = code
            new &= ~hit
        self._sensor_iso = s_iso.copy()
        self._node_iso = np.asarray(nd.isolated, dtype=np.bool_).copy()
        self._down = down
        self._failsafe = fs.copy()

    def violation(self, b: int) -> str | None:
        """Run ``b``'s first violation in words, None if there was none."""
        if self.first_at[b] < 0:
            return None
        return f"{INVARIANTS[int(self.code[b])]}: violated at t={self.first_at[b] * self.dt:.4f} s"
