"""How often healthy units raise the events the intermittent-fault accounting counts.

Run: ``python benchmarks/health_events.py [--disturbances 24] [--seeds 2] [--entropy 19]``.

The accounting (:mod:`triplex.health`) isolates a unit at its third event within 2 s; its
window is only safe if healthy units raise (almost) none. This runs 3 s runs of
:func:`triplex.simulate` over disturbances drawn as the claims draw them
(:func:`triplex.claims.draw.draw_disturbance`), first fault-free, then with one permanent fault
per run of every kind of every plane at the claims' declared sizes (``faults.REFERENCE_SIZES``,
onset 0.35-1.4 s, on channel 1), and counts, with a recorder of its own, the events of every
**healthy** unit the accounting would count: a processor's rising flag at the voting node
(a miscompare or an omission, not yet isolated), a servo lane's rising miscompare (lane still
active); and, for plane 1, which counts none, the rising pair alarms of pairs of healthy sensors
still in use (what would hold the identification). Prints events per healthy unit, per unit-hour
and the largest number in one run; exits 1 if a healthy unit was isolated by its count.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from faults import REFERENCE_SIZES, Fault
from triplex.claims.draw import draw_disturbance, draw_onset
from triplex.system import reference_system
from triplex.system.simulation import Simulation


class _Events:
    """Rising flags per run and unit, in every plane, for the units ``healthy`` (B, 3) of each
    plane."""

    def __init__(self, batch: int, healthy: dict[str, np.ndarray]) -> None:
        self.healthy = healthy
        self.prev = {p: np.zeros((batch, 3), dtype=bool) for p in healthy}
        self.count = {p: np.zeros((batch, 3), dtype=np.int64) for p in healthy}

    def _rise(self, plane: str, flag: np.ndarray, eligible: np.ndarray) -> None:
        up = flag & ~self.prev[plane] & eligible & self.healthy[plane]
        self.count[plane] += up
        self.prev[plane] = flag

    def record(self, frame: Any) -> None:
        nd, sv, ch = frame.node, frame.servo, frame.channels
        self._rise("controller", np.asarray(nd.flagged), ~np.asarray(nd.isolated))
        self._rise("actuator", np.asarray(sv.miscompare), np.asarray(sv.active))
        # plane 1: a pair alarm in channel 1's monitor, of a pair whose sensors are in use
        iso = np.asarray(ch.sensor_isolated)[:, 0]
        in_use = ~(iso | np.roll(iso, -1, axis=1))
        self._rise("sensor", np.asarray(ch.pair_alarm)[:, 0] & in_use, np.ones_like(in_use))


def _batch(rng: np.random.Generator, n_dist: int, seeds: int, faulty: bool) -> dict[str, Any]:
    dists = [draw_disturbance(rng) for _ in range(n_dist)]
    specs = list(REFERENCE_SIZES.items()) if faulty else [(None, {})]
    total = {p: 0 for p in ("sensor", "controller", "actuator")}
    worst = dict(total)
    units = dict(total)
    tripped = 0
    system = reference_system()
    for d in dists:
        n = len(specs) * seeds
        faults = []
        healthy = {p: np.ones((n, 3), dtype=bool) for p in total}
        for i, (pk, params) in enumerate(specs):
            if pk is None:
                continue
            plane, kind = pk
            at = np.full(n, np.inf)
            rows = slice(i * seeds, (i + 1) * seeds)
            at[rows] = draw_onset(rng)
            faults.append(Fault(plane, 1, kind, at=at, **params))
            if plane in healthy:
                healthy[plane][rows, 0] = False
            if plane == "sensor":  # the pairs (1,2) and (3,1) contain the faulty sensor
                healthy[plane][rows, 0] = healthy[plane][rows, 2] = False
        rec = _Events(n, healthy)
        seq = [int(rng.integers(2**31)) for _ in range(n)]
        with Simulation(system, faults, 3.0, seq, d.disturbance(), recorders=[rec]) as sim:
            sim.run()
            res = sim.result()
        for p in total:
            total[p] += int(rec.count[p].sum())
            worst[p] = max(worst[p], int(rec.count[p].max()))
            units[p] += int(healthy[p].sum())
        for p in ("controller", "actuator"):
            iso = np.stack([res.metrics[f"{p}.{c}.isolated"] for c in (1, 2, 3)], axis=1) > 0
            tripped += int((iso & healthy[p]).sum())
    return {"total": total, "worst": worst, "units": units, "tripped": tripped}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--disturbances", type=int, default=24)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--entropy", type=int, default=19)
    a = ap.parse_args(argv)
    bad = 0
    for faulty in (False, True):
        rng = np.random.default_rng(np.random.SeedSequence(a.entropy, spawn_key=(int(faulty),)))
        r = _batch(rng, a.disturbances, a.seeds, faulty)
        what = "one fault per run (healthy units)" if faulty else "fault-free"
        print(f"{what}: {a.disturbances} disturbances x {a.seeds} seeds, 3 s runs")
        for p in ("sensor", "controller", "actuator"):
            unit = "pair" if p == "sensor" else "unit"
            hours = r["units"][p] * 3.0 / 3600.0
            print(
                f"  {p:10s} {r['total'][p]:5d} events over {r['units'][p]:6d} healthy {unit}s "
                f"({r['total'][p] / hours:8.1f} per {unit}-hour), "
                f"at most {r['worst'][p]} in one run"
            )
        print(f"  healthy processors or lanes isolated: {r['tripped']}")
        bad += r["tripped"]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
