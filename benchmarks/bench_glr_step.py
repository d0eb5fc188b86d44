"""Benchmark 2: the GLR step against a straightforward recomputation over the window.

For W = 50 and 100, p = 1 (a bias step, ``G = 1``) and the sensor monitor's p = 5 (a step and
in-phase/quadrature terms at omega_b and 2 omega_b), B = 1 and 10,000: ns per channel-step
(one detector of one run advanced one sample) of ``triplex.GLRDetector.update`` against a
baseline that keeps the last W innovations and recomputes, at every step and for every
candidate, ``d(t; theta) = sum G(j - theta)^T V^-1 e(j)`` and ``l = d^T C(a)^+ d`` (numpy,
vectorised over the batch, O(W^2) per step). Both see the same innovations (with a jump half-way)
and the statistics are compared at every step (``max_rel_diff``, alarms ``same_alarms``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from triplex import GLRDetector
from triplex.loop.config import OMEGA_B
from triplex.sensors.glrt import harmonic_signature

from ._harness import fmt, stats, table, timed

DT = 5e-4


class Recompute:
    """The straightforward GLR: the window's innovations kept, every sum recomputed."""

    def __init__(self, det: GLRDetector) -> None:
        self.w = det.window
        g = det.signature  # (W, 1, p)
        v = float(det.innovation_cov[0, 0])
        self.gv = g[:, 0, :] / v  # (W, p)
        self.cinv = np.linalg.pinv(np.cumsum(self.gv[:, :, None] * g[:, 0, None, :], 0),
                                   rcond=1e-9, hermitian=True)  # fmt: skip
        self.ident = det.rank > 0
        self.e: list[np.ndarray] = []

    def update(self, e: np.ndarray) -> np.ndarray:
        self.e = [*self.e[-(self.w - 1) :], e[:, 0]]
        n = len(self.e)
        win = np.stack(self.e, axis=1)  # (B, n), oldest first
        best = np.full(e.shape[0], -np.inf)
        for a in range(n):  # candidate theta = t - a
            if not self.ident[a]:
                continue
            seg = win[:, n - 1 - a :]  # e(theta..t), (B, a + 1)
            d = seg @ self.gv[: a + 1]  # (B, p)
            stat = np.einsum("bp,pq,bq->b", d, self.cinv[a], d)
            best = np.maximum(best, stat)
        return best


def _signature(w: int, p: int) -> np.ndarray | None:
    return None if p == 1 else harmonic_signature(w, DT, [OMEGA_B, 2 * OMEGA_B])


def run(quick: bool = False, repeat: int = 5) -> dict[str, Any]:
    batches = (1, 100) if quick else (1, 10_000)
    steps = 3 if quick else 20
    rows, out = [], []
    rng = np.random.default_rng(1)
    for w in (50, 100):
        for p in (1, 5):
            for b in batches:
                # a full window first (the steady state), then the timed steps
                e = rng.standard_normal((w + steps, b, 1))
                e[w + steps // 2 :] += 3.0
                det = GLRDetector(w, 40.0, 1.0, _signature(w, p))
                ref = Recompute(det)
                for t in range(w):
                    det.update(e[t])
                    ref.update(e[t])
                s_det, s_ref = det._d.copy(), list(ref.e)  # replay the same steps each repeat
                k_det, start = det._k, det._start.copy()
                alarm0 = det._alarm.copy()

                def ours(det: GLRDetector = det, e: np.ndarray = e, w: int = w,
                         s_det: np.ndarray = s_det,
                         k_det: int = k_det, start: np.ndarray = start,
                         alarm0: np.ndarray = alarm0) -> None:  # fmt: skip
                    det._d[...] = s_det
                    det._k, det._start[...], det._alarm[...] = k_det, start, alarm0
                    for t in range(steps):
                        det.update(e[w + t])

                def theirs(ref: Recompute = ref, e: np.ndarray = e, w: int = w,
                           s_ref: list[np.ndarray] = s_ref) -> None:  # fmt: skip
                    ref.e = list(s_ref)
                    for t in range(steps):
                        ref.update(e[w + t])

                t_ours = stats(timed(ours, repeat), 1e9 / (steps * b))
                t_ref = stats(timed(theirs, max(1, repeat // 2)), 1e9 / (steps * b))
                # same statistics, step by step
                det._d[...] = s_det
                det._k, det._start[...], det._alarm[...] = k_det, start, alarm0
                ref.e = list(s_ref)
                rel, same = 0.0, True
                for t in range(steps):
                    r1 = det.update(e[w + t])
                    r2 = ref.update(e[w + t])
                    rel = max(rel, float(np.max(np.abs(r1.statistic - r2) / np.maximum(r2, 1.0))))
                    same &= bool(np.array_equal(r1.statistic >= 40.0, r2 >= 40.0))
                ratio = t_ref["median"] / t_ours["median"]
                rows.append([w, p, b, fmt(t_ours), fmt(t_ref, 0), f"{ratio:,.1f}x",
                             f"{rel:.1e}", same])  # fmt: skip
                out.append({"window": w, "p": p, "batch": b, "triplex_ns": t_ours,
                            "recompute_ns": t_ref, "speedup": ratio, "max_rel_diff": rel,
                            "same_alarms": same})  # fmt: skip
    print(table(
        "\n2. GLR step, ns per channel-step, median [min-max]",
        ["W", "p", "B", "triplex", "recompute", "ratio", "max rel diff", "same alarms"], rows,
    ))  # fmt: skip
    return {"glr": out}
