"""Detection delay and isolation before/after, per fault kind, from ``simulate`` over 100 seeds.

Run: ``python benchmarks/fault_table.py [--seeds 100] [--out fault_table.json]``. Each kind is
injected at 1.0 s (a stuck gain word at 0.35 s, while the identification still moves the gains)
in channel ``seed % 3 + 1`` of its own run; runs are 2.5 s long, with the paper's excitation,
sensor noise and 12-bit converters. Prints median and 95th percentile of the detection delay,
the fraction detected and correctly isolated, wrong isolations, and the median isolation (dB) in
the 0.25 s before the fault, from 0.3 s after it, and over the last 0.5 s of the run.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from typing import Any

import numpy as np

from faults import REFERENCE_SIZES, Fault, reference_onset
from triplex.system import reference_system, simulate

KINDS = REFERENCE_SIZES
PLANES = ("sensor", "controller", "actuator")


def run_kind(plane: str, kind: str, params: Any, seeds: list[int]) -> dict[str, float]:
    n = len(seeds)
    at0 = reference_onset(plane, kind)
    ch = np.array([s % 3 + 1 for s in seeds])
    faults = []
    for c in (1, 2, 3):
        at = np.where(ch == c, at0, np.inf)
        faults.append(Fault(plane, c, kind, at=at, **params))
    r = simulate(reference_system(), faults, duration=2.5, seeds=seeds)
    m = r.metrics
    rows = np.arange(n)
    det = np.stack([m[f"{plane}.{c}.detected_at"] for c in (1, 2, 3)], 1)[rows, ch - 1]
    iso = np.stack([m[f"{plane}.{c}.isolated"] for c in (1, 2, 3)], 1)[rows, ch - 1]
    wrong = np.zeros(n)
    for p in PLANES:
        for c in (1, 2, 3):
            wrong += m[f"{p}.{c}.isolated"] * ~((p == plane) & (ch == c))
    lab = [f"{plane}.{c}.{kind}" for c in (1, 2, 3)]
    before = np.stack([m[f"{x}.isolation_db_before"] for x in lab], 1)[rows, ch - 1]
    after = np.stack([m[f"{x}.isolation_db_after"] for x in lab], 1)[rows, ch - 1]
    peak = np.stack([m[f"{x}.peak_force_n"] for x in lab], 1)[rows, ch - 1]
    delay = det - at0
    ok = np.isfinite(delay)
    return {
        "runs": n,
        "detected": float(ok.mean()),
        "isolated_right": float(iso.mean()),
        "wrong_isolations": float(wrong.sum()),
        "delay_median_ms": float(np.median(delay[ok]) * 1e3) if ok.any() else float("nan"),
        "delay_p95_ms": float(np.percentile(delay[ok], 95) * 1e3) if ok.any() else float("nan"),
        "before_db": float(np.nanmedian(before)),
        "after_db": float(np.nanmedian(after)),
        "final_db": float(np.median(m["isolation_db"])),
        "peak_force_n_max": float(np.nanmax(peak)),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    seeds = list(range(args.seeds))
    t0 = time.perf_counter()
    free = simulate(reference_system(), [], duration=2.5, seeds=seeds).metrics
    table: dict[str, dict[str, float]] = {
        "fault-free": {
            "runs": len(seeds),
            "final_db": float(np.median(free["isolation_db"])),
            "final_db_p5": float(np.percentile(free["isolation_db"], 5)),
        }
    }
    for (plane, kind), params in KINDS.items():
        table[f"{plane}.{kind}"] = run_kind(plane, kind, params, seeds)
        print(f"{plane}.{kind} done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    head = (
        f"{'kind':<26}{'det':>6}{'iso':>6}{'wrong':>6}{'med ms':>8}{'p95 ms':>8}"
        f"{'before':>8}{'after':>8}{'final':>8}{'peak N':>8}"
    )
    print(head)
    for name, row in table.items():
        if name == "fault-free":
            p5 = row["final_db_p5"]
            print(f"{name:<26}{'':>50}{row['final_db']:>8.1f}   (5th pct {p5:.1f})")
            continue
        print(
            f"{name:<26}{row['detected']:>6.2f}{row['isolated_right']:>6.2f}"
            f"{row['wrong_isolations']:>6.0f}{row['delay_median_ms']:>8.1f}{row['delay_p95_ms']:>8.1f}"
            f"{row['before_db']:>8.1f}{row['after_db']:>8.1f}{row['final_db']:>8.1f}"
            f"{row['peak_force_n_max']:>8.1f}"
        )
    if args.out:
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(args.out)) or ".")
        with os.fdopen(fd, "w") as f:
            json.dump(table, f, indent=2)
        os.replace(tmp, args.out)
    print(f"total {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
