"""Compiled kernel of the servovalve's continuous dynamics (numba): the RK4 substeps of one
sample, row by row (the same bits alone or in a batch; no ``fastmath``).

The dynamics are those of :class:`~triplex.actuators.servovalve.TriplexServovalve` (its module
docstring): per lane ``i = clip(gain (c_lane - y) + offset, +-i_max)`` unless forced, spool flow
``q' = (i - q) / tau_v`` (``q = i`` when ``tau_v = 0``), actuator ``y' = k_q sum(effective q)``
(``-y / tau`` with every lane bypassed), and the monitor's model lane the same with the mid
command and no offset.

The step of one sample for rows ``lo..hi-1``, state updated in place:
``servo_rows(lo, hi, y, q, qm, drift, active, count, shut, k, commands, hardover, drift_rate,
loss_of_command, open_coil, loss_of_supply, lane_gain, lane_bias, par, status, current, flow,
miscompare, y_sub)``:

- state (in place): ``y`` (B,) float64 (output force), ``q`` (B, 3) float64 (spools),
  ``qm`` (B,) float64 (the monitor's model spool), ``drift`` (B, 3) float64, ``active``
  (B, 3) bool, ``count`` (B, 3) int64 (confirmation counts), ``shut`` (B, 3) int64 (step of
  each shutdown, -1); ``k`` int: the index of this step;
- inputs: ``commands`` (B, 3) float64 (N; the lanes take their mid value), the lane faults
  ``hardover`` (B, 3) int64, ``drift_rate`` (B, 3) float64, ``loss_of_command``,
  ``open_coil``, ``loss_of_supply`` (B, 3) bool;
- parameters: ``lane_gain``, ``lane_bias`` (3,) float64 and the tuple ``par`` of
  :func:`parameters` (``k_e, i_max, tau_v, tau, k_q, dt, substeps, rescale_gain,
  supply_monitor, monitor_threshold, confirmation, current_monitor, leak, command_monitor,
  command_threshold, current_threshold, current_weight``);
- outputs: ``status`` (B,) int64, ``current`` (B, 3) float64 (0 in a lane shut down before
  this step), ``flow`` (B, 3) float64, ``miscompare`` (B, 3) bool, ``y_sub`` (B, substeps)
  float64 (the mean output over each substep).

:func:`_servo_row` is that step for one row (inlined into the physics' kernel,
:mod:`triplex.system._physics_kernels`, with the row's own commands and faults).
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

__all__ = ["parameters", "servo_rows", "servo_step"]


@numba.njit(cache=True, nogil=True, inline="always")
def _rates(
    y: float, q: np.ndarray, qm: float, u: tuple[Any, ...], par: tuple[float, ...],
    dq: np.ndarray,
) -> tuple[float, float]:  # fmt: skip
    """Rates of one row: ``dy``, ``dq_model`` returned, ``dq`` (3,) written. ``u`` holds the
    row's step inputs (c_lane (3,), c_mid, gain (3,), model_gain, offset (3,), forced (3,),
    forced_value (3,), effective (3,), bypass), ``par`` (i_max, tau_v, tau, k_q)."""
    c_lane, c_mid, gain, model_gain, offset, forced, forced_value, effective, bypass = u
    i_max, tau_v, tau, k_q = par
    im = min(max(model_gain * (c_mid - y), -i_max), i_max)
    acc = 0.0
    for j in range(3):
        if forced[j]:
            i = forced_value[j]
        else:
            i = min(max(gain[j] * (c_lane[j] - y) + offset[j], -i_max), i_max)
        if tau_v == 0.0:
            flow = i
            dq[j] = 0.0
        else:
            flow = q[j]
            dq[j] = (i - q[j]) / tau_v
        acc += effective[j] * flow
    dqm = 0.0 if tau_v == 0.0 else (im - qm) / tau_v
    dy = -y / tau if bypass else k_q * acc
    return dy, dqm


@numba.njit(cache=True, nogil=True, inline="always")
def _rk4_substeps(
    yy: float, qq: np.ndarray, mm: float, u: tuple[Any, ...], par: tuple[float, ...], h: float,
    substeps: int, y_sub: np.ndarray, kq: np.ndarray, tmp: np.ndarray,
) -> tuple[float, float]:  # fmt: skip
    """``substeps`` RK4 steps of length ``h`` of one row from ``yy``, ``qq`` (3,) (updated in
    place) and ``mm``: returns the new ``y`` and ``q_model``, writes the mean ``y`` over each
    substep to ``y_sub`` (substeps,) (Simpson, from RK4's end slopes); ``kq`` (4, 3) and
    ``tmp`` (3,) are scratch."""
    k1q, k2q, k3q, k4q = kq[0], kq[1], kq[2], kq[3]
    for s in range(substeps):
        y0 = yy
        k1y, k1m = _rates(yy, qq, mm, u, par, k1q)
        for j in range(3):
            tmp[j] = qq[j] + 0.5 * h * k1q[j]
        k2y, k2m = _rates(yy + 0.5 * h * k1y, tmp, mm + 0.5 * h * k1m, u, par, k2q)
        for j in range(3):
            tmp[j] = qq[j] + 0.5 * h * k2q[j]
        k3y, k3m = _rates(yy + 0.5 * h * k2y, tmp, mm + 0.5 * h * k2m, u, par, k3q)
        for j in range(3):
            tmp[j] = qq[j] + h * k3q[j]
        k4y, k4m = _rates(yy + h * k3y, tmp, mm + h * k3m, u, par, k4q)
        yy = yy + (h / 6.0) * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
        for j in range(3):
            qq[j] = qq[j] + (h / 6.0) * (k1q[j] + 2.0 * k2q[j] + 2.0 * k3q[j] + k4q[j])
        mm = mm + (h / 6.0) * (k1m + 2.0 * k2m + 2.0 * k3m + k4m)
        y_sub[s] = 0.5 * (y0 + yy) + (h / 12.0) * (k1y - k4y)
    return yy, mm


@numba.njit(cache=True, nogil=True)
def _lane_checks(
    current: np.ndarray, c_lane: np.ndarray, c_mid: float, gain: np.ndarray,
    lane_bias: np.ndarray, flow: np.ndarray, active: np.ndarray, qm: float, y: float,
    i_max: float, threshold: float, current_monitor: bool, command_monitor: bool,
    command_threshold: float, current_threshold: float, in_lane: np.ndarray,
    current_miss: np.ndarray,
) -> float:  # fmt: skip
    """One run's in-lane checks (written to ``in_lane`` (3,); the current check alone to
    ``current_miss`` (3,)) and the flow each lane is compared with: the mid value of the three
    flows, or the healthy-lane model's ``qm``."""
    n_suspect = 0
    for j in range(3):
        # in-lane check: the coil current against the lane's own demand (what its amplifier
        # commands, nominal bias included): a hardover, a drift or an open coil shows in its own
        # lane, whatever the other lanes do
        demand = min(max(gain[j] * (c_lane[j] - y) + lane_bias[j], -i_max), i_max)
        in_lane[j] = current_monitor and active[j] and abs(current[j] - demand) > current_threshold
        current_miss[j] = in_lane[j]
        # a lane that delivers less than a quarter of what the model of a healthy lane would,
        # while that is beyond the threshold, is starved (an open coil the others hid: two of
        # them make the mid value of the flows zero)
        if current_monitor and active[j] and abs(qm) > threshold:
            in_lane[j] = in_lane[j] or abs(flow[j]) < 0.25 * abs(qm)
        # command wrap-around: the amplifier's input read back against the lane's own mid-value
        # select (a loss of command, or a command word that did not arrive)
        if command_monitor and active[j] and abs(c_lane[j] - c_mid) > command_threshold:
            in_lane[j] = True
        n_suspect += int(in_lane[j])
    n_active = int(active[0]) + int(active[1]) + int(active[2])
    if n_active == 3 and n_suspect == 0:
        lo = min(flow[0], flow[1])
        hi = max(flow[0], flow[1])
        return float(max(lo, min(hi, flow[2])))
    # fewer than three, or a lane failing its own check: the mid value of the flows may be a
    # failed lane's (two open coils outvote a good one), so each lane is compared with the model
    return qm


def parameters(
    k_e: float, i_max: float, tau_v: float, tau: float, k_q: float, dt: float, substeps: int,
    rescale_gain: bool, supply_monitor: bool, monitor_threshold: float, confirmation: int,
    current_monitor: bool, leak: int, command_monitor: bool, command_threshold: float,
    current_threshold: float, current_weight: int,
) -> tuple[float | int | bool, ...]:  # fmt: skip
    """The servovalve's parameter tuple ``par`` of :func:`servo_rows` (one type per field)."""
    return (
        float(k_e), float(i_max), float(tau_v), float(tau), float(k_q), float(dt),
        int(substeps), bool(rescale_gain), bool(supply_monitor), float(monitor_threshold),
        int(confirmation), bool(current_monitor), int(leak), bool(command_monitor),
        float(command_threshold), float(current_threshold), int(current_weight),
    )  # fmt: skip


@numba.njit(cache=True, nogil=True, inline="always")
def _servo_row(
    r: int, y: np.ndarray, q: np.ndarray, qm: np.ndarray, drift: np.ndarray, active: np.ndarray,
    count: np.ndarray, shut: np.ndarray, k: int, cmd: np.ndarray, hardover: np.ndarray,
    drift_rate: np.ndarray, loss_of_command: np.ndarray, open_coil: np.ndarray,
    loss_of_supply: np.ndarray, lane_gain: np.ndarray, lane_bias: np.ndarray,
    par: tuple[Any, ...], status: np.ndarray, current: np.ndarray, flow: np.ndarray,
    miscompare: np.ndarray, y_sub: np.ndarray, fs: np.ndarray, bs: np.ndarray,
) -> None:  # fmt: skip
    """One sample of row ``r`` (the module docstring): ``cmd`` (3,) its lane commands, the
    five fault arrays its (3,) rows; ``fs`` (13, 3) float64 and ``bs`` (5, 3) bool scratch."""
    (k_e, i_max, tau_v, tau, k_q, dt, substeps, rescale_gain, supply_monitor, monitor_threshold,
     confirmation, current_monitor, leak, command_monitor, command_threshold, current_threshold,
     current_weight) = par  # fmt: skip
    c_lane, gain, offset, forced_value, effective, qq = fs[0], fs[1], fs[2], fs[3], fs[4], fs[5]
    cur, fl_r = fs[6], fs[7]
    forced, in_lane, current_miss, new_active = bs[0], bs[1], bs[2], bs[3]
    # the step inputs
    n_active = int(active[r, 0]) + int(active[r, 1]) + int(active[r, 2])
    scale = 3.0 / max(n_active, 1) if rescale_gain else 1.0
    lo = min(cmd[0], cmd[1])
    hi = max(cmd[0], cmd[1])
    mid = max(lo, min(hi, cmd[2]))
    c_mid = mid
    model_gain = k_e * scale
    bypass = n_active == 0
    for j in range(3):
        drift[r, j] = drift[r, j] + drift_rate[j] * dt
        c_lane[j] = 0.0 if loss_of_command[j] else mid
        gain[j] = k_e * lane_gain[j] * scale
        offset[j] = lane_bias[j] + drift[r, j]
        forced[j] = hardover[j] != 0 or open_coil[j] or not active[r, j]
        on = active[r, j] and not open_coil[j]
        forced_value[j] = float(hardover[j]) * i_max if on else 0.0
        effective[j] = 1.0 if active[r, j] and not loss_of_supply[j] else 0.0
        qq[j] = q[r, j]
    # the RK4 substeps
    u = (c_lane, c_mid, gain, model_gain, offset, forced, forced_value, effective, bypass)
    yy, mm = _rk4_substeps(
        y[r], qq, qm[r], u, (i_max, tau_v, tau, k_q), dt / substeps, substeps, y_sub[r],
        fs[8:12], fs[12],
    )  # fmt: skip
    # the coil currents at the end of the step
    for j in range(3):
        if forced[j]:
            cur[j] = forced_value[j]
        else:
            cur[j] = min(max(gain[j] * (c_lane[j] - yy) + offset[j], -i_max), i_max)
    if tau_v == 0.0:
        for j in range(3):
            qq[j] = cur[j]
        mm = min(max(model_gain * (c_mid - yy), -i_max), i_max)
    # lane monitor, sampled at the end of the step
    for j in range(3):
        fl_r[j] = 0.0 if loss_of_supply[j] else qq[j]
        flow[r, j] = fl_r[j]
    ref = _lane_checks(
        cur, c_lane, c_mid, gain, lane_bias, fl_r, active[r], mm, yy, i_max, monitor_threshold,
        current_monitor, command_monitor, command_threshold, current_threshold, in_lane,
        current_miss,
    )  # fmt: skip
    n_new = 0
    for j in range(3):
        mc = active[r, j] and abs(fl_r[j] - ref) > monitor_threshold
        mc = mc or in_lane[j]
        if supply_monitor:
            mc = mc or (active[r, j] and loss_of_supply[j])
        miscompare[r, j] = mc
        # a current miss counts `current_weight` miscompares (its shorter confirmation)
        w = current_weight if current_miss[j] else 1
        if leak > 0:  # up `leak` per miscompare, down 1 per pass
            cnt = count[r, j] + leak * w if mc else max(count[r, j] - 1, 0)
            trip = cnt >= leak * confirmation
        else:
            cnt = count[r, j] + w if mc else 0
            trip = cnt >= confirmation
        new_active[j] = active[r, j] and not trip
        if trip and active[r, j]:
            shut[r, j] = k
        count[r, j] = 0 if trip else cnt
        n_new += int(new_active[j])
        q[r, j] = qq[j] if new_active[j] else 0.0
        current[r, j] = cur[j] if active[r, j] else 0.0
    for j in range(3):
        active[r, j] = new_active[j]
    y[r] = yy
    qm[r] = mm
    status[r] = 3 - n_new


@numba.njit(cache=True, nogil=True)
def servo_rows(
    lo: int, hi: int, y: np.ndarray, q: np.ndarray, qm: np.ndarray, drift: np.ndarray,
    active: np.ndarray, count: np.ndarray, shut: np.ndarray, k: int, commands: np.ndarray,
    hardover: np.ndarray, drift_rate: np.ndarray, loss_of_command: np.ndarray,
    open_coil: np.ndarray, loss_of_supply: np.ndarray, lane_gain: np.ndarray,
    lane_bias: np.ndarray, par: tuple[Any, ...], status: np.ndarray, current: np.ndarray,
    flow: np.ndarray, miscompare: np.ndarray, y_sub: np.ndarray,
) -> None:  # fmt: skip
    """One sample of :meth:`TriplexServovalve.step` for rows ``lo..hi-1`` (the module
    docstring), the state in place."""
    fs = np.empty((13, 3))
    bs = np.empty((5, 3), dtype=np.bool_)
    for r in range(lo, hi):
        _servo_row(
            r, y, q, qm, drift, active, count, shut, k, commands[r], hardover[r], drift_rate[r],
            loss_of_command[r], open_coil[r], loss_of_supply[r], lane_gain, lane_bias, par,
            status, current, flow, miscompare, y_sub, fs, bs,
        )  # fmt: skip


@numba.njit(cache=True, nogil=True)
def _servo_step(
    y: np.ndarray, q: np.ndarray, qm: np.ndarray, drift0: np.ndarray, active: np.ndarray,
    count0: np.ndarray, shut0: np.ndarray, k: int, commands: np.ndarray, hardover: np.ndarray,
    drift_rate: np.ndarray, loss_of_command: np.ndarray, open_coil: np.ndarray,
    loss_of_supply: np.ndarray, lane_gain: np.ndarray, lane_bias: np.ndarray, k_e: float,
    i_max: float, tau_v: float, tau: float, k_q: float, dt: float, substeps: int,
    rescale_gain: bool, supply_monitor: bool, monitor_threshold: float, confirmation: int,
    current_monitor: bool, leak: int, command_monitor: bool, command_threshold: float,
    current_threshold: float, current_weight: int,
) -> tuple[np.ndarray, ...]:  # fmt: skip
    """One sample of :meth:`TriplexServovalve.step` for every row on a copy of the state
    (:func:`servo_rows`): returns the new ``y, q, q_model, drift, active, count, shut`` and the
    outputs ``status, current, flow, miscompare, y_sub``."""
    b = y.shape[0]
    y1, q1, qm1, drift, new_active = y.copy(), q.copy(), qm.copy(), drift0.copy(), active.copy()
    count, shut = count0.copy(), shut0.copy()
    status = np.empty(b, dtype=np.int64)
    current = np.empty((b, 3))
    flow = np.empty((b, 3))
    miscompare = np.empty((b, 3), dtype=np.bool_)
    y_sub = np.empty((b, substeps))
    par = (k_e, i_max, tau_v, tau, k_q, dt, substeps, rescale_gain, supply_monitor,
           monitor_threshold, confirmation, current_monitor, leak, command_monitor,
           command_threshold, current_threshold, current_weight)  # fmt: skip
    servo_rows(
        0, b, y1, q1, qm1, drift, new_active, count, shut, k, commands, hardover, drift_rate,
        loss_of_command, open_coil, loss_of_supply, lane_gain, lane_bias, par, status, current,
        flow, miscompare, y_sub,
    )  # fmt: skip
    return (y1, q1, qm1, drift, new_active, count, shut, status, current, flow, miscompare,
            y_sub)  # fmt: skip


def servo_step(*args: object) -> tuple[np.ndarray, ...]:
    """See :func:`_servo_step` (arrays C-contiguous, of the dtypes the servovalve keeps)."""
    kernel: Any = _servo_step
    return kernel(*args)  # type: ignore[no-any-return]
