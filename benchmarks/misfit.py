"""What the identification's steady-state gate
(:data:`triplex.system.channel.IDENTIFY_MAX_MISFIT`) sees fault-free, and after two hardovers.

Run: ``python benchmarks/misfit.py [--disturbances 16] [--seeds 2] [--entropy 18]``. Fault-free
runs of 3 s of :func:`triplex.simulate` over disturbances drawn as the claims draw them
(:func:`triplex.claims.draw.draw_disturbance`: 200-2000 N, rotor speed +-0.5 %, a second harmonic
half the time, a manoeuvre up to 3 g half the time), the gate off (``max_misfit`` ``inf``, so
the runs are what they were without it); every processor's identifier reports, at each of its
updates, the misfit of its ``Delta`` window over its largest harmonic
(:attr:`triplex.loop.identification.IdentificationResult.misfit_ratio`). Prints, per
disturbance, the largest ratio from 0.35 s (the start-up's tail is in it) and from 0.6 s (the
first a gate is consulted: a hold ends ``identify_hold`` 0.25 s after a flag, and the claims'
first faults begin at 0.35 s), and the largest from 0.6 s over the steady disturbances (no
manoeuvre) and over all; then, in the reference system (the gate on), the largest ratio per
update from 0.95 s to 2 s with lanes 1 and 2 hardover +1 2 ms apart at 1 s, 200 N (the ring-down
the gate is for). Writes nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

import numpy as np

from faults import Fault
from triplex.claims.draw import draw_disturbance
from triplex.claims.space import DisturbanceCase
from triplex.loop import identification as ident_mod
from triplex.system import reference_system, simulate
from triplex.system.config import SystemConfig


class _Log:
    """Every update's misfit ratios (all rows), with the identifier's sample count (its first
    sample is the system's ``identify_after``)."""

    def __init__(self) -> None:
        self.rows: list[tuple[int, np.ndarray]] = []
        self._orig = ident_mod.OnlineIdentifier.update

    def __enter__(self) -> _Log:
        log, orig = self, self._orig

        def update(ident: Any, ft: Any, delta: Any, adapt: Any = None, only: Any = None) -> Any:
            r = orig(ident, ft, delta, adapt, only)
            if r.updated:
                log.rows.append((ident.n_samples, r.misfit_ratio.copy()))
            return r

        ident_mod.OnlineIdentifier.update = update  # type: ignore[method-assign,assignment]
        return self

    def __exit__(self, *exc: object) -> None:
        ident_mod.OnlineIdentifier.update = self._orig  # type: ignore[method-assign]


def _ungated() -> SystemConfig:
    from triplex.loop.closed_loop import identification_config
    from triplex.system.config import servo_response

    system = reference_system()
    icfg = identification_config(system.loop, servo_response(system.servo))
    return dataclasses.replace(system, identification=icfg)  # max_misfit inf


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--disturbances", type=int, default=16)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--entropy", type=int, default=18)
    a = ap.parse_args()
    system = _ungated()
    dt = system.loop.controller.dt
    t0 = system.identify_after  # the identifiers start there
    rng = np.random.default_rng(a.entropy)
    steady, every = 0.0, 0.0
    for _ in range(a.disturbances):
        d = draw_disturbance(rng)
        seeds = [int(s) for s in rng.integers(0, 2**31, a.seeds)]
        with _Log() as log:
            simulate(system, [], 3.0, seeds=seeds, disturbance=d.disturbance())
        t = t0 + np.array([k for k, _ in log.rows]) * dt
        ratios = np.stack([r for _, r in log.rows])
        early, worst = float(ratios[t >= 0.35].max()), float(ratios[t >= 0.6].max())
        every = max(every, worst)
        if not d.g:
            steady = max(steady, worst)
        print(f"{d!s:50s} largest misfit ratio from 0.35 s {early:.4f}, from 0.6 s {worst:.4f}")
    print(f"fault-free from 0.6 s: largest {steady:.4f} steady (no manoeuvre), {every:.4f} all")
    faults = [
        Fault("actuator", 1, "hardover", at=1.0, polarity=1.0),
        Fault("actuator", 2, "hardover", at=1.002, polarity=1.0),
    ]
    with _Log() as log:  # the reference system: its hold ends on the first steady window
        simulate(
            reference_system(),
            faults,
            2.0,
            seeds=[100],
            disturbance=DisturbanceCase(200.0).disturbance(),
        )
    for k, r in log.rows:
        if 0.95 <= t0 + k * dt <= 2.0:
            tk = t0 + k * dt
            print(f"two hardovers at 200 N: t {tk:.3f} s misfit ratio {float(r.max()):.4f}")


if __name__ == "__main__":
    main()
