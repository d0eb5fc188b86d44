"""An open coil, one lane, under the claims' disturbances: is it shut down, and how fast.

Run: ``python benchmarks/open_coil.py [N_DIST] [PER] [SEED] [--threshold MA]``: ``N_DIST``
disturbances drawn as the claims draw them (200-2000 N, rotor speed +-0.5 %, a second harmonic
half the time, a manoeuvre half the time), ``PER`` runs each with an open coil in a random lane
at a random onset (0.35-1.0 s), 3 s; prints per disturbance and in all the runs whose lane was
shut down, the largest shutdown delay, and any other lane shut down. ``--threshold`` sets the
servovalve's ``current_threshold`` (mA; default: the shipped one). Writes nothing.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

import triplex
from faults import Fault
from triplex.claims.draw import draw_disturbance, draw_onset


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("n_dist", type=int, nargs="?", default=12)
    ap.add_argument("per", type=int, nargs="?", default=16)
    ap.add_argument("seed", type=int, nargs="?", default=5)
    ap.add_argument("--threshold", type=float, default=None)
    a = ap.parse_args()
    system = triplex.reference_system()
    if a.threshold is not None:
        servo = dataclasses.replace(system.servo, current_threshold=a.threshold)
        system = dataclasses.replace(system, servo=servo)
    root = np.random.SeedSequence(a.seed)
    caught = total = 0
    worst = 0.0
    others = 0
    for i, child in enumerate(root.spawn(a.n_dist)):
        rng = np.random.default_rng(child)
        d = draw_disturbance(rng)
        lanes = rng.integers(1, 4, a.per)
        at = np.array([draw_onset(rng) for _ in range(a.per)])
        faults = [
            Fault("actuator", c, "open_coil", at=np.where(lanes == c, at, np.inf))
            for c in (1, 2, 3)
        ]
        seeds = [np.random.SeedSequence(a.seed, spawn_key=(i, r)) for r in range(a.per)]
        m = triplex.simulate(system, faults, 3.0, seeds, d.disturbance()).metrics
        iso_at = np.array([m[f"actuator.{lanes[r]}.isolated_at"][r] for r in range(a.per)])
        other = sum(
            int(m[f"actuator.{c}.isolated"][r]) for r in range(a.per) for c in (1, 2, 3)
            if c != lanes[r]
        )  # fmt: skip
        ok = np.isfinite(iso_at)
        delay = float(np.max(iso_at[ok] - at[ok])) if ok.any() else float("nan")
        print(f"{i:2d} {d}: shut down {ok.sum()}/{a.per}, slowest {delay * 1e3:.1f} ms")
        caught += int(ok.sum())
        total += a.per
        others += other
        if ok.any():
            worst = max(worst, delay)
    print(
        f"{caught} of {total} open coils shut down, slowest {worst * 1e3:.1f} ms after onset; "
        f"{others} other lanes shut down"
    )


if __name__ == "__main__":
    main()
