"""What the checks of issue 18 cost: run-steps/s of the whole system with each on and off.

Run: ``python benchmarks/check_cost.py [--batch 256] [--duration 0.5] [--repeat 3]``. Fault-free
batches (what a healthy system pays every frame) of four systems, alternating, each timed
``--repeat`` times (set-up included): the reference system (every check on), without plane 1's
analytical check (``monitor.analytical = False``), without plane 2's own checks (the
wrap-around, the small-gain plausibility and the identified-plant check: ``wrap_frames = 0``,
``plausibility_limit = identified_limit = inf``), and without both. Prints each one's median
run-steps/s and its ratio to the system without both, measured in the same run (plane 3's
current check and steady-window gate cost nothing measurable: a comparison per lane per
sample, and a gate read only while a hold is on). Writes nothing.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np

import triplex
from triplex.system.warmup import warm_up


def systems() -> dict[str, triplex.SystemConfig]:
    ref = triplex.reference_system()
    no_model = replace(ref, monitor=replace(ref.monitor, analytical=False))
    own_off = {"wrap_frames": 0, "plausibility_limit": math.inf, "identified_limit": math.inf}
    return {
        "every check": ref,
        "no analytical check": no_model,
        "no plane-2 own checks": replace(ref, **own_off),
        "neither": replace(no_model, **own_off),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--duration", type=float, default=0.5)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    warm_up()
    sys_ = systems()
    steps = a.batch * round(a.duration / sys_["neither"].loop.controller.dt)
    rates: dict[str, list[float]] = {name: [] for name in sys_}
    for _ in range(a.repeat):
        for name, system in sys_.items():
            t0 = time.perf_counter()
            triplex.simulate(system, [], a.duration, range(a.batch))
            rates[name].append(steps / (time.perf_counter() - t0))
    base = float(np.median(rates["neither"]))
    for name, r in rates.items():
        med = float(np.median(r))
        print(
            f"{name:22s} {med:9.0f} run-steps/s [{min(r):.0f}-{max(r):.0f}], "
            f"{med / base:.2f} x the system without both ({a.batch} runs x {a.duration} s, "
            f"{a.repeat} repeats)"
        )


if __name__ == "__main__":
    main()
