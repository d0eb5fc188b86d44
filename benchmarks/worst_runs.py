"""The report's worst-run reruns: one traced batch per group of cases against one per run.

Run: ``python benchmarks/worst_runs.py [--scenario scenarios/bitflip.yaml] [--run 0]``. Plans
the scenario, takes the worst run of every case as the report would if each case's run ``r``
were its worst (the cases of a bit or size sweep share a group), and reruns them with their
traces in this process, on one core, both ways: batched by group (what
``triplex.campaign.runner._rerun_worst`` does) and one batch per run (what it did before). Prints
both times and their ratio (the baseline measured in the same run); writes nothing.
"""

from __future__ import annotations

import argparse
import time

import numba

from triplex.campaign.plan import load_plan
from triplex.campaign.runner import Batch, _worst_batches, run_batch
from triplex.system.warmup import warm_up


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenarios/bitflip.yaml")
    ap.add_argument("--run", type=int, default=0, help="the run taken as each case's worst")
    a = ap.parse_args()
    numba.set_num_threads(1)
    warm_up()
    plan = load_plan(a.scenario)
    wanted = [(c, a.run % plan.seeds) for c in range(len(plan.cases))]
    batches = _worst_batches(plan, wanted)
    t0 = time.perf_counter()
    for b in batches:
        run_batch(plan, b)
    t1 = time.perf_counter()
    for c, r in wanted:
        run_batch(plan, Batch((plan.run_id(c, r),), traces=True))
    t2 = time.perf_counter()
    print(
        f"{plan.name}: {len(wanted)} worst runs of {plan.cases[0].duration} s: by group "
        f"{t1 - t0:.2f} s ({len(batches)} batch(es)), one batch per run {t2 - t1:.2f} s: "
        f"{(t2 - t1) / (t1 - t0):.1f}x"
    )


if __name__ == "__main__":
    main()
