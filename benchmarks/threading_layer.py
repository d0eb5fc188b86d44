"""numba's threading layers under load (issue 20): OpenMP against TBB, in the same run.

``python benchmarks/threading_layer.py [--batch 10000] [--window 50] [--steps 300] [--repeat 5]``

The mean GLR (``triplex.GLRDetector``, W = 50, p = 1: issue 20's target case) on ``--batch``
rows, in a fresh interpreter per layer (``NUMBA_THREADING_LAYER``: a process has one), on all
cores: ns per channel-step (one run's detector advanced one sample, Python around the kernel
included), ``--repeat`` timings of ``--steps`` steps each after the window filled, with the
machine otherwise idle and again while one busy process (a Python loop) holds a core. The
idle numbers are the kernel's speed; the loaded ones show what a parallel region costs when
one of its threads is descheduled (:mod:`triplex._threading`). Both layers see the same
innovations and must give the same statistics (``same``: a digest of every step's output).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

CHILD = textwrap.dedent("""
    import hashlib, json, sys, time
    import numpy as np
    import numba
    import triplex
    from triplex import GLRDetector
    b, w, steps, repeat = (int(x) for x in sys.argv[1:5])
    rng = np.random.default_rng(1)
    e = rng.standard_normal((w + steps, b, 1))
    e[w + steps // 2 :, ::7] += 3.0
    det = GLRDetector(w, 40.0, 1.0)
    h = hashlib.sha256()
    for t in range(w):
        det.update(e[t])
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for t in range(w, w + steps):
            s = det.update(e[t])
        out.append((time.perf_counter() - t0) / (steps * b) * 1e9)
        h.update(np.ascontiguousarray(s.statistic).tobytes())
    print(json.dumps({"layer": numba.threading_layer(), "threads": numba.get_num_threads(),
                      "ns": out, "digest": h.hexdigest()}))
""")


def available_layers() -> tuple[str, ...]:
    """numba's OpenMP and TBB layers that load here (after :mod:`triplex` loaded the TBB
    wheel's library, as every triplex process does)."""
    import importlib

    import triplex  # noqa: F401

    out = []
    for layer, mod in (("omp", "numba.np.ufunc.omppool"), ("tbb", "numba.np.ufunc.tbbpool")):
        try:
            importlib.import_module(mod)
        except ImportError:
            continue
        out.append(layer)
    return tuple(out)


def measure(layer: str, loaded: bool, args: argparse.Namespace) -> dict[str, Any]:
    """One layer in a fresh interpreter, beside a busy process if ``loaded``."""
    root = str(Path(__file__).resolve().parent.parent)
    env = {**os.environ, "NUMBA_THREADING_LAYER": layer}
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if loaded else None
    try:
        argv = [str(x) for x in (args.batch, args.window, args.steps, args.repeat)]
        r = subprocess.run([sys.executable, "-c", CHILD, *argv], env=env, capture_output=True,
                           text=True, check=True)  # fmt: skip
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()
    out: dict[str, Any] = json.loads(r.stdout.strip().splitlines()[-1])
    return out


def run(quick: bool = False, repeat: int = 5) -> dict[str, Any]:
    """The suite's entry (``python -m benchmarks --only layers``): both layers, idle and
    loaded, on the module docstring's sizes (``quick``: 200 rows, 20 steps, once)."""
    a = argparse.Namespace(batch=200 if quick else 10_000, window=50,
                           steps=20 if quick else 300, repeat=1 if quick else repeat)  # fmt: skip
    return {"layers": measure_all(a)}


def measure_all(a: argparse.Namespace) -> list[dict[str, Any]]:
    """Both layers, idle and loaded; prints the table and returns its rows."""
    rows, digests = [], set()
    print(f"\n2b. Threading layers: mean GLR, W = {a.window}, p = 1, B = {a.batch:,}: ns per "
          f"channel-step, median [min-max] of {a.repeat}, {os.cpu_count()} cores")  # fmt: skip
    print(f"{'layer':>6} {'load':>22} {'threads':>7} {'ns per channel-step':>28}")
    for layer in available_layers():
        for loaded in (False, True):
            m = measure(layer, loaded, a)
            digests.add(m["digest"])
            med = statistics.median(m["ns"])
            load = "one core busy" if loaded else "idle"
            rng = f"{med:.1f} [{min(m['ns']):.1f}-{max(m['ns']):.1f}]"
            print(f"{m['layer']:>6} {load:>22} {m['threads']:>7} {rng:>28}")
            rows.append({"asked": layer, "loaded": loaded, "batch": a.batch, "median_ns": med, **m})
    by = {(r["asked"], r["loaded"]): r["median_ns"] for r in rows}
    same = len(digests) == 1
    for r in rows:
        r["same_statistics"] = same
    ratios = [f"{x} {by[(x, True)] / by[(x, False)]:.2f}x" for x in available_layers()]
    print(f"loaded / idle: {', '.join(ratios)}; same statistics: {same}")
    if ("omp", True) in by and ("tbb", True) in by:
        print(f"loaded, omp / tbb: {by[('omp', True)] / by[('tbb', True)]:.2f}x")
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=10_000)
    ap.add_argument("--window", type=int, default=50)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=5)
    rows = measure_all(ap.parse_args(argv))
    return 0 if rows[0]["same_statistics"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
