"""Rare false alarms and missed detections of plane 1's tests: importance sampling against brute
force, in the same run (issue 21, points 1-3, at the detector level).

``python benchmarks/rare.py [--quick] [--json FILE]``

1. ``glr``: triplex's mean GLR (``G = I``, W = 50) on white Gaussian innovations, the per-step
   false-alarm probability at thresholds 11.2, 15.9 and 20.7 (rates near 1e-2, 1e-3, 1e-4;
   the thresholds are the brute-force quantiles of a first run of 1.9e6 steps). Brute force:
   runs of 1000 steps, every step with a full window a sample (the runs' fractions give the
   interval, batch means); importance sampling: runs of 50 steps, the event at the last, under
   the dominating-point mixture (:func:`triplex.rare.jump_tilt`, 100 components). Printed: both
   estimates with 95 % intervals, relative errors, whether the weighted estimate is inside the
   brute-force interval and their difference in combined standard errors, and the ratios of
   samples (runs), run-steps and wall time.

   The weighted runs per level (:data:`GLR_LEVELS`, :data:`PAIR_LEVELS`) are chosen so that the
   weighted standard error is at most 0.7 of brute force's. "Inside the brute-force interval"
   is then a test a correct estimator passes at least 89 % of the time (``|z| < 1.96 / sqrt(1 +
   r^2)`` for the ratio ``r`` of the standard errors). With the 4000 runs of the lowest level
   at every level, the weighted estimate's relative error stays 4 % while brute force's falls
   to 0.8 % near 1e-2 (``r`` = 4.75), and "inside" would pass a correct estimator 31 % of the
   time: it would test its precision, not its correctness. Near 1e-2 the weighted runs
   therefore cost about as many run-steps as brute force; at the lowest level, where the
   comparison matters, 100 times fewer (both tests: 20,000 brute-force runs of 1000 steps
   against 4000 weighted runs of 50).
2. ``pair``: the same for the sensor monitor's pairs (:class:`~triplex.sensors.monitor.
   SensorMonitor` with the bias signature alone, no variance test; three sensors' 5 um noise;
   any pair alarming), thresholds 13.25, 18.0, 23.7.
3. ``run``: a false alarm anywhere in a run of 200 steps (0.1 s at 2 kHz) at thresholds 44 and
   52, where it is near 1e-7 and 2e-9 per run: the weighted estimate, its relative error and
   effective sample size, the runs and wall time it took; then brute force for the same wall
   time and the 95 % upper bound it gives (its runs had no alarm), and the ratio of the two
   upper bounds. Rates per flight hour from the run length.
4. ``miss``: a 3.5-sigma bias for 8 samples missed (no alarm within 7 samples of its onset):
   the cross-entropy tilt, the estimate, and the noncentral chi-square bound.

Speeds are only ratios measured in this run (README rule); the absolute times are printed to
show where the ratios come from.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np
import scipy.stats

from triplex.rare import (
    CrossEntropy,
    Estimate,
    binomial_estimate,
    cross_entropy,
    estimate_event,
    fault_score,
    glr_statistics,
    jump_tilt,
    monitor_trace,
    pair_functionals,
    per_step_estimate,
    run_seeds,
    standard_normals,
)
from triplex.sensors.glrt import GLRDetector
from triplex.sensors.monitor import SensorMonitorConfig

W = 50
GLR_LEVELS = ((11.2, 400_000), (15.9, 60_000), (20.7, 4000))
"""The GLR's thresholds (per-step rates near 1e-2, 1e-3, 1e-4) and weighted runs at each."""
PAIR_LEVELS = ((13.25, 300_000), (18.0, 40_000), (23.7, 4000))
"""The pairs' thresholds and weighted runs at each."""


def _row(name: str, e: Estimate) -> dict[str, Any]:
    return {
        "what": name, "p": e.p, "interval": list(e.interval), "upper": e.upper,
        "rel_error": e.rel_error, "ess": e.ess, "ess_events": e.ess_events,
        "max_share": e.max_share, "runs": e.runs, "events": e.events,
        "rate_per_hour": e.rate_per_hour, "rate_upper": e.rate_upper,
    }  # fmt: skip


def _show(name: str, e: Estimate, runs: int, steps: int, secs: float) -> None:
    lo, hi = e.interval
    print(
        f"  {name:<10} p = {e.p:.3e} [{lo:.3e}, {hi:.3e}]  rel. error {e.rel_error:6.1%}  "
        f"ESS(events) {e.ess_events:9.1f}  runs {runs:>10,}  run-steps {runs * steps:>12,}  "
        f"{secs:6.2f} s"
    )


def _level(
    name: str, eps: float, bf_fn: Any, is_fn: Any, bf_runs: int, bf_steps: int, is_runs: int
) -> dict[str, Any]:
    t0 = time.perf_counter()
    bf = bf_fn(eps, bf_runs, bf_steps)
    t_bf = time.perf_counter() - t0
    t0 = time.perf_counter()
    e = is_fn(eps, is_runs)
    t_is = time.perf_counter() - t0
    samples = bf_runs * (bf_steps - W + 1)
    print(f" {name} eps = {eps}")
    _show("brute", bf, samples, 1, t_bf)
    _show("weighted", e, is_runs, W, t_is)
    inside = bf.interval[0] <= e.p <= bf.interval[1]
    z = (e.p - bf.p) / float(np.hypot(e.se, bf.se))
    print(
        f"  inside the brute-force interval: {inside}; difference {z:+.2f} combined standard "
        f"errors; brute force / weighted: samples "
        f"{samples / is_runs:,.0f}x, run-steps {bf_runs * bf_steps / (is_runs * W):,.1f}x, "
        f"wall {t_bf / t_is:,.1f}x"
    )
    return {
        "eps": eps, "brute": _row("brute", bf), "weighted": _row("weighted", e),
        "inside": inside, "z": z, "brute_s": t_bf, "weighted_s": t_is,
        "sample_ratio": samples / is_runs, "run_step_ratio": bf_runs * bf_steps / (is_runs * W),
    }  # fmt: skip


def _glr_bf(eps: float, runs: int, steps: int) -> Estimate:
    det = GLRDetector(W, eps, 1.0)
    out = []
    for c in range(0, runs, 1000):
        z = standard_normals(run_seeds(100 + c, min(1000, runs - c), stage=9), steps, 1)
        out.append(glr_statistics(det, z)[:, W - 1 :] >= eps)
    return per_step_estimate(np.concatenate(out))


def _glr_is(eps: float, runs: int) -> Estimate:
    det = GLRDetector(W, eps, 1.0)
    return estimate_event(lambda z: glr_statistics(det, z)[:, -1], eps, jump_tilt(W, eps, W),
                          W, runs, entropy=10)  # fmt: skip


def _pair_cfg(eps: float) -> SensorMonitorConfig:
    return SensorMonitorConfig(window=W, harmonics=(), variance_test=False, lsb=0.0,
                               threshold=eps, analytical=False)  # fmt: skip


def _pair_bf(eps: float, runs: int, steps: int) -> Estimate:
    cfg = _pair_cfg(eps)
    out = []
    for c in range(0, runs, 1000):
        z = standard_normals(run_seeds(200 + c, min(1000, runs - c), stage=9), steps, 3)
        out.append(monitor_trace(cfg, z).pair_alarm[:, W - 1 :].any(axis=2))
    return per_step_estimate(np.concatenate(out))


def _pair_is(eps: float, runs: int) -> Estimate:
    cfg = _pair_cfg(eps)
    tilt = jump_tilt(W, eps, W, functionals=pair_functionals(cfg.noise_std),
                     variance=cfg.pair_noise_var)  # fmt: skip

    def score(z: np.ndarray) -> np.ndarray:
        return monitor_trace(cfg, z).pair_alarm[:, -1].any(axis=1).astype(float)

    return estimate_event(score, 1.0, tilt, W, runs, entropy=11)


def _times(x: float) -> str:
    return f"{x:,.0f}x" if x >= 10 else f"{x:.2f}x"


def _table(out: dict[str, Any]) -> None:
    """The per-step levels as the markdown table of ``docs/explanation/rare-events.md``."""
    print("\n| test | threshold | brute force | weighted (runs, rel. error) | inside | difference "
          "| fewer samples, run-steps |\n| --- | --- | --- | --- | --- | --- | --- |")  # fmt: skip
    for test in ("glr", "pair"):
        for r in out[test]:
            b, w = r["brute"], r["weighted"]
            print(
                f"| {test} | {r['eps']} | {b['p']:.3g} [{b['interval'][0]:.3g}, "
                f"{b['interval'][1]:.3g}] | {w['p']:.3g} ({w['runs']:,}, {w['rel_error']:.1%}) | "
                f"{'yes' if r['inside'] else 'no'} | {r['z']:+.2f} se | "
                f"{r['sample_ratio']:,.0f}x, {_times(r['run_step_ratio'])} |"
            )


def per_run(quick: bool, eps: float) -> dict[str, Any]:
    """A false alarm anywhere in a run of 200 steps at threshold ``eps``, and brute force of
    the same wall time."""
    n, dt = 200, 5e-4
    runs = 1000 if quick else 4000
    det = GLRDetector(W, eps, 1.0)
    tilt = jump_tilt(W, eps, n, ends=range(n))
    t0 = time.perf_counter()
    e = estimate_event(lambda z: glr_statistics(det, z).max(axis=1), eps, tilt, n, runs,
                       entropy=12, run_seconds=n * dt,
                       weight_bound=tilt.halfspace_weight_bound())  # fmt: skip
    t_is = time.perf_counter() - t0
    # brute force for the same wall time, in chunks of 2000 runs (one generator per chunk:
    # cheaper than a seed per run, so brute force is not slowed by the replayable seeding)
    t0, done, hits, c = time.perf_counter(), 0, 0, 0
    while time.perf_counter() - t0 < t_is:
        z = np.random.default_rng(np.random.SeedSequence(13, spawn_key=(c,))).standard_normal(
            (2000, n, 1)
        )
        hits += int((glr_statistics(det, z).max(axis=1) >= eps).sum())
        done, c = done + 2000, c + 1
    t_bf = time.perf_counter() - t0
    bf = binomial_estimate(hits, done, run_seconds=n * dt)
    print(f" per run of {n} steps ({n * dt} s), eps = {eps}, {tilt.components} components")
    _show("weighted", e, runs, n, t_is)
    _show("brute", bf, done, n, t_bf)
    print(
        f"  per flight hour: weighted {e.rate_per_hour:.3e}/h, 95 % upper {e.rate_upper:.3e}/h; "
        f"brute force of the same wall time ({hits} alarms in {done:,} runs) "
        f"95 % upper {bf.rate_upper:.3e}/h; ratio of the upper bounds "
        f"{bf.upper / e.upper:,.0f}x"
    )
    return {"steps": n, "eps": eps, "weighted": _row("weighted", e), "brute": _row("brute", bf),
            "weighted_s": t_is, "brute_s": t_bf, "upper_ratio": bf.upper / e.upper}  # fmt: skip


def missed(quick: bool) -> dict[str, Any]:
    """A 3.5-sigma bias for 8 samples, missed within its delay (W = 50, eps = 20.7)."""
    eps, size, onset, delay = 20.7, 3.5, 60, 7
    n = onset + delay + 1
    score = fault_score(GLRDetector(W, eps, 1.0), size, onset)
    bound = float(scipy.stats.ncx2.cdf(eps, 1, size**2 * (delay + 1)))
    t0 = time.perf_counter()
    ce = cross_entropy(score, -eps, n, onset, n, settings=CrossEntropy(runs=1000), entropy=14)
    e = estimate_event(score, -eps, ce.tilt, n, 1000 if quick else 4000, entropy=15)
    secs = time.perf_counter() - t0
    print(f" missed: {size} sigma for {delay + 1} samples, eps = {eps}")
    print(f"  cross-entropy: shift {float(ce.shift[0]):.3f}, levels "
          f"{[round(x, 2) for x in ce.levels]}, {ce.runs} pilot runs")  # fmt: skip
    _show("weighted", e, e.runs, n, secs)
    print(f"  closed-form bound (the true onset's candidate): {bound:.3e}; below it: "
          f"{e.interval[1] <= bound}")  # fmt: skip
    return {"weighted": _row("weighted", e), "bound": bound, "shift": float(ce.shift[0]),
            "levels": list(ce.levels), "pilot_runs": ce.runs, "seconds": secs}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke run)")
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--table", action="store_true", help="print the per-step levels as markdown")
    args = ap.parse_args()
    q = args.quick
    out: dict[str, Any] = {"glr": [], "pair": []}
    print("mean GLR, W = 50, per step")
    for eps, n in GLR_LEVELS:
        out["glr"].append(_level("glr", eps, _glr_bf, _glr_is, 2000 if q else 20000, 1000,
                                 max(500, n // 100) if q else n))  # fmt: skip
    print("sensor monitor pairs, W = 50, any pair per step")
    for eps, n in PAIR_LEVELS:
        out["pair"].append(_level("pair", eps, _pair_bf, _pair_is, 1000 if q else 20000, 1000,
                                  max(500, n // 100) if q else n))  # fmt: skip
    if args.table:
        _table(out)
    print("false alarm per run")
    out["run"] = [per_run(q, eps) for eps in (44.0, 52.0)]
    print("missed detection")
    out["miss"] = missed(q)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
