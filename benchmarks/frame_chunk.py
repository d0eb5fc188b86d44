"""Runs per chunk of the compiled frame (:data:`triplex.system._frame_kernels.FRAME_CHUNK`).

``python benchmarks/frame_chunk.py [--batch 10000] [--duration 0.1] [--chunks 16,64,256]``

The reference system, fault-free, the batch advanced by the compiled frame with each chunk size
in turn (the kernel loaded first); prints run-steps per second of the frame loop
(``SimulationResult.timing["frames"]``). The chunk is an argument of the kernel, not a compiled
constant, so every size runs the same code.
"""

from __future__ import annotations

import argparse

from triplex.system import _frame_kernels as fk
from triplex.system import reference_system, simulate


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=10_000)
    ap.add_argument("--duration", type=float, default=0.1)
    ap.add_argument("--chunks", default="16,64,256")
    a = ap.parse_args(argv)
    chunks = [int(c) for c in a.chunks.split(",")]
    if a.batch < 1 or a.duration <= 0 or min(chunks) < 1:
        ap.error("expected --batch >= 1, --duration > 0, chunks >= 1")
    system = reference_system()
    simulate(system, duration=0.01, seeds=range(a.batch))
    frames = round(a.duration / system.loop.controller.dt)
    default = fk.FRAME_CHUNK
    try:
        for chunk in chunks:
            fk.FRAME_CHUNK = chunk
            r = simulate(system, duration=a.duration, seeds=range(a.batch))
            rate = a.batch * frames / r.timing["frames"]
            print(f"chunk {chunk:5d}: {rate:12,.0f} run-steps/s", flush=True)
    finally:
        fk.FRAME_CHUNK = default
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
