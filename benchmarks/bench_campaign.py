"""Benchmark 4: a campaign end to end against the bare simulations it runs.

The campaign (one case, one fault per plane with random onsets, ``runs`` runs of
``duration`` s) is run by :func:`triplex.campaign.runner.run_campaign` with one worker in this
process: checking the plan, drawing the random onsets, simulating in batches, judging the
expectations, building the Parquet tables and writing each part atomically (no report). The
baseline is the same batches, the same seeds and the same faults, given straight to
:func:`triplex.simulate` in the same process. The overhead is the ratio of the two, minus 1.
The two-worker row runs the same campaign on two local processes (their start-up included),
against the one-worker campaign.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from triplex.campaign.plan import plan_from_text, run_inputs
from triplex.campaign.runner import plan_batches, run_campaign
from triplex.system.simulation import simulate

from ._harness import fmt, stats, table
from .limit import limit

CAMPAIGN = """\
name: bench-campaign
duration: {duration}
faults:
  - {{plane: sensor, channel: 1, kind: bias, at: 0.1, size: 5.0e-5}}
  - {{plane: controller, channel: 2, kind: offset, at: 0.1, size: 200}}
  - {{plane: actuator, channel: 3, kind: hardover, at: 0.1, polarity: 1}}
sweep:
  seeds: {runs}
  random:
    faults.0.at: {{uniform: [0.05, {hi}]}}
    faults.2.at: {{uniform: [0.05, {hi}]}}
expect:
  isolated: [sensor.1, controller.2, actuator.3]
"""


def run(quick: bool, repeat: int) -> dict[str, Any]:
    runs, duration, batch = (16, 0.2, 8) if quick else (1024, 0.5, 256)
    text = CAMPAIGN.format(duration=duration, runs=runs, hi=duration * 0.8)
    plan = plan_from_text(text, "<bench>")
    batches = plan_batches(plan, set(), batch)
    steps = plan.runs * plan.steps(0)

    def bare() -> None:
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(1)  # as a campaign worker runs: one core each
        try:
            c = plan.cases[0]
            for b in batches:
                faults, seeds, _ = run_inputs(plan, b.run_ids)
                simulate(plan.system, faults, c.duration, seeds, c.disturbance)
        finally:
            numba.set_num_threads(before)

    def campaign(workers: int) -> float:
        tmp = Path(tempfile.mkdtemp(prefix="triplex-bench-"))
        try:
            t0 = time.perf_counter()
            run_campaign(plan, tmp / "out", workers=workers, batch_size=batch)
            return time.perf_counter() - t0
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    bare()  # warm
    t_bare, t_one, t_two = [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        bare()
        t_bare.append(time.perf_counter() - t0)
        t_one.append(campaign(1))
        t_two.append(campaign(2))
    sb, s1, s2 = stats(t_bare), stats(t_one), stats(t_two)
    overhead = s1["median"] / sb["median"] - 1.0
    lim = limit(quick)["limit"]

    def share(s: dict[str, float]) -> str:
        return f"{100 * steps / s['median'] / lim:.1f} %"

    rows = [
        ["bare simulate (baseline)", fmt(sb, 2), f"{steps / sb['median']:,.0f}", share(sb), "-"],
        ["campaign, 1 worker", fmt(s1, 2), f"{steps / s1['median']:,.0f}", share(s1),
         f"{overhead:+.1%}"],
        ["campaign, 2 workers", fmt(s2, 2), f"{steps / s2['median']:,.0f}", share(s2),
         f"{s1['median'] / s2['median']:.2f}x the 1-worker campaign"],
    ]  # fmt: skip
    print()
    print(
        table(
            f"4. Campaign end to end: {runs} runs of {duration} s in batches of {batch} "
            f"({steps:,} run-steps; {repeat} repeats)",
            ["", "wall s", "run-steps/s", f"of the limit ({lim:,.0f})", "overhead"],
            rows,
        )
    )
    return {
        "campaign": {
            "runs": runs,
            "duration_s": duration,
            "batch": batch,
            "run_steps": steps,
            "bare_s": sb,
            "one_worker_s": s1,
            "two_workers_s": s2,
            "overhead": overhead,
            "two_worker_speedup": s1["median"] / s2["median"],
            "limit_run_steps_per_s": lim,
        }
    }
