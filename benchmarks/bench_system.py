"""Benchmark 3: the whole system, batched, against the straightforward reference.

For B = 1, 1,000 and 10,000 runs, fault-free and with the fault table's faults (run ``i`` gets
kind ``i mod 15`` of :data:`faults.REFERENCE_SIZES` in channel ``i mod 3 + 1`` at 40 % of the
run), ``triplex.simulate`` in a fresh interpreter (kernels already cached on disk): run-steps/s
(one run advanced one 0.5 ms frame) from the frame loop's wall time, set-up time, and peak
resident memory, in all and per run. The reference (:mod:`benchmarks.reference`: one run at a
time, one object per channel, filterpy filters, recomputing GLR tests) loops over runs, so its
cost per run-step does not depend on B: it is measured on its own few runs of the same inputs
(the first seeds, the same faults) in the same process as the batched engine, and the metrics of
those runs are compared (``same_decisions``: every metric equal, NaN for NaN).
"""

from __future__ import annotations

import os
import statistics
import sys
from pathlib import Path
from typing import Any

import numpy as np

from faults import REFERENCE_SIZES, Fault
from triplex.system import reference_system, simulate

from ._harness import in_subprocess, table
from .limit import limit

DT = 5e-4


def fault_load(batch: int, duration: float) -> list[Fault]:
    """The fault table's faults spread over ``batch`` runs (one per run; see the docstring)."""
    kinds = list(REFERENCE_SIZES)
    run = np.arange(batch)
    out = []
    for i, (plane, kind) in enumerate(kinds):
        for c in (1, 2, 3):
            mine = (run % len(kinds) == i) & (run % 3 + 1 == c)
            if mine.any():
                at = np.where(mine, 0.4 * duration, np.inf)
                out.append(Fault(plane, c, kind, at=at, **REFERENCE_SIZES[(plane, kind)]))
    return out


def child(batch: int, duration: float, faulted: bool) -> dict[str, Any]:
    """One measurement, in this process (called in a fresh interpreter by :func:`run`)."""
    import resource

    from triplex.system.warmup import warm_up

    warm_up()
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    faults = fault_load(batch, duration) if faulted else []
    r = simulate(reference_system(), faults, duration=duration, seeds=range(batch))
    steps = batch * round(duration / DT)
    return {
        "batch": batch,
        "faults": faulted,
        "duration": duration,
        "frames_s": r.timing["frames"],
        "setup_s": r.timing["setup"],
        "run_steps_per_s": steps / r.timing["frames"],
        "base_rss_mib": base,
    }


def _reference(duration: float, faulted: bool, runs: int) -> dict[str, Any]:
    from .reference import simulate_reference

    system = reference_system()
    faults = fault_load(runs, duration) if faulted else []
    ref = simulate_reference(system, faults, duration, list(range(runs)))
    bat = simulate(system, faults, duration=duration, seeds=range(runs))
    same = all(
        np.array_equal(np.array([r.metrics[k][0] for r in ref]), v, equal_nan=True)
        for k, v in bat.metrics.items()
    )
    frames = sum(r.timing["frames"] for r in ref)
    return {"run_steps_per_s": runs * round(duration / DT) / frames, "runs": runs,
            "duration": duration, "same_decisions": same}  # fmt: skip


def run(quick: bool = False, repeat: int = 3, duration: float | None = None) -> dict[str, Any]:
    batches = (1, 4) if quick else (1, 1_000, 10_000)
    dur = duration if duration is not None else (0.02 if quick else 0.5)
    pkg = __name__.rsplit(".", 1)[0]
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    rows, out = [], []
    lim = limit(quick)["limit"]
    for faulted in (False, True):
        ref = _reference(0.02 if quick else 0.1, faulted, 2 if quick else len(REFERENCE_SIZES))
        for b in batches:
            reps = [
                in_subprocess(
                    f"from {pkg}.bench_system import child\nout = child({b}, {dur}, {faulted})",
                    env=env,
                )
                for _ in range(1 if b >= 10_000 and not quick else repeat)
            ]
            rate = [x["run_steps_per_s"] for x in reps]
            peak = statistics.median(x["peak_rss_mib"] for x in reps)
            base = statistics.median(x["base_rss_mib"] for x in reps)
            med = statistics.median(rate)
            rows.append([
                "faults" if faulted else "fault-free", b,
                f"{med:,.0f} [{min(rate):,.0f}-{max(rate):,.0f}]", f"{100 * med / lim:.1f} %",
                f"{ref['run_steps_per_s']:,.0f}", f"{med / ref['run_steps_per_s']:,.0f}x",
                f"{peak:,.0f}", f"{1024 * (peak - base) / b:,.1f}",
                f"{statistics.median(x['setup_s'] for x in reps):.2f}", ref["same_decisions"],
            ])  # fmt: skip
            out.append({"batch": b, "faults": faulted, "duration": dur, "repeats": reps,
                        "run_steps_per_s": med, "reference": ref, "limit_run_steps_per_s": lim,
                        "speedup": med / ref["run_steps_per_s"], "peak_rss_mib": peak,
                        "kib_per_run": 1024 * (peak - base) / b})  # fmt: skip
    print(table(
        f"\n3. Whole system, batched, {dur} s runs: run-steps/s median [min-max] (repeats in "
        "fresh interpreters), the reference on its own runs, peak memory",
        ["load", "B", "run-steps/s", f"of the limit ({lim:,.0f})", "reference", "ratio",
         "peak MiB", "KiB/run", "setup s", "same decisions"], rows,
    ))  # fmt: skip
    print(f"(python {sys.version.split()[0]}, {os.cpu_count()} cores)")
    return {"system": out}
