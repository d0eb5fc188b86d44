"""Benchmark 1: the batched Kalman step against filterpy, on the same numbers.

Two models: the sensor monitor's pair filter (one state, the pair bias, ``Q = 0``) and a
constant-velocity tracker (two states, one measurement). For B = 1, 100 and 10,000 filters,
``triplex.KalmanFilter.predict`` + ``update`` on the whole batch against filterpy's
``KalmanFilter.predict`` + ``update`` looped over the filters. filterpy's cost per filter-step does
not depend on B (one object per filter), so it is timed on ``min(B, 200)`` filters and reported
per filter-step. Both run the same measurements from the same start, and the states and
covariances are compared at the end (``max_abs_diff``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from filterpy.kalman import KalmanFilter as FilterpyKF

from triplex import KalmanFilter

from ._harness import fmt, stats, table, timed

MODELS: dict[str, dict[str, Any]] = {
    "pair bias (n=1, m=1)": {
        "F": [[1.0]], "H": [[1.0]], "Q": [[0.0]], "R": [[5e-11]], "P0": [[1e-8]],
    },
    "constant velocity (n=2, m=1)": {
        "F": [[1.0, 5e-4], [0.0, 1.0]], "H": [[1.0, 0.0]],
        "Q": [[1e-6, 0.0], [0.0, 1e-4]], "R": [[1e-2]], "P0": [[1.0, 0.0], [0.0, 1.0]],
    },
}  # fmt: skip


def _filterpy(model: dict[str, Any], n: int) -> list[FilterpyKF]:
    fs = []
    for _ in range(n):
        f = FilterpyKF(dim_x=len(model["F"]), dim_z=len(model["H"]))
        f.F, f.H = np.array(model["F"]), np.array(model["H"])
        f.Q, f.R, f.P = np.array(model["Q"]), np.array(model["R"]), np.array(model["P0"])
        fs.append(f)
    return fs


def run(quick: bool = False, repeat: int = 5) -> dict[str, Any]:
    batches = (1, 10) if quick else (1, 100, 10_000)
    steps = 5 if quick else 50
    rng = np.random.default_rng(0)
    rows, out = [], []
    for name, model in MODELS.items():
        for b in batches:
            z = rng.standard_normal((steps, b, 1))
            kf = KalmanFilter(model["F"], model["H"], model["Q"], model["R"], P0=model["P0"],
                              batch=b)  # fmt: skip

            def ours(kf: KalmanFilter = kf, z: np.ndarray = z) -> None:
                kf.reset()
                for t in range(steps):
                    kf.predict()
                    kf.update(z[t])

            nf = min(b, 200)
            fp = _filterpy(model, nf)

            def theirs(fp: list[FilterpyKF] = fp, z: np.ndarray = z, model: dict[str, Any] = model
                       ) -> None:  # fmt: skip
                for i, f in enumerate(fp):
                    f.x = np.zeros((f.dim_x, 1))
                    f.P = np.array(model["P0"])
                    for t in range(steps):
                        f.predict()
                        f.update(z[t, i])

            t_ours = stats(timed(ours, repeat), 1e9 / (steps * b))
            t_fp = stats(timed(theirs, max(1, repeat // 2)), 1e9 / (steps * nf))
            diff = max(
                float(np.max(np.abs(kf.x[i] - f.x[:, 0])) + np.max(np.abs(kf.P[i] - f.P)))
                for i, f in enumerate(fp)
            )
            ratio = t_fp["median"] / t_ours["median"]
            rows.append([name, b, fmt(t_ours, 2), fmt(t_fp, 0), f"{ratio:,.0f}x", f"{diff:.1e}"])
            out.append({"model": name, "batch": b, "triplex_ns": t_ours, "filterpy_ns": t_fp,
                        "speedup": ratio, "max_abs_diff": diff})  # fmt: skip
    print(table(
        "\n1. Kalman step (predict + update), ns per filter-step, median [min-max]",
        ["model", "B", "triplex", "filterpy", "ratio", "max |diff|"], rows,
    ))  # fmt: skip
    return {"kalman": out}
