"""The monitor's mean GLR kernel alone, on one thread, rows in cache or not (issue 20).

``python benchmarks/glr_in_cache.py [--rows 64,768,6000]``

``_glrt_kernels._mean_ser`` (W = 100, p = 5: the pair signature at omega_b and 2 omega_b) on
``rows`` rows after a full window, called directly (no Python per row): ns per row-step, three
timings of 180 steps each. A few hundred rows keep their window sums (4 KB each) in cache; 6,000
rows (24 MB) stream them from memory every step, as the batched engine does at B = 2,000.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from triplex.sensors import _glrt_kernels as g
from triplex.sensors.glrt import GLRDetector, harmonic_signature


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", default="64,768,6000")
    a = ap.parse_args(argv)
    try:
        sizes = [int(x) for x in a.rows.split(",")]
    except ValueError:
        ap.error(f"--rows: expected a comma list of integers, got {a.rows!r}")
    if not sizes or min(sizes) < 1:
        ap.error("--rows: expected row counts >= 1")
    numba.set_num_threads(1)
    w = 100
    det = GLRDetector(w, 40.0, 1.0, harmonic_signature(w, 5e-4, [135.72, 271.44]))
    det.update(np.zeros((1, 1)))
    gvr, cir, ctr, identr = det._gvr, det._cir, det._ctr, det._identr
    for rows in sizes:
        rng = np.random.default_rng(0)
        d, start = np.zeros((rows, 5, w)), np.zeros(rows, np.int64)
        stat, th, nu = np.empty(rows), np.empty(rows, np.int64), np.empty((rows, 5))
        e = rng.standard_normal((300, rows, 1))
        for k in range(120):
            g._mean_ser(d, e[k], gvr, cir, ctr, identr, start, k, stat, th, nu)
        out = []
        for _ in range(3):
            t0 = time.perf_counter()
            for k in range(120, 300):
                g._mean_ser(d, e[k], gvr, cir, ctr, identr, start, k, stat, th, nu)
            out.append((time.perf_counter() - t0) / 180 / rows * 1e9)
        print(f"{rows} rows: {' '.join(f'{x:.0f}' for x in out)} ns per row-step, 1 thread")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
