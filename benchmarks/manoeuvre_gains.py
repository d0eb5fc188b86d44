"""What the identification does in one matrix example's manoeuvre: the voted gain words at every
identifier update and the isolation in 0.25 s windows, for the example as drawn, its first
fault alone and its fault-free twin (the same disturbance and seed).

Run: ``python benchmarks/manoeuvre_gains.py [--claim two-fail-operative-controller] [--row 24]
[--cell stuck,compute,2] [--seed 2026]``: ``--row`` an example index of the thorough run's draws
(:func:`triplex.claims.matrix.draw_matrix` at 75 per cell), ``--cell`` first kind, second kind,
gap class (0 same sample, 1 0-50 ms, 2 50-500 ms). The isolation is a least-squares fit of
``F_t`` at the disturbance's first harmonic over each window, against that harmonic's amplitude
(close to, not the same as, the campaign metrics' filtered fit). Bad arguments: one line, exit
2. Writes nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

import numpy as np

from triplex.claims.matrix import draw_matrix, get_matrix_claim
from triplex.claims.search import _batch_faults
from triplex.errors import ConfigError
from triplex.system import reference_system
from triplex.system.simulation import Simulation

PER_CELL = 75
DT = 5e-4


class _Record:
    def __init__(self) -> None:
        self.ft: list[np.ndarray] = []
        self.words: list[np.ndarray] = []

    def record(self, frame: Any) -> None:
        self.ft.append(frame.physics.f_t.copy())
        self.words.append(frame.node.frame[:, :-1].copy())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--claim", default="two-fail-operative-controller")
    ap.add_argument("--row", type=int, default=24)
    ap.add_argument("--cell", default="stuck,compute,2")
    ap.add_argument("--seed", type=int, default=2026)
    a = ap.parse_args()
    try:
        claim = get_matrix_claim(a.claim)
    except ConfigError as e:
        ap.error(str(e))
    if not 0 <= a.row < PER_CELL:
        ap.error(f"--row: expected 0 to {PER_CELL - 1}, got {a.row}")
    first, second, gap = [*a.cell.split(","), "", "", ""][:3]
    cells = claim.cells()
    pick = [
        i for i, c in enumerate(cells) if (c.first, c.second, str(c.gap)) == (first, second, gap)
    ]
    if not pick:
        ap.error(f"--cell: expected FIRST,SECOND,GAP of {a.claim}, got {a.cell!r}")
    ex = draw_matrix(claim, PER_CELL, a.seed)[a.row][pick[0]]
    exs = [ex, dataclasses.replace(ex, faults=ex.faults[:1]), dataclasses.replace(ex, faults=())]
    names = ["as drawn", "first fault alone", "fault-free"]
    rec = _Record()
    dists = [e.disturbance.disturbance() for e in exs]
    seeds = [e.seed() for e in exs]
    with Simulation(
        reference_system(), _batch_faults(exs), 3.0, seeds, recorders=[rec], disturbances=dists
    ) as sim:
        sim.run()
    print(f"{a.claim} row {a.row} {a.cell}: {ex.faults} | {ex.disturbance}")
    words = np.array(rec.words)  # (T, B, n_words)
    print("voted gain words at each identifier update (frame 692 + 93 j), " + " / ".join(names))
    for k in range(692, words.shape[0], 93):
        print(f"  {k * DT:6.3f} s  " + "  ".join(str(words[k, b].tolist()) for b in range(3)))
    ft = np.array(rec.ft)
    t = np.arange(ft.shape[0]) * DT
    h = ex.disturbance.disturbance().harmonics[0]
    starts = np.round(np.arange(0.3, 2.76, 0.1), 2)
    print(
        "isolation (dB) in the 0.25 s window starting at " + " ".join(f"{s:5.2f}" for s in starts)
    )
    for b, name in enumerate(names):
        row = []
        for s in starts:
            m = (t >= s) & (t < s + 0.25)
            basis = np.stack([np.sin(h.omega * t[m]), np.cos(h.omega * t[m]), np.ones(m.sum())], 1)
            c, *_ = np.linalg.lstsq(basis, ft[m, b], rcond=None)
            row.append(20 * np.log10(h.amplitude / np.hypot(c[0], c[1])))
        print(f"  {name:18s}" + " ".join(f"{x:5.1f}" for x in row))


if __name__ == "__main__":
    main()
