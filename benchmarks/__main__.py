"""``python -m benchmarks [--quick] [--only NAMES] [--repeat N] [--duration S] [--json PATH]``.

Runs the suite (see :mod:`benchmarks`), prints one table per benchmark (medians over repeats
with min-max, each against its baseline measured in the same run) and writes every number to
``--json`` (default ``triplex-out/benchmarks.json``), atomically. ``--quick`` runs each benchmark
once on tiny sizes: it shows that the suite works, not how fast anything is.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

SUITES = ("limit", "compile", "kalman", "glr", "layers", "system", "campaign")


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes, once (CI: it still works)")
    ap.add_argument("--only", default=",".join(SUITES), help=f"comma list of {', '.join(SUITES)}")
    ap.add_argument("--repeat", type=int, default=5, help="repeats per measurement (default 5)")
    ap.add_argument("--duration", type=float, default=None,
                    help="run length (s) of the whole-system benchmark (default 0.5)")  # fmt: skip
    ap.add_argument("--json", type=Path, default=Path("triplex-out/benchmarks.json"))
    a = ap.parse_args(argv)
    names = [n.strip() for n in a.only.split(",") if n.strip()]
    bad = [n for n in names if n not in SUITES]
    bad_duration = a.duration is not None and not (0.0 < a.duration < float("inf"))
    if bad or a.repeat < 1 or bad_duration:
        what = (
            f"unknown benchmark {bad[0]!r}"
            if bad
            else "--repeat must be >= 1"
            if a.repeat < 1
            else f"--duration must be a number of seconds > 0, got {a.duration}"
        )
        print(f"python -m benchmarks: error: {what} (expected {', '.join(SUITES)})",
              file=sys.stderr)  # fmt: skip
        return 2
    from triplex._io import atomic_write

    from . import (
        bench_campaign,
        bench_compile,
        bench_glr_step,
        bench_kalman,
        bench_system,
        limit,
        threading_layer,
    )

    repeat = 1 if a.quick else a.repeat
    result: dict[str, Any] = {
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "cores": os.cpu_count(),
        },
        "quick": a.quick,
    }
    t0 = time.perf_counter()
    for n in names:
        if n == "limit":
            result.update(limit.run(a.quick))
        elif n == "compile":
            result.update(bench_compile.run(a.quick, min(repeat, 3)))
        elif n == "kalman":
            result.update(bench_kalman.run(a.quick, repeat))
        elif n == "glr":
            result.update(bench_glr_step.run(a.quick, repeat))
        elif n == "layers":
            result.update(threading_layer.run(a.quick, repeat))
        elif n == "system":
            result.update(bench_system.run(a.quick, min(repeat, 3), a.duration))
        else:
            result.update(bench_campaign.run(a.quick, min(repeat, 3)))
    result["wall_s"] = time.perf_counter() - t0
    a.json.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(a.json, json.dumps(result, indent=2).encode())
    print(f"\nwrote {a.json} ({result['wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
