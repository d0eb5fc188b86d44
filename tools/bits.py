"""The bits of every shipped scenario's results, recorded and compared (issue 20: "the same bits").

``python tools/bits.py record OUT.json [--scenarios a,b] [--workers 2]`` runs each scenario of
``scenarios/`` (``triplex run FILE --quiet --no-report``, into a temporary folder) and writes,
per scenario, one SHA-256 per column of its ``runs.parquet`` (rows in ``run_id`` order, floats as
their 64-bit patterns, so ``-0.0`` differs from ``0.0`` and a NaN's payload counts; the version
and campaign-hash columns are left out: they name the code, not what it computed), the number of
runs and the command's exit status. ``python tools/bits.py compare BEFORE.json AFTER.json``
prints every scenario and column whose bits differ and exits 1 if any does (2 on bad input).

A compiled frame, a reordered loop or a new engine must leave every scenario's record unchanged:
record before the change, record after it, compare.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

ROOT = Path(__file__).resolve().parent.parent
IGNORED = ("triplex_version", "campaign_hash")


def column_digest(col: pa.ChunkedArray) -> str:
    """SHA-256 of a column's values: numbers as their 64-bit patterns (nulls as a fixed
    pattern and a mask), anything else as its JSON text."""
    h = hashlib.sha256()
    t = col.type
    if pa.types.is_floating(t) or pa.types.is_integer(t) or pa.types.is_boolean(t):
        valid = np.asarray(col.is_valid().to_numpy(zero_copy_only=False), dtype=np.bool_)
        if pa.types.is_floating(t):
            vals = col.fill_null(0.0).to_numpy().astype(np.float64).view(np.uint64)
        elif pa.types.is_boolean(t):
            vals = col.fill_null(False).to_numpy().astype(np.uint64)
        else:
            vals = col.fill_null(0).to_numpy().astype(np.int64).view(np.uint64)
        h.update(np.ascontiguousarray(vals).tobytes())
        h.update(np.packbits(valid).tobytes())
    else:
        h.update(json.dumps(col.to_pylist(), sort_keys=True, default=str).encode())
    return h.hexdigest()


def record_one(path: Path, workers: int) -> dict[str, Any]:
    from triplex.campaign.results import read_runs

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / path.stem
        cmd = [sys.executable, "-m", "triplex", "run", str(path), "--out", str(out), "--quiet",
               "--no-report", "--workers", str(workers)]  # fmt: skip
        t0 = time.perf_counter()
        rc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True).returncode
        wall = time.perf_counter() - t0
        table = read_runs(out)
        cols = {
            name: column_digest(table.column(name))
            for name in sorted(table.column_names)
            if name not in IGNORED
        }
    return {"exit": rc, "runs": table.num_rows, "columns": cols, "wall_s": round(wall, 1)}


def record(out: Path, names: list[str] | None, workers: int) -> int:
    files = sorted((ROOT / "scenarios").glob("*.yaml"))
    if names:
        known = {f.stem: f for f in files}
        bad = [n for n in names if n not in known]
        if bad:
            print(f"tools/bits.py: error: --scenarios: unknown scenario {bad[0]!r} (expected "
                  f"one of {', '.join(sorted(known))})", file=sys.stderr)  # fmt: skip
            return 2
        files = [known[n] for n in names]
    result: dict[str, Any] = {}
    for f in files:
        result[f.stem] = record_one(f, workers)
        r = result[f.stem]
        print(f"{f.stem}: {r['runs']} runs, exit {r['exit']}, {r['wall_s']} s", flush=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(out.suffix + ".tmp")
    tmp.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    tmp.replace(out)
    return 0


def compare(before: Path, after: Path) -> int:
    try:
        a, b = json.loads(before.read_text()), json.loads(after.read_text())
    except (OSError, ValueError) as e:
        print(f"tools/bits.py: error: {e}", file=sys.stderr)
        return 2
    differ = 0
    for name in sorted(set(a) | set(b)):
        if name not in a or name not in b:
            print(f"{name}: only in {'after' if name not in a else 'before'}")
            differ += 1
            continue
        x, y = a[name], b[name]
        bad = [c for c in sorted(set(x["columns"]) | set(y["columns"]))
               if x["columns"].get(c) != y["columns"].get(c)]  # fmt: skip
        if bad or x["runs"] != y["runs"] or x["exit"] != y["exit"]:
            differ += 1
            print(f"{name}: runs {x['runs']} -> {y['runs']}, exit {x['exit']} -> {y['exit']}, "
                  f"columns differing: {', '.join(bad) or 'none'}")  # fmt: skip
        else:
            print(f"{name}: the same bits ({x['runs']} runs, {len(x['columns'])} columns)")
    print(f"{differ} of {len(set(a) | set(b))} scenarios differ")
    return 1 if differ else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="tools/bits.py", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("out", type=Path)
    r.add_argument("--scenarios", default="")
    r.add_argument("--workers", type=int, default=2)
    c = sub.add_parser("compare")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    a = ap.parse_args(argv)
    if a.cmd == "record":
        names = [n.strip() for n in a.scenarios.split(",") if n.strip()] or None
        return record(a.out, names, a.workers)
    return compare(a.before, a.after)


if __name__ == "__main__":
    sys.exit(main())
