"""The issue's intermittent and Byzantine patterns, with the accounting and agreement off, on.

Run: ``python benchmarks/intermittent_table.py [--seeds 4] [--rows 0 3 ...]``.

Each row is a burst pattern (or a Byzantine sender) from issue 19's table, 3 s runs of
:func:`triplex.simulate` at 600 N with the rotor 0.5 % fast (the coil-and-words row at the paper's
1000 N, nominal speed), ``--seeds`` runs each, in two systems: **off** (no event counting, the
identification hold unbounded, the sensor words exchanged orally: ``health.enabled=False``,
``identify_release`` 1e9 s, ``agreement=False``: the system before issue 19) and **on** (the
reference system). Prints per row and system the isolation at the end (lowest over the seeds)
and what was isolated; writes nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from faults import Fault
from triplex.health import HealthConfig
from triplex.loop.closed_loop import Harmonic
from triplex.loop.config import OMEGA_B
from triplex.system import reference_system, simulate

FAST = [Harmonic(600.0, OMEGA_B * 1.005)]
PAPER = [Harmonic(1000.0, OMEGA_B)]


def _bursts(plane: str, ch: int, kind: str, width: float, every: float, **p: float) -> Fault:
    return Fault(plane, ch, kind, at=0.35, every=every, width=width, **p)


ROWS: list[tuple[str, list[Fault], list[Harmonic]]] = [
    ("processor 3's words +200 LSB 1 ms every 150 ms",
     [_bursts("controller", 3, "offset", 1e-3, 0.15, size=200)], FAST),
    ("servo lane 1 hardover 1 ms every 240 ms",
     [_bursts("actuator", 1, "hardover", 1e-3, 0.24, polarity=1)], FAST),
    ("processor 2's words bit 9 flipped 1 ms every 150 ms",
     [_bursts("controller", 2, "bitflip", 1e-3, 0.15, bit=9)], FAST),
    ("processor 2's words omitted 1 ms every 150 ms",
     [_bursts("controller", 2, "omission", 1e-3, 0.15)], FAST),
    ("lane 2 loss of command 1 ms every 150 ms",
     [_bursts("actuator", 2, "loss_of_command", 1e-3, 0.15)], FAST),
    ("lane 2 loss of supply 1 ms every 150 ms",
     [_bursts("actuator", 2, "loss_of_supply", 1e-3, 0.15)], FAST),
    ("channel 2 garbled 1 ms every 150 ms", [_bursts("channel", 2, "garble", 1e-3, 0.15)], FAST),
    ("open coil lane 1 at 1 s + processor 2 +300 LSB 1 ms every 100 ms",
     [Fault("actuator", 1, "open_coil", at=1.0),
      _bursts("controller", 2, "offset", 1e-3, 0.1, size=300)], PAPER),
    ("lane 1 hardover 2 ms every 1.2 s (within the 2 s window)",
     [_bursts("actuator", 1, "hardover", 2e-3, 1.2, polarity=-1)], FAST),
    ("lane 1 hardover 2 ms every 2.1 s from 0.6 s (beyond it)",
     [Fault("actuator", 1, "hardover", at=0.6, every=2.1, width=2e-3, polarity=-1)], FAST),
    ("sensor 1's word +6 LSB to receiver 3 (Byzantine)",
     [Fault("sensor", 1, "asymmetric", at=0.5, to3=6)], FAST),
]  # fmt: skip


def _isolated(m: dict[str, np.ndarray], b: int) -> str:
    out = [
        f"{p}.{c}"
        for p in ("sensor", "controller", "actuator")
        for c in (1, 2, 3)
        if m[f"{p}.{c}.isolated"][b] > 0
    ]
    return ", ".join(out) or "nothing"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--rows", type=int, nargs="*", help="only these rows (0-based)")
    a = ap.parse_args(argv)
    on = reference_system()
    off = dataclasses.replace(
        on, health=HealthConfig(enabled=False), identify_release=1e9, agreement=False
    )
    seeds = list(range(11, 11 + a.seeds))
    print(f"{'pattern':66s} {'system':6s} {'min dB':>7s}  isolated (first seed)")
    rows = ROWS if not a.rows else [ROWS[i] for i in a.rows]
    for name, faults, dist in rows:
        for label, system in (("off", off), ("on", on)):
            r = simulate(system, faults, duration=3.0, seeds=seeds, disturbance=dist)
            m = r.metrics
            db = float(np.min(m["isolation_db"]))
            print(f"{name:66s} {label:6s} {db:7.1f}  {_isolated(m, 0)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
