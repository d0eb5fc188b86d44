"""The identification hold's release (``SystemConfig.identify_release``) against the
two-fail-operative matrices' recovery: per release value, the verdicts of chosen example rows of
a matrix (every cell of each row, the thorough run's draws) and how far the isolation is back
1 s after the last isolation (``isolation_db_recovered``).

Run: ``python benchmarks/hold_release.py [--claim two-fail-operative-channel] [--rows 33,0-9]
[--releases 0.25,0.4,0.5,0.75,1.0] [--seed 2026] [--each]``. ``--rows`` are example indices of
:func:`triplex.claims.matrix.draw_matrix` at 75 per cell (row ``i`` flies the matrix's
disturbance ``i``; row 33 of the channel matrix is the disturbance of its four silent runs on
the release of 1 s: 268.8 N, a second harmonic, a -2.18 g manoeuvre). Prints per release the
verdict counts, the recovered isolation's minimum and 10th percentile over the claimed cells'
runs, and every run that is not operative in a claimed cell (and every silent one); with
``--each`` every claimed run's verdict and recovery. Bad arguments: one line, exit 2.
Writes nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections import Counter

import numpy as np

from triplex.claims.matrix import classify, draw_matrix, get_matrix_claim
from triplex.claims.search import run_examples
from triplex.errors import ConfigError
from triplex.system import reference_system

PER_CELL = 75  # the thorough run's examples per cell: its draws, row for row


def parse_rows(text: str) -> list[int]:
    """``"33,0-9"`` -> ``[33, 0, 1, ..., 9]`` (rows 0 to 74)."""
    out: list[int] = []
    try:
        for part in text.split(","):
            lo, _, hi = part.partition("-")
            out.extend(range(int(lo), int(hi or lo) + 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected rows like 33,0-9, got {text!r}") from None
    if not out or not all(0 <= r < PER_CELL for r in out):
        raise argparse.ArgumentTypeError(f"expected rows 0 to {PER_CELL - 1}, got {text!r}")
    return out


def parse_releases(text: str) -> list[float]:
    """``"0.25,0.4"`` -> ``[0.25, 0.4]`` (s, each at least ``identify_hold``)."""
    hold = reference_system().identify_hold
    try:
        out = [float(r) for r in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds like 0.4,1.0, got {text!r}") from None
    if not all(math.isfinite(r) and r >= hold for r in out):
        raise argparse.ArgumentTypeError(
            f"expected releases >= identify_hold {hold} s, got {text!r}"
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--claim", default="two-fail-operative-channel")
    ap.add_argument("--rows", type=parse_rows, default="33,0-9")
    ap.add_argument("--releases", type=parse_releases, default="0.25,0.4,0.5,0.75,1.0")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--each", action="store_true", help="print every claimed run's recovery")
    a = ap.parse_args()
    try:
        claim = get_matrix_claim(a.claim)
    except ConfigError as e:
        ap.error(str(e))
    cells = claim.cells()
    table = draw_matrix(claim, PER_CELL, a.seed)
    exs = [(i, cell, ex) for i in a.rows for cell, ex in zip(cells, table[i], strict=True)]
    for rel in a.releases:
        system = dataclasses.replace(reference_system(), identify_release=rel)
        runs = run_examples([ex for _, _, ex in exs], system, 3.0)
        count: Counter[str] = Counter()
        rec = []
        bad = []
        for (i, cell, ex), (m, v) in zip(exs, runs, strict=True):
            verdict, why = classify(m, v, ex, claim.plane, 3.0)
            count[verdict] += 1
            if claim.claimed(cell):
                rec.append(m["isolation_db_recovered"])
                if a.each:
                    bad.append(f"  row {i} {cell.first}-{cell.second} gap {cell.gap}: {verdict}, "
                               f"recovered {m['isolation_db_recovered']:.1f} dB")  # fmt: skip
            if verdict != "operative" and claim.claimed(cell) and not a.each:
                bad.append(f"  row {i} {cell.first}-{cell.second} gap {cell.gap}: {verdict}, {why}")
            elif verdict == "silent":
                bad.append(f"  row {i} {cell.first}-{cell.second} gap {cell.gap} (not claimed): "
                           f"silent, {why}")  # fmt: skip
        r = np.array(rec)
        print(
            f"release {rel:g} s: {dict(sorted(count.items()))} of {len(exs)}; claimed cells: "
            f"recovered min {np.nanmin(r):.1f}, p10 {np.nanpercentile(r, 10):.1f} dB",
            flush=True,
        )
        for line in bad:
            print(line)


if __name__ == "__main__":
    main()
