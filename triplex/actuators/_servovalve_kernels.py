"""Compiled kernel of the servovalve's continuous dynamics (numba): the RK4 substeps of one
sample, row by row (the same bits alone or in a batch; no ``fastmath``).

The dynamics are those of :class:`~triplex.actuators.servovalve.TriplexServovalve` (its module
docstring): per lane ``i = clip(gain (c_lane - y) + offset, +-i_max)`` unless forced, spool flow
``q' = (i - q) / tau_v`` (``q = i`` when ``tau_v = 0``), actuator ``y' = k_q sum(effective q)``
(``-y / tau`` with every lane bypassed), and the monitor's model lane the same with the mid
command and no offset.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

__all__ = ["servo_step"]


@numba.njit(cache=True, nogil=True, inline="always")
def _rates(
    y: float, q: np.ndarray, qm: float, r: int, u: tuple[np.ndarray, ...],
    par: tuple[float, ...], dq: np.ndarray,
) -> tuple[float, float]:  # fmt: skip
    """Rates of row ``r``: ``dy``, ``dq_model`` returned, ``dq`` (3,) written. ``u`` holds the
    step inputs (c_lane, c_mid, gain, model_gain, offset, forced, forced_value, effective,
    bypass), ``par`` (i_max, tau_v, tau, k_q)."""
    c_lane, c_mid, gain, model_gain, offset, forced, forced_value, effective, bypass = u
    i_max, tau_v, tau, k_q = par
    im = min(max(model_gain[r] * (c_mid[r] - y), -i_max), i_max)
    acc = 0.0
    for j in range(3):
        if forced[r, j]:
            i = forced_value[r, j]
        else:
            i = min(max(gain[r, j] * (c_lane[r, j] - y) + offset[r, j], -i_max), i_max)
        if tau_v == 0.0:
            flow = i
            dq[j] = 0.0
        else:
            flow = q[j]
            dq[j] = (i - q[j]) / tau_v
        acc += effective[r, j] * flow
    dqm = 0.0 if tau_v == 0.0 else (im - qm) / tau_v
    dy = -y / tau if bypass[r] else k_q * acc
    return dy, dqm


@numba.njit(cache=True, nogil=True)
def _rk4_substeps(
    y: np.ndarray,
    q: np.ndarray,
    qm: np.ndarray,
    c_lane: np.ndarray,
    c_mid: np.ndarray,
    gain: np.ndarray,
    model_gain: np.ndarray,
    offset: np.ndarray,
    forced: np.ndarray,
    forced_value: np.ndarray,
    effective: np.ndarray,
    bypass: np.ndarray,
    i_max: float,
    tau_v: float,
    tau: float,
    k_q: float,
    h: float,
    substeps: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``substeps`` RK4 steps of length ``h``: the new ``y`` (B,), ``q`` (B, 3), ``q_model``
    (B,) and the mean ``y`` over each substep (B, substeps) (Simpson, from RK4's end slopes)."""
    u = (c_lane, c_mid, gain, model_gain, offset, forced, forced_value, effective, bypass)
    par = (i_max, tau_v, tau, k_q)
    b = y.shape[0]
    y_out = np.empty(b)
    q_out = np.empty((b, 3))
    qm_out = np.empty(b)
    y_sub = np.empty((b, substeps))
    k1q, k2q, k3q, k4q = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    tmp = np.empty(3)
    qq = np.empty(3)
    for r in range(b):
        yy = y[r]
        mm = qm[r]
        for j in range(3):
            qq[j] = q[r, j]
        for s in range(substeps):
            y0 = yy
            k1y, k1m = _rates(yy, qq, mm, r, u, par, k1q)
            for j in range(3):
                tmp[j] = qq[j] + 0.5 * h * k1q[j]
            k2y, k2m = _rates(yy + 0.5 * h * k1y, tmp, mm + 0.5 * h * k1m, r, u, par, k2q)
            for j in range(3):
                tmp[j] = qq[j] + 0.5 * h * k2q[j]
            k3y, k3m = _rates(yy + 0.5 * h * k2y, tmp, mm + 0.5 * h * k2m, r, u, par, k3q)
            for j in range(3):
                tmp[j] = qq[j] + h * k3q[j]
            k4y, k4m = _rates(yy + h * k3y, tmp, mm + h * k3m, r, u, par, k4q)
            yy = yy + (h / 6.0) * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
            for j in range(3):
                qq[j] = qq[j] + (h / 6.0) * (k1q[j] + 2.0 * k2q[j] + 2.0 * k3q[j] + k4q[j])
            mm = mm + (h / 6.0) * (k1m + 2.0 * k2m + 2.0 * k3m + k4m)
            y_sub[r, s] = 0.5 * (y0 + yy) + (h / 12.0) * (k1y - k4y)
        y_out[r] = yy
        qm_out[r] = mm
        for j in range(3):
            q_out[r, j] = qq[j]
    return y_out, q_out, qm_out, y_sub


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
    """One sample of :meth:`TriplexServovalve.step` for every row: the step inputs, the RK4
    substeps, the coil currents and the lane monitor (its logic, row by row)."""
    b = y.shape[0]
    c_lane = np.empty((b, 3))
    c_mid = np.empty(b)
    gain = np.empty((b, 3))
    model_gain = np.empty(b)
    offset = np.empty((b, 3))
    forced = np.empty((b, 3), dtype=np.bool_)
    forced_value = np.empty((b, 3))
    effective = np.empty((b, 3))
    bypass = np.empty(b, dtype=np.bool_)
    drift = np.empty((b, 3))
    for r in range(b):
        n_active = int(active[r, 0]) + int(active[r, 1]) + int(active[r, 2])
        scale = 3.0 / max(n_active, 1) if rescale_gain else 1.0
        lo = min(commands[r, 0], commands[r, 1])
        hi = max(commands[r, 0], commands[r, 1])
        mid = max(lo, min(hi, commands[r, 2]))
        c_mid[r] = mid
        model_gain[r] = k_e * scale
        bypass[r] = n_active == 0
        for j in range(3):
            drift[r, j] = drift0[r, j] + drift_rate[r, j] * dt
            c_lane[r, j] = 0.0 if loss_of_command[r, j] else mid
            gain[r, j] = k_e * lane_gain[j] * scale
            offset[r, j] = lane_bias[j] + drift[r, j]
            forced[r, j] = hardover[r, j] != 0 or open_coil[r, j] or not active[r, j]
            on = active[r, j] and not open_coil[r, j]
            forced_value[r, j] = float(hardover[r, j]) * i_max if on else 0.0
            effective[r, j] = 1.0 if active[r, j] and not loss_of_supply[r, j] else 0.0
    y1, q1, qm1, y_sub = _rk4_substeps(
        y, q, qm, c_lane, c_mid, gain, model_gain, offset, forced, forced_value, effective,
        bypass, i_max, tau_v, tau, k_q, dt / substeps, substeps,
    )  # fmt: skip
    current = np.empty((b, 3))
    in_lane = np.empty((b, 3), dtype=np.bool_)
    current_miss = np.empty((b, 3), dtype=np.bool_)
    flow = np.empty((b, 3))
    miscompare = np.empty((b, 3), dtype=np.bool_)
    new_active = np.empty((b, 3), dtype=np.bool_)
    count = np.empty((b, 3), dtype=np.int64)
    shut = np.empty((b, 3), dtype=np.int64)
    status = np.empty(b, dtype=np.int64)
    q_out = np.empty((b, 3))
    cur_out = np.empty((b, 3))
    for r in range(b):
        yy = y1[r]
        for j in range(3):
            if forced[r, j]:
                current[r, j] = forced_value[r, j]
            else:
                current[r, j] = min(max(gain[r, j] * (c_lane[r, j] - yy) + offset[r, j], -i_max),
                                    i_max)  # fmt: skip
        if tau_v == 0.0:
            for j in range(3):
                q1[r, j] = current[r, j]
            qm1[r] = min(max(model_gain[r] * (c_mid[r] - yy), -i_max), i_max)
        # lane monitor, sampled at the end of the step
        for j in range(3):
            flow[r, j] = 0.0 if loss_of_supply[r, j] else q1[r, j]
        ref = _lane_checks(
            current[r], c_lane[r], c_mid[r], gain[r], lane_bias, flow[r], active[r], qm1[r], yy,
            i_max, monitor_threshold, current_monitor, command_monitor, command_threshold,
            current_threshold, in_lane[r], current_miss[r],
        )  # fmt: skip
        n_new = 0
        for j in range(3):
            mc = active[r, j] and abs(flow[r, j] - ref) > monitor_threshold
            mc = mc or in_lane[r, j]
            if supply_monitor:
                mc = mc or (active[r, j] and loss_of_supply[r, j])
            miscompare[r, j] = mc
            # a current miss counts `current_weight` miscompares (its shorter confirmation)
            w = current_weight if current_miss[r, j] else 1
            if leak > 0:  # up `leak` per miscompare, down 1 per pass
                cnt = count0[r, j] + leak * w if mc else max(count0[r, j] - 1, 0)
                trip = cnt >= leak * confirmation
            else:
                cnt = count0[r, j] + w if mc else 0
                trip = cnt >= confirmation
            new_active[r, j] = active[r, j] and not trip
            shut[r, j] = k if (trip and active[r, j]) else shut0[r, j]
            count[r, j] = 0 if trip else cnt
            n_new += int(new_active[r, j])
            q_out[r, j] = q1[r, j] if new_active[r, j] else 0.0
            cur_out[r, j] = current[r, j] if active[r, j] else 0.0
        status[r] = 3 - n_new
    return (y1, q_out, qm1, drift, new_active, count, shut, status, cur_out, flow, miscompare,
            y_sub)  # fmt: skip


def servo_step(*args: object) -> tuple[np.ndarray, ...]:
    """See :func:`_servo_step` (arrays C-contiguous, of the dtypes the servovalve keeps)."""
    kernel: Any = _servo_step
    return kernel(*args)  # type: ignore[no-any-return]
