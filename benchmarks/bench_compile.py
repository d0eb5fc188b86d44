"""The compiled kernels' start-up cost: compiling them (an empty cache) and loading them from
the on-disk cache (what every later process pays), each in a fresh interpreter, median over
repeats; plus the import of :mod:`triplex` itself."""

from __future__ import annotations

import os
import statistics
import tempfile
from pathlib import Path
from typing import Any

from ._harness import in_subprocess, table

_CODE = (
    "import time\nt0 = time.perf_counter()\nimport triplex\n"
    "t1 = time.perf_counter()\nfrom triplex.system.warmup import warm_up\n"
    "out = {'import_s': t1 - t0, 'kernels_s': warm_up()}"
)


def run(quick: bool = False, repeat: int = 3) -> dict[str, Any]:
    root = str(Path(__file__).resolve().parent.parent)
    rows, out = [], {}
    with tempfile.TemporaryDirectory() as cache:
        for label, reps in (("compile (empty cache)", 1), ("load (cached)", repeat)):
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
            res = [in_subprocess(_CODE, env=env) for _ in range(1 if quick else reps)]
            k = [r["kernels_s"] for r in res]
            i = [r["import_s"] for r in res]
            rows.append([label, f"{statistics.median(k):.2f} [{min(k):.2f}-{max(k):.2f}]",
                         f"{statistics.median(i):.2f}"])  # fmt: skip
            out[label] = {"kernels_s": k, "import_s": i}
    print(table("\n0. Compiled kernels: seconds per new process", ["", "kernels", "import triplex"],
                rows))  # fmt: skip
    return {"compile": out}
