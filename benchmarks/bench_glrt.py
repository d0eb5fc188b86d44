"""Plane-1 measurements: GLR false-alarm rate vs theory, detection delays, O(W) vs O(W^2) speed.

Run: ``python benchmarks/bench_glrt.py`` (seeded; about a minute on 2 cores). Prints tables.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.stats

from triplex.quantizer import Quantizer
from triplex.sensors.glrt import GLRDetector, calibrate_threshold, glr_threshold, harmonic_signature
from triplex.sensors.monitor import SensorMonitor

OMEGA, DT = 135.72, 5e-4


def false_alarm_table() -> None:
    w, runs, steps = 50, 2000, 249
    print(f"\nGLR per-step false-alarm rate, G = I, W = {w}, {runs} runs x {steps - w + 1} steps")
    print(f"{'threshold':>9} {'chi2 tail':>10} {'W x tail':>9} {'measured':>9}")
    rng = np.random.default_rng(1)
    e = rng.standard_normal((steps, runs))
    for tail in (1e-2, 1e-3, 1e-4):
        eps = glr_threshold(tail, 1)
        det = GLRDetector(w, eps, 1.0)
        hits = n = 0
        for t in range(steps):
            r = det.update(e[t])
            if t >= w - 1:
                hits += int(np.count_nonzero(r.statistic >= eps))
                n += runs
        print(f"{eps:9.2f} {tail:10.1e} {w * tail:9.1e} {hits / n:9.2e}")


def delay_table() -> None:
    w, runs, theta = 50, 4000, 60
    cal = calibrate_threshold(GLRDetector(w, 1.0, 1.0), 1e-3, n_runs=4000, n_steps=150, seed=2)
    print(
        "\nGLR bias-jump delay (alarm update minus jump update; 0 = the first jumped sample), "
        f"G = I, W = {w}, threshold "
        f"{cal.threshold:.2f} calibrated to 1e-3 per step ({cal.n_samples} samples; chi2 1e-3: "
        f"{cal.per_candidate:.2f}, Bonferroni: {cal.bonferroni:.2f})"
    )
    print("(detected: alarmed within W samples, among runs without a false alarm before the jump)")
    print(f"{'jump':>6} {'median':>7} {'p95':>5} {'detected':>9} {'early FA':>9} {'theory':>8}")
    rng = np.random.default_rng(3)
    for size in (2.0, 4.0, 8.0):
        det = GLRDetector(w, cal.threshold, 1.0)
        for t in range(theta + w):
            r = det.update(rng.standard_normal(runs) + (size if t >= theta else 0.0))
        early = r.alarm & (r.alarm_time < theta)
        ok = r.alarm & (r.alarm_time >= theta)
        delay = np.where(ok, r.alarm_time - theta, np.inf)[~early]
        # theory: median first n with P(l(true theta) >= eps) >= 1/2 (an upper bound)
        med = next(
            (n for n in range(1, w) if scipy.stats.ncx2.sf(cal.threshold, 1, size**2 * n) >= 0.5),
            w,
        )
        print(
            f"{size:4.0f} s {np.median(delay):7.0f} {np.quantile(delay, 0.95):5.0f} "
            f"{ok.sum() / (~early).sum():9.3f} {early.mean():9.3f} {'<= ' + str(med - 1):>8}"
        )


def monitor_table() -> None:
    runs, onset, steps = 200, 200, 400
    print(
        f"\nSensorMonitor isolation delay (samples, 2 kHz), default config, {runs} runs per "
        "fault, Delta = 1.8 mm at 21.6 Hz + 10% 2nd harmonic, 12-bit ADC"
    )
    print(f"{'fault':>12} {'median':>7} {'p95':>5} {'right sensor':>13} {'wrong':>6}")
    rng = np.random.default_rng(4)
    q = Quantizer(12, 5e-3)
    t = np.arange(steps) * DT
    for kind in ("bias 40um", "zero", "stuck", "drift", "noise x10", "zero 8um"):
        amp = 8e-6 if kind == "zero 8um" else 1.8e-3
        ph = rng.uniform(0, 2 * np.pi, (runs, 1))
        delta = amp * np.sin(OMEGA * t + ph) + 0.1 * amp * np.sin(2 * OMEGA * t + 2 * ph)
        y = delta[:, :, None] + 5e-6 * rng.standard_normal((runs, steps, 3))
        s = rng.integers(0, 3, runs)
        rows = np.arange(runs)
        if kind == "bias 40um":
            y[rows, onset:, s] += 40e-6
        elif kind == "drift":
            y[rows, onset:, s] += 0.05 * (t[onset:] - t[onset])
        elif kind == "noise x10":
            y[rows, onset:, s] += 50e-6 * rng.standard_normal((runs, steps - onset))
        y = q.quantize(y)
        if kind.startswith("zero"):
            y[rows, onset:, s] = 0.0
        elif kind == "stuck":
            y[rows, onset:, s] = y[rows, onset - 1, s][:, None]
        mon = SensorMonitor()
        for k in range(steps):
            r = mon.update(y[:, k])
        right = r.isolated[rows, s]
        wrong = r.isolated.sum(axis=1) - right
        delay = np.where(right, r.isolated_at[rows, s] - onset, np.inf)
        print(
            f"{kind:>12} {np.median(delay):7.0f} {np.quantile(delay, 0.95):5.0f} "
            f"{right.mean():13.3f} {int(wrong.sum()):6d}"
        )


def _naive_step(hist: np.ndarray, gv: np.ndarray, cinv: np.ndarray) -> np.ndarray:
    """Recompute every candidate's d from the last W innovations: O(W^2) per step."""
    w = gv.shape[0]
    best = np.full(hist.shape[0], -np.inf)
    for a in range(w):
        d = np.einsum("ipm,bim->bp", gv[: a + 1], hist[:, w - 1 - a :])
        best = np.maximum(best, np.einsum("bp,pq,bq->b", d, cinv[a], d))
    return best


def speed_table() -> None:
    print(
        "\nO(W) recursive update (compiled kernel) vs O(W^2) recomputation (numpy), same run, "
        "2 cores"
    )
    print(f"{'runs':>6} {'W':>4} {'p':>2} {'O(W) us/step':>13} {'O(W^2) us/step':>15} {'ratio':>6}")
    rng = np.random.default_rng(5)
    for runs, w, sig in ((1000, 50, None), (1000, 50, "harm"), (100, 200, None)):
        g = None if sig is None else harmonic_signature(w, DT, [OMEGA, 2 * OMEGA])
        det = GLRDetector(w, 1e9, 1.0, g)
        gv = det.signature.transpose(0, 2, 1)
        cinv = np.linalg.pinv(det.information, rcond=1e-9, hermitian=True)
        e = rng.standard_normal((3 * w, runs))
        for t in range(w):
            det.update(e[t])
        n = 2 * w
        t0 = time.perf_counter()
        for t in range(w, 3 * w):
            stat = det.update(e[t]).statistic
        rec = (time.perf_counter() - t0) / n
        t0 = time.perf_counter()
        for t in range(w, 3 * w):
            naive = _naive_step(e[t - w + 1 : t + 1].T[:, :, None], gv, cinv)
        nai = (time.perf_counter() - t0) / n
        np.testing.assert_allclose(naive, stat, rtol=1e-6)  # both compute the same statistic
        print(f"{runs:6d} {w:4d} {det.dof:2d} {rec * 1e6:13.1f} {nai * 1e6:15.1f} {nai / rec:6.1f}")


if __name__ == "__main__":
    false_alarm_table()
    delay_table()
    monitor_table()
    speed_table()
