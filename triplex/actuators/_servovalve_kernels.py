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

__all__ = ["rk4_substeps"]


@numba.njit(cache=True, nogil=True, inline="always")
def _rates(
    y: float,
    q: np.ndarray,
    qm: float,
    r: int,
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
    dq: np.ndarray,
) -> tuple[float, float]:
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
            k1y, k1m = _rates(
                yy,
                qq,
                mm,
                r,
                c_lane,
                c_mid,
                gain,
                model_gain,
                offset,
                forced,
                forced_value,
                effective,
                bypass,
                i_max,
                tau_v,
                tau,
                k_q,
                k1q,
            )
            for j in range(3):
                tmp[j] = qq[j] + 0.5 * h * k1q[j]
            k2y, k2m = _rates(
                yy + 0.5 * h * k1y,
                tmp,
                mm + 0.5 * h * k1m,
                r,
                c_lane,
                c_mid,
                gain,
                model_gain,
                offset,
                forced,
                forced_value,
                effective,
                bypass,
                i_max,
                tau_v,
                tau,
                k_q,
                k2q,
            )
            for j in range(3):
                tmp[j] = qq[j] + 0.5 * h * k2q[j]
            k3y, k3m = _rates(
                yy + 0.5 * h * k2y,
                tmp,
                mm + 0.5 * h * k2m,
                r,
                c_lane,
                c_mid,
                gain,
                model_gain,
                offset,
                forced,
                forced_value,
                effective,
                bypass,
                i_max,
                tau_v,
                tau,
                k_q,
                k3q,
            )
            for j in range(3):
                tmp[j] = qq[j] + h * k3q[j]
            k4y, k4m = _rates(
                yy + h * k3y,
                tmp,
                mm + h * k3m,
                r,
                c_lane,
                c_mid,
                gain,
                model_gain,
                offset,
                forced,
                forced_value,
                effective,
                bypass,
                i_max,
                tau_v,
                tau,
                k_q,
                k4q,
            )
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


def rk4_substeps(*args: object) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """See :func:`_rk4_substeps` (arrays C-contiguous, float64 or bool as there)."""
    kernel: Any = _rk4_substeps
    return kernel(*args)  # type: ignore[no-any-return]
