"""Shared helpers of the benchmark suite: repeated timing, tables and peak memory.

Every number is a median over repeats with its min-max, measured in this process next to its
baseline; nothing here asserts a speed (CI runs the suite once on tiny sizes to show it works).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any


def timed(fn: Callable[[], object], repeat: int) -> list[float]:
    """Wall times (s) of ``repeat`` calls of ``fn`` (after one untimed call)."""
    fn()
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def stats(times: Sequence[float], scale: float = 1.0) -> dict[str, float]:
    """Median, min and max of ``times`` times ``scale``."""
    return {
        "median": statistics.median(times) * scale,
        "min": min(times) * scale,
        "max": max(times) * scale,
    }


def fmt(s: dict[str, float], digits: int = 1) -> str:
    """``median [min-max]``."""
    f = f"{{:,.{digits}f}}"
    return f"{f.format(s['median'])} [{f.format(s['min'])}-{f.format(s['max'])}]"


def table(title: str, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A plain-text table."""
    cells = [list(map(str, header))] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = [title, "  ".join(h.rjust(w) for h, w in zip(cells[0], widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells[1:]]
    return "\n".join(lines)


def in_subprocess(code: str, env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run ``code`` in a fresh interpreter (its last stdout line is a JSON object) and return
    that object plus ``peak_rss_mib``, the child's peak resident memory."""
    wrapper = (
        "import json, resource, sys\n"
        f"{code}\n"
        "out['peak_rss_mib'] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024\n"
        "print(json.dumps(out))\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", wrapper], capture_output=True, text=True, env=env, check=False
    )
    if r.returncode != 0:
        raise RuntimeError(f"benchmark subprocess failed:\n{r.stderr[-2000:]}")
    return dict(json.loads(r.stdout.strip().splitlines()[-1]))
