"""Benchmark: batched loop simulation versus one run at a time, measured in the same process.

Prints the per-run cost of ``simulate_loop`` for a 3 s run of the reference loop (2 kHz, 10 plant
substeps) at batch sizes 1, 100 and 1000, and the speed-up of the batch over repeated single
runs (a ratio, so it does not depend on the machine's absolute speed).

Run: ``python benchmarks/bench_loop.py``
"""

from __future__ import annotations

import time

from triplex.loop.closed_loop import paper_disturbance, simulate_loop
from triplex.loop.config import reference_config


def _time(batch: int, converters: str, noise: bool, repeat: int = 1) -> float:
    cfg = reference_config()
    dist = paper_disturbance(cfg)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate_loop(
            cfg,
            3.0,
            dist,
            batch=batch,
            converters=converters,  # type: ignore[arg-type]
            sensor_noise=noise,
            record=(),
        )
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    for converters, noise in (("float", False), ("12bit", True)):
        single = _time(1, converters, noise, repeat=3)
        print(f"{converters}, noise={noise}: one 3 s run {single:.3f} s")
        for batch in (100, 1000):
            t = _time(batch, converters, noise)
            print(
                f"  batch {batch:5d}: {t / batch * 1e3:7.3f} ms per run, "
                f"{single * batch / t:6.1f}x faster than {batch} single runs"
            )


if __name__ == "__main__":
    main()
