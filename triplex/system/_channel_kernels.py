"""Compiled steps of a :class:`~triplex.system.channel.Channel`'s own logic (numba).

The channel's parts (monitor, identification, controller, output checks) have their own
compiled steps; these are the channel's logic between them, which ran as a dozen numpy
expressions per phase: the adaptation hold's bookkeeping (the flags of the frame before), the
rows allowed to adapt, the steady-window count after the identifier's update, and what the
channel makes of its monitor's result (the pairs in use that alarm, fail-passive). Each is a
loop over rows ``lo..hi-1`` of the channel's layout (``B * n`` rows, run-major: run ``row //
n``), updating the state arrays in place, so that a frame kernel can call it on a chunk of runs;
integer and comparison logic plus one product and one sum per row, evaluated as the numpy
expressions did (``(k - 1) * dt + hold``, ``float(k - k0) * dt``): the same bits.

State arrays (``rows = B * n``): ``hold_until`` (rows,) float64 s; ``await_steady`` (rows,)
bool; ``steady_run`` (rows,) int64; ``last_event`` (rows,) int64 frame; ``event`` (rows,) bool
(flagged in the frame before); ``failsafe`` (rows,) bool; ``invalid_for`` (rows,) int64 frames;
``pair_in_use_alarm`` (rows,) bool; ``k0`` (rows,) int64 (the frame each row restarted at).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["adapt_rows", "after_identification", "after_monitor", "flag_events"]


@numba.njit(cache=True, nogil=True)
def flag_events(
    lo: int,
    hi: int,
    n: int,
    k: int,
    dt: float,
    hold: float,
    event: np.ndarray,  # (rows,) bool: the row's flags of the frame before (own monitor, node)
    servo_flag: np.ndarray,  # (B,) bool: the lane monitor's miscompare of the frame before
    hold_until: np.ndarray,  # state
    await_steady: np.ndarray,  # state
    steady_run: np.ndarray,  # state
    last_event: np.ndarray,  # state
) -> None:
    """Phase 1: a flag of frame ``k - 1`` (the row's own, or the lane monitor's for its run)
    holds the row's adaptation until ``(k - 1) dt + hold``, makes it wait for steady windows
    and restarts their count (nothing at ``k = 0``: no frame before)."""
    if k <= 0:
        return
    for row in range(lo, hi):
        if event[row] or servo_flag[row // n]:
            hold_until[row] = (k - 1) * dt + hold
            await_steady[row] = True
            steady_run[row] = 0
            last_event[row] = k - 1


@numba.njit(cache=True, nogil=True)
def adapt_rows(
    lo: int,
    hi: int,
    k: int,
    dt: float,
    identify_after: float,
    release_frames: int,
    steady_before: int,
    hold_until: np.ndarray,
    failsafe: np.ndarray,
    k0: np.ndarray,
    last_event: np.ndarray,
    await_steady: np.ndarray,  # state: cleared ``release_frames`` after the last flag
    steady_run: np.ndarray,
    adapt: np.ndarray,  # (rows,) bool out: the identifier may adapt the row
    only: np.ndarray,  # (rows,) bool out: the row waits for steady windows
) -> None:
    """Phase 2, before the identifier: rows past their hold and not fail-passive, started at
    least ``identify_after`` ago, and (while waiting for steady windows) with ``steady_before``
    steady updates in a row behind them; ``identify_release`` after the last flag a row no
    longer waits (see :mod:`triplex.system.channel`)."""
    tk = k * dt
    for row in range(lo, hi):
        a = tk >= hold_until[row] and not failsafe[row]
        a = a and float(k - k0[row]) * dt >= identify_after
        w = await_steady[row] and k - last_event[row] < release_frames
        await_steady[row] = w
        only[row] = w
        adapt[row] = a and (not w or steady_run[row] >= steady_before)


@numba.njit(cache=True, nogil=True)
def after_identification(
    lo: int,
    hi: int,
    rep: int,
    misfit_ratio: np.ndarray,  # (rows // rep,) the identifier's misfit (NaN: no window)
    max_misfit: float,
    only: np.ndarray,
    adapt: np.ndarray,
    steady_run: np.ndarray,  # state
    await_steady: np.ndarray,  # state
) -> None:
    """Phase 2, after an update of the identifier (call only then): a waiting row counts its
    steady windows in a row (a NaN misfit is not steady), and one that adapted on a steady
    window waits no longer."""
    for row in range(lo, hi):
        steady = misfit_ratio[row // rep] <= max_misfit
        steady_run[row] = steady_run[row] + 1 if steady and only[row] else 0
        if adapt[row] and steady:
            await_steady[row] = False


@numba.njit(cache=True, nogil=True)
def after_monitor(
    lo: int,
    hi: int,
    rep: int,
    failed: int,
    failsafe_steps: int,
    pair_alarm: np.ndarray,  # (rows // rep, 3) bool: the monitor's pairs (1,2), (2,3), (3,1)
    isolated: np.ndarray,  # (rows // rep, 3) bool: its isolated sensors
    status: np.ndarray,  # (rows // rep,) int64: its SensorStatus
    valid: np.ndarray,  # (rows // rep,) bool: it vouches for its value
    pair_in_use_alarm: np.ndarray,  # (rows,) bool out
    invalid_for: np.ndarray,  # state
    failsafe: np.ndarray,  # state (latched)
) -> None:
    """Phase 2, after the monitor (row ``row`` reads monitor row ``row // rep``): whether a
    pair still in use alarms (pair ``p`` is sensors ``p`` and ``p + 1``, in use while neither is
    isolated), and fail-passive once the monitor is ``FAILED`` or has not vouched for its value
    for ``failsafe_steps`` frames in a row."""
    for row in range(lo, hi):
        m = row // rep
        any_alarm = False
        for p in range(3):
            if pair_alarm[m, p] and not (isolated[m, p] or isolated[m, (p + 1) % 3]):
                any_alarm = True
        pair_in_use_alarm[row] = any_alarm
        invalid_for[row] = 0 if valid[m] else invalid_for[row] + 1
        if status[m] == failed or invalid_for[row] >= failsafe_steps:
            failsafe[row] = True
