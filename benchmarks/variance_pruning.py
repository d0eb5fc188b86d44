"""The variance GLR's pruning (issue 20): the kernel against the one before it, in the same run.

``python benchmarks/variance_pruning.py [--batch 10000] [--window 100] [--steps 200]``

Both kernels see the same innovations (``(batch, 1)`` per step, unit variance, a full window
first; a quarter of the rows' variance times 4 from half-way) on their own copy of the state,
one thread. Printed per kernel: ns per row-step (median of 5 repeats of ``--steps`` steps) and
the logarithms per row-step (counted by a replica of each candidate loop on the first 64
rows); then the ratio and whether every output (statistic, jump time, lambda) is the same bits
at every step. The baseline (:func:`baseline_rows`) is ``_variance_rows`` as it was before the
hint: the looser bound ``(x - n)^2 / x`` and the pruning reference the best so far only.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np

from triplex.sensors._glrt_kernels import _variance_rows


@numba.njit(cache=True, nogil=True)
def baseline_rows(s_, e, start, k, stat, theta, lam, logs):  # type: ignore[no-untyped-def]
    """The kernel before issue 20 (m = 1, V = 1), counting its logarithms in ``logs``."""
    w = s_.shape[1]
    slot0 = k % w
    for row in range(s_.shape[0]):
        qv = e[row, 0] * e[row, 0]
        sr = s_[row]
        sr[slot0] = 0.0
        for s in range(w):
            sr[s] += qv
        hi_age = min(k - start[row], w - 1)
        best, best_s, best_lam = -np.inf, -1, 0.0
        for seg in range(2):
            if seg == 0:
                s0, s1, top = max(0, slot0 - hi_age), slot0 + 1, slot0
            else:
                s0, s1, top = max(slot0 + 1, slot0 + w - hi_age), w, slot0 + w
            for s in range(s0, s1):
                n = float(top - s + 1)
                x = sr[s]
                if x > n:
                    if (x - n) * (x - n) * (1.0 + 1e-9) <= best * x:
                        continue
                    lm = x / n
                    v = n * (lm - 1.0 - np.log(lm))
                    logs[0] += 1
                else:
                    v = 0.0
                if v > best:
                    best, best_s, best_lam = v, s, x / n
        age = slot0 - best_s if best_s <= slot0 else slot0 - best_s + w
        stat[row], theta[row], lam[row] = best, k - age, best_lam


def count_logs(sr: np.ndarray, hint: int, k: int, start: int, w: int) -> int:
    """Logarithms the current kernel takes for one row at step ``k`` (its candidate loop)."""
    slot0 = k % w
    hi_age = min(k - start, w - 1)
    ref, logs, best = -np.inf, 0, -np.inf
    if 0 <= hint < w:
        age_h = slot0 - hint if hint <= slot0 else slot0 - hint + w
        if age_h <= hi_age and sr[hint] > age_h + 1.0:
            lm = sr[hint] / (age_h + 1.0)
            ref, logs = (age_h + 1.0) * (lm - 1.0 - np.log(lm)), 1
    for s0, s1, top in ((max(0, slot0 - hi_age), slot0 + 1, slot0),
                        (max(slot0 + 1, slot0 + w - hi_age), w, slot0 + w)):  # fmt: skip
        for s in range(s0, s1):
            n, x = float(top - s + 1), sr[s]
            v = 0.0
            if x > n:
                r = max(best, ref)
                q = (x - n) * (x - n) * (1.0 + 1e-9) + 1e-9 * (x + n)
                if q < np.inf and q <= r * (x + n):
                    continue
                lm = x / n
                v = n * (lm - 1.0 - np.log(lm))
                logs += 1
            best = max(best, v)
    return logs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=10_000)
    ap.add_argument("--window", type=int, default=100)
    ap.add_argument("--steps", type=int, default=200)
    a = ap.parse_args(argv)
    b, w, steps = a.batch, a.window, a.steps
    numba.set_num_threads(1)
    rng = np.random.default_rng(20)
    e = rng.standard_normal((w + steps, b, 1))
    e[w + steps // 2 :, ::4] *= 2.0
    vinv, start = np.ones((1, 1)), np.zeros(b, dtype=np.int64)
    outs = [(np.empty(b), np.empty(b, np.int64), np.empty(b)) for _ in range(2)]
    s_new, s_old = np.zeros((b, w)), np.zeros((b, w))
    hint = np.full(b, -1, dtype=np.int64)
    logs_old = np.zeros(1, dtype=np.int64)
    for t in range(w):  # a full window (steady state)
        _variance_rows(0, b, s_new, e[t], vinv, start, t, hint, *outs[0])
        baseline_rows(s_old, e[t], start, t, *outs[1], logs_old)
    saved = s_new.copy(), hint.copy(), s_old.copy()
    logs_old[0] = 0
    same = True
    logs_new = 0
    for t in range(w, w + steps):  # the outputs and the log counts, once
        for r in range(64):
            sr = s_new[r].copy()
            sr[t % w] = 0.0
            sr += e[t, r, 0] ** 2
            logs_new += count_logs(sr, int(hint[r]), t, 0, w)
        _variance_rows(0, b, s_new, e[t], vinv, start, t, hint, *outs[0])
        baseline_rows(s_old[:64], e[t, :64], start[:64], t, *(o[:64] for o in outs[1]), logs_old)
        baseline_rows(s_old[64:], e[t, 64:], start[64:], t, *(o[64:] for o in outs[1]),
                      np.zeros(1, dtype=np.int64))  # fmt: skip
        same &= all(np.array_equal(x.view(np.uint64) if x.dtype == np.float64 else x,
                                   y.view(np.uint64) if y.dtype == np.float64 else y)
                    for x, y in zip(outs[0], outs[1], strict=True))  # fmt: skip
    logs_per = {"hint": logs_new / (64 * steps), "before": float(logs_old[0]) / (64 * steps)}
    times: dict[str, list[float]] = {"hint": [], "before": []}
    scratch = np.zeros(1, dtype=np.int64)
    for _ in range(5):
        s_new[...], hint[...], s_old[...] = saved
        t0 = time.perf_counter()
        for t in range(w, w + steps):
            _variance_rows(0, b, s_new, e[t], vinv, start, t, hint, *outs[0])
        times["hint"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for t in range(w, w + steps):
            baseline_rows(s_old, e[t], start, t, *outs[1], scratch)
        times["before"].append(time.perf_counter() - t0)
    ns = {k: statistics.median(v) / (b * steps) * 1e9 for k, v in times.items()}
    print(f"variance GLR, W = {w}, B = {b}, {steps} steps, 1 thread")
    print(f"{'kernel':<8} {'ns/row-step':>12} {'logs/row-step':>14}")
    for k in ("before", "hint"):
        print(f"{k:<8} {ns[k]:>12.1f} {logs_per[k]:>14.2f}")
    print(f"speed-up {ns['before'] / ns['hint']:.2f}x, same bits at every step: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
