"""Plane 2's stuck gain word: detection by the node's comparison alone and with each processor's
in-lane check (:class:`~triplex.system.config.SystemConfig`, ``stuck_frames``, ``stuck_lsb``).

Run: ``python benchmarks/stuck_words.py [--runs 96]``. One ``stuck`` controller fault per run, in
a random processor at a random onset in [0.35, 1.2] s (the identification moves the gains from
0.3 s on, by less and less as it converges), runs of 1.6 s; the same runs with the check off
(``stuck_frames=0``: comparison alone) and with several ``stuck_lsb``. Prints, per setting, the
fraction of stuck words detected and isolated, wrong isolations, the detection delay
percentiles and the isolation; writes nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

import triplex
from triplex import Fault


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=96)
    a = ap.parse_args()
    n = a.runs
    rng = np.random.default_rng(1)
    ch = rng.integers(1, 4, n)
    at = rng.uniform(0.35, 1.2, n)
    faults = [Fault("controller", c, "stuck", at=np.where(ch == c, at, np.inf)) for c in (1, 2, 3)]
    rows = np.arange(n)
    for frames, lsb in [(0, 1), (4, 1), (4, 2), (4, 4)]:
        t0 = time.perf_counter()
        system = dataclasses.replace(triplex.reference_system(), stuck_frames=frames, stuck_lsb=lsb)
        m = triplex.simulate(system, faults, duration=1.6, seeds=range(n)).metrics
        det = np.stack([m[f"controller.{c}.detected_at"] for c in (1, 2, 3)])[ch - 1, rows]
        iso = np.stack([m[f"controller.{c}.isolated"] for c in (1, 2, 3)])[ch - 1, rows]
        wrong = sum(
            int(((m[f"controller.{c}.isolated"] == 1) & (ch != c)).sum()) for c in (1, 2, 3)
        )
        delay = (det - at) * 1e3
        name = "comparison alone" if frames == 0 else f"stuck_frames={frames}, stuck_lsb={lsb}"
        print(
            f"{name}: detected {np.isfinite(det).mean():.2f}, isolated {iso.mean():.2f}, wrong "
            f"isolations {wrong}; delay p50 {np.nanpercentile(delay, 50):.1f} ms, p99 "
            f"{np.nanpercentile(delay, 99):.1f} ms; isolation_db min "
            f"{m['isolation_db'].min():.1f} ({n} runs, {time.perf_counter() - t0:.0f} s)"
        )


if __name__ == "__main__":
    main()
