"""Compiled steps of :class:`~triplex.system.physics.Physics` (numba): its only implementation,
row by row (the same bits alone or in a batch; no ``fastmath``, the products summed in the
order of :func:`triplex._arrays.row_matmul`).

``sense_step(lo, hi, x, c, y)``: ``y = C x`` (eq. 1-2's outputs) for rows ``lo..hi-1``;
``x`` (B, n) float64 the plant state, ``c`` (p, n) float64, ``y`` (B, p) float64 out
(``delta, delta', f_t, f_t filtered, u, x_r, x_f``).

``sense_par`` and ``actuate_par`` take the same arguments and run chunks of rows of
``lo..hi-1`` in parallel (``prange``; the same bits: each row on its own): the Python class uses
them above :data:`PARALLEL_ROWS` runs.

``actuate_step(lo, hi, x, y, q, qm, drift, active, count, shut, ev_count, ev_since,
ev_previous, ev_tripped, k, servo_k, words, missing, hardover, drift_rate, loss_of_command,
open_coil, loss_of_supply, mid_word, lsb, lane_gain, lane_bias, par, window, events, enabled,
phi, gam, fd, which, status, current, flow, miscompare, y_sub, flag)``: one frame of
:meth:`Physics.actuate` for rows ``lo..hi-1``:

- plant state (in place): ``x`` (B, n) float64;
- servovalve state (in place, :mod:`triplex.actuators._servovalve_kernels`): ``y`` (B,),
  ``q`` (B, 3), ``qm`` (B,), ``drift`` (B, 3) float64, ``active`` (B, 3) bool, ``count``,
  ``shut`` (B, 3) int64;
- lane event counter (in place, :mod:`triplex._health_kernels`): ``ev_count``, ``ev_since``
  (B, 3) int64, ``ev_previous``, ``ev_tripped`` (B, 3) bool;
- ``k`` int: the frame (its row of the disturbance table); ``servo_k`` int: the servovalve's
  step index (the shutdown step it records);
- inputs: ``words`` (B, 3) int64 (the channels' command words, checked), ``missing`` (B, 3)
  bool (words that did not arrive), the fault injector's lane faults ``hardover`` (B, 3) int64,
  ``drift_rate`` (B, 3) float64, ``loss_of_command``, ``open_coil``, ``loss_of_supply``
  (B, 3) bool;
- parameters: the DAC's ``mid_word`` int and ``lsb`` float, the servovalve's ``lane_gain``,
  ``lane_bias`` (3,) float64 and ``par`` tuple
  (:func:`~triplex.actuators._servovalve_kernels.parameters`), the event counter's
  ``window``, ``events`` int and ``enabled`` bool, the plant substep's ``phi`` (n, n) and
  ``gam`` (n,) float64 (:func:`~triplex.system.physics.plant_substep`), the disturbance
  tables ``fd`` (G, T, substeps) float64 and each run's table ``which`` (B,) int64;
- outputs: ``status`` (B,) int64, ``current``, ``flow`` (B, 3) float64, ``miscompare``
  (B, 3) bool, ``y_sub`` (B, substeps) float64 (the servovalve's), ``flag`` (B,) bool (a lane
  miscompared: the next frame's ``servo_flag``).

Per row: the lane commands (the DACs' decode of the words; the select of the words that
arrived, :func:`~triplex.actuators.servovalve.select_arrived`), a missing word a loss of command
of its lane, the servovalve's sample, the lane event count (a lane tripped by it is shut down as
its confirmation would), and the plant over the servovalve's substeps (``x[4]`` the substep's
mean force, ``x+ = Phi_h x + F_d Gamma_d``).
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from triplex._health_kernels import _event_row
from triplex.actuators._servovalve_kernels import _servo_row

__all__ = [
    "PARALLEL_ROWS",
    "actuate_par",
    "actuate_step",
    "sense_par",
    "sense_step",
    "words_in_range",
]

_CHUNK = 64  # rows per parallel task
PARALLEL_ROWS = 2 * _CHUNK  # below this many rows one thread does it all (no launch cost)


@numba.njit(cache=True, nogil=True)
def sense_step(lo: int, hi: int, x: np.ndarray, c: np.ndarray, y: np.ndarray) -> None:
    """``y = C x`` for rows ``lo..hi-1``, each sum in order ``j = 0..n-1``."""
    for r in range(lo, hi):
        for i in range(c.shape[0]):
            acc = 0.0
            for j in range(c.shape[1]):
                acc += x[r, j] * c[i, j]
            y[r, i] = acc


@numba.njit(cache=True, nogil=True, parallel=True)
def sense_par(lo: int, hi: int, x: np.ndarray, c: np.ndarray, y: np.ndarray) -> None:
    n_chunks = (hi - lo + _CHUNK - 1) // _CHUNK
    for i in numba.prange(n_chunks):
        sense_step(lo + i * _CHUNK, min(hi, lo + (i + 1) * _CHUNK), x, c, y)


@numba.njit(cache=True, nogil=True)
def words_in_range(words: np.ndarray, top: int) -> bool:
    """Every word of ``words`` (B, 3) int64 in ``0..top`` (the DAC's words)."""
    for r in range(words.shape[0]):
        for j in range(3):
            if words[r, j] < 0 or words[r, j] > top:
                return False
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _commands(r: int, words: np.ndarray, missing: np.ndarray, mid_word: int, lsb: float,
              cmd: np.ndarray) -> None:  # fmt: skip
    """Row ``r``'s lane commands (N) into ``cmd`` (3,): the DACs' values, or with a word
    missing the select of those that arrived (of two their mean, of one that one, of none 0)."""
    n = 0
    total = 0.0
    for j in range(3):
        cmd[j] = float(words[r, j] - mid_word) * lsb
        if not missing[r, j]:
            n += 1
        total += 0.0 if missing[r, j] else cmd[j]
    if n < 3:
        sel = 0.5 * total if n == 2 else (total if n == 1 else 0.0)
        for j in range(3):
            cmd[j] = sel


@numba.njit(cache=True, nogil=True, inline="always")
def _plant(r: int, x: np.ndarray, y_sub: np.ndarray, phi: np.ndarray, gam: np.ndarray,
           fd: np.ndarray, which: np.ndarray, k: int, xn: np.ndarray) -> None:  # fmt: skip
    """Row ``r`` of the plant over the servovalve's substeps (``xn`` (n,) scratch)."""
    n = x.shape[1]
    for s in range(y_sub.shape[1]):
        x[r, 4] = y_sub[r, s]
        f = fd[which[r], k, s]
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += x[r, j] * phi[i, j]
            xn[i] = acc + f * gam[i]
        for i in range(n):
            x[r, i] = xn[i]


@numba.njit(cache=True, nogil=True)
def actuate_step(
    lo: int, hi: int, x: np.ndarray, y: np.ndarray, q: np.ndarray, qm: np.ndarray,
    drift: np.ndarray, active: np.ndarray, count: np.ndarray, shut: np.ndarray,
    ev_count: np.ndarray, ev_since: np.ndarray, ev_previous: np.ndarray,
    ev_tripped: np.ndarray, k: int, servo_k: int, words: np.ndarray, missing: np.ndarray,
    hardover: np.ndarray, drift_rate: np.ndarray, loss_of_command: np.ndarray,
    open_coil: np.ndarray, loss_of_supply: np.ndarray, mid_word: int, lsb: float,
    lane_gain: np.ndarray, lane_bias: np.ndarray, par: tuple[Any, ...], window: int,
    events: int, enabled: bool, phi: np.ndarray, gam: np.ndarray, fd: np.ndarray,
    which: np.ndarray, status: np.ndarray, current: np.ndarray, flow: np.ndarray,
    miscompare: np.ndarray, y_sub: np.ndarray, flag: np.ndarray,
) -> None:  # fmt: skip
    """One frame of :meth:`Physics.actuate` for rows ``lo..hi-1`` (the module docstring)."""
    fs = np.empty((13, 3))
    bs = np.empty((5, 3), dtype=np.bool_)
    cmd = np.empty(3)
    loc = np.empty(3, dtype=np.bool_)
    trip = np.empty(3, dtype=np.bool_)
    xn = np.empty(x.shape[1])
    for r in range(lo, hi):
        _commands(r, words, missing, mid_word, lsb, cmd)
        for j in range(3):  # a lane whose own command word did not arrive has no command
            loc[j] = loss_of_command[r, j] or missing[r, j]
        _servo_row(
            r, y, q, qm, drift, active, count, shut, servo_k, cmd, hardover[r], drift_rate[r],
            loc, open_coil[r], loss_of_supply[r], lane_gain, lane_bias, par, status, current,
            flow, miscompare, y_sub, fs, bs,
        )  # fmt: skip
        # plane 3's intermittent-fault accounting (triplex.health): a lane whose miscompares
        # keep rising without confirming is shut down at its events-th event, as its
        # confirmation would (flow cut, coil de-energised, latched)
        if _event_row(r, ev_count, ev_since, ev_previous, ev_tripped, window, events, enabled,
                      miscompare[r], active[r], trip):  # fmt: skip
            n_active = 0
            for j in range(3):
                if trip[j]:
                    active[r, j] = False
                    shut[r, j] = servo_k
                    q[r, j] = 0.0
                    count[r, j] = 0
                if not active[r, j]:
                    current[r, j] = 0.0
                n_active += int(active[r, j])
            status[r] = 3 - n_active
        flag[r] = miscompare[r, 0] or miscompare[r, 1] or miscompare[r, 2]
        _plant(r, x, y_sub, phi, gam, fd, which, k, xn)


@numba.njit(cache=True, nogil=True, parallel=True)
def actuate_par(  # type: ignore[no-untyped-def]
    lo, hi, x, y, q, qm, drift, active, count, shut, ev_count, ev_since, ev_previous,
    ev_tripped, k, servo_k, words, missing, hardover, drift_rate, loss_of_command, open_coil,
    loss_of_supply, mid_word, lsb, lane_gain, lane_bias, par, window, events, enabled, phi, gam,
    fd, which, status, current, flow, miscompare, y_sub, flag,
):  # fmt: skip
    n_chunks = (hi - lo + _CHUNK - 1) // _CHUNK
    for c in numba.prange(n_chunks):
        actuate_step(
            lo + c * _CHUNK, min(hi, lo + (c + 1) * _CHUNK), x, y, q, qm, drift, active, count,
            shut, ev_count, ev_since, ev_previous, ev_tripped, k, servo_k, words, missing,
            hardover, drift_rate, loss_of_command, open_coil, loss_of_supply, mid_word, lsb,
            lane_gain, lane_bias, par, window, events, enabled, phi, gam, fd, which, status,
            current, flow, miscompare, y_sub, flag,
        )  # fmt: skip
