"""Where a frame's time goes: ``cProfile`` of ``triplex.simulate`` (issue 20's profiles).

``python benchmarks/profile_frame.py BATCH DURATION THREADS [--top 40]``

Reference system, fault-free, kernels loaded and one short run first (so no compile or first
call is profiled); prints the functions by cumulative time. Divide by the frames
(``DURATION / 0.5 ms``) for milliseconds per frame.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats

import numba

from triplex.system import reference_system, simulate
from triplex.system.warmup import warm_up


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("batch", type=int)
    ap.add_argument("duration", type=float)
    ap.add_argument("threads", type=int)
    ap.add_argument("--top", type=int, default=40)
    a = ap.parse_args(argv)
    if a.batch < 1 or a.duration <= 0 or a.threads < 1:
        ap.error("expected BATCH >= 1, DURATION > 0, THREADS >= 1")
    warm_up()
    numba.set_num_threads(min(a.threads, numba.config.NUMBA_NUM_THREADS))
    simulate(reference_system(), [], duration=0.01, seeds=range(a.batch))
    pr = cProfile.Profile()
    pr.enable()
    simulate(reference_system(), [], duration=a.duration, seeds=range(a.batch))
    pr.disable()
    print(f"{round(a.duration / 5e-4)} frames of B = {a.batch} on {a.threads} thread(s)")
    pstats.Stats(pr).sort_stats("cumulative").print_stats(a.top)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
