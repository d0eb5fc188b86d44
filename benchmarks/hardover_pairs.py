"""Two hardovers of the same polarity in two lanes, as the two-fail-operative matrix draws them
(:func:`triplex.claims.matrix.draw_cell_example`, each gap class), the second given the first's
polarity: how many runs are operative, and how far isolation is back 1 s after the second
shutdown (``isolation_db_recovered``).

Run: ``python benchmarks/hardover_pairs.py [--disturbances 20] [--entropy 1]``. Per drawn
disturbance (:func:`triplex.claims.draw.draw_disturbance`) one example of each gap class (the
same sample, 0-50 ms, 50-500 ms), 3 s runs in one batch; prints every run that is not operative
or recovers to less than 45 dB (its verdict by :func:`triplex.claims.matrix.classify`, the
disturbance and the onsets), then the verdict counts and the recovered isolation's minimum,
10th percentile and median. Writes nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections import Counter

import numpy as np

from triplex.claims.draw import draw_disturbance
from triplex.claims.matrix import GAPS, Cell, classify, draw_cell_example
from triplex.claims.search import run_examples
from triplex.claims.space import Example
from triplex.system import reference_system


def examples(n: int, entropy: int) -> list[Example]:
    """``n`` disturbances x the gap classes, both hardovers of the first's polarity."""
    rng = np.random.default_rng(entropy)
    out = []
    for _ in range(n):
        d = draw_disturbance(rng)
        for g in range(len(GAPS)):
            ex = draw_cell_example(rng, "actuator", Cell("hardover", "hardover", g), d)
            a, b = ex.faults
            out.append(dataclasses.replace(ex, faults=(a, dataclasses.replace(b, params=a.params))))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--disturbances", type=int, default=20)
    ap.add_argument("--entropy", type=int, default=1)
    a = ap.parse_args()
    exs = examples(a.disturbances, a.entropy)
    runs = run_examples(exs, reference_system(), 3.0)
    count: Counter[str] = Counter()
    for i, (ex, (m, v)) in enumerate(zip(exs, runs, strict=True)):
        verdict, why = classify(m, v, ex, "actuator", 3.0)
        count[verdict] += 1
        rec = m["isolation_db_recovered"]
        if verdict != "operative" or rec < 45.0:
            f1, f2 = ex.faults
            print(f"#{i} {verdict:9s} recovered {rec:5.1f} dB, end {m['isolation_db']:5.1f} dB "
                  f"| {ex.disturbance} | onsets {f1.at} {f2.at} {why}")  # fmt: skip
    rec = np.array([m["isolation_db_recovered"] for m, _ in runs])
    print(
        f"{dict(count)} of {len(exs)}; recovered min {np.nanmin(rec):.1f}, "
        f"p10 {np.nanpercentile(rec, 10):.1f}, median {np.nanmedian(rec):.1f} dB"
    )


if __name__ == "__main__":
    main()
