"""Two checkouts' whole-system speed, side by side in the same session (issue 20's before/after).

``python benchmarks/before_after.py BEFORE_DIR AFTER_DIR [--rounds 3] [--batches 1,10000]``

Runs ``triplex.simulate`` (reference system, fault-free; 1 s runs at B = 1, 0.5 s above) in a
fresh interpreter per measurement with ``PYTHONPATH`` set to each checkout (kernels cached in
each), alternating before and after for ``--rounds`` rounds so that a drift of the machine
falls on both; prints run-steps/s per measurement, the range of each and the ratio of the
medians. A checkout is any tree of this repository (``git worktree add /tmp/before d14ad8b``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

CHILD = r"""
import json, sys
from triplex.system import reference_system, simulate
from triplex.system.warmup import warm_up
warm_up()
b, dur = int(sys.argv[1]), float(sys.argv[2])
simulate(reference_system(), [], duration=0.01, seeds=range(min(b, 50)))
r = simulate(reference_system(), [], duration=dur, seeds=range(b))
print(json.dumps({"rate": b * round(dur / 5e-4) / r.timing["frames"]}))
"""


def measure(root: str, batch: int) -> float:
    """run-steps/s of one simulation of ``batch`` runs with the checkout ``root``."""
    dur = 1.0 if batch == 1 else 0.5
    env = {**os.environ, "PYTHONPATH": root}
    r = subprocess.run([sys.executable, "-c", CHILD, str(batch), str(dur)], cwd=root, env=env,
                       capture_output=True, text=True, check=True)  # fmt: skip
    return float(json.loads(r.stdout.strip().splitlines()[-1])["rate"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--batches", default="1,10000")
    a = ap.parse_args(argv)
    try:
        batches = [int(x) for x in a.batches.split(",")]
    except ValueError:
        ap.error(f"--batches: expected a comma list of integers, got {a.batches!r}")
    for root in (a.before, a.after):
        if not os.path.isfile(os.path.join(root, "triplex", "__init__.py")):
            ap.error(f"{root}: expected a checkout of triplex (no triplex/__init__.py there)")
    if a.rounds < 1 or min(batches) < 1:
        ap.error("expected --rounds >= 1 and batches >= 1")
    out: dict[tuple[str, int], list[float]] = {}
    for _ in range(a.rounds):
        for name, root in (("before", a.before), ("after", a.after)):
            for b in batches:
                rate = measure(os.path.abspath(root), b)
                out.setdefault((name, b), []).append(rate)
                print(f"{name} B={b}: {rate:,.0f} run-steps/s", flush=True)
    for b in batches:
        bf, af = out[("before", b)], out[("after", b)]
        print(f"B={b}: before {min(bf):,.0f}-{max(bf):,.0f}, after {min(af):,.0f}-{max(af):,.0f} "
              f"run-steps/s, after/before {statistics.median(af) / statistics.median(bf):.2f}x "
              "(medians)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
