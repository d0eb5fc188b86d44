"""The reference system's false alarms per flight hour by importance sampling, against brute
force of the same wall time (issue 21's headline).

``python benchmarks/rare_system.py [--runs 1000] [--tilt signature|shift] [--seconds 0.5]``

The reference system, fault-free, runs of ``--seconds`` (0.5 s: 1000 frames), seeds
``SeedSequence(2026, spawn_key=(stage, i))`` (``--stage``, default 8). The event is a false
alarm in any plane (``p.c.false_alarms > 0`` for any plane and channel). Three timed steps,
in this order:

1. **Brute force's rate.** ``--bf-runs`` untilted runs (seeds ``spawn_key=(9, i)``; default
   as many as ``--runs``: the same batch), timed: the runs a second brute force makes on this
   machine now.
2. **Importance sampling.** ``--runs`` runs under the tilt, timed from the start of the
   simulation to the last weight: ``signature`` (default,
   :meth:`triplex.rare.SignatureTilt.for_monitor`: a mixture over every GLR candidate's
   sphere of dominating points) or ``shift`` (the campaign's simple tilt: sensor 1 shifted
   one sigma, both signs, over the last 100 frames, a fifth untilted).
3. **Same wall time.** Brute force given the importance sampling's wall time makes
   ``wall x rate`` runs; with no alarm in them (the reference rate is far below their
   reach) its one-sided 95 % upper bound is ``1 - 0.05^(1/N)`` per run. The ratio of that
   bound per flight hour to the weighted one-sided 95 % upper bound
   (:func:`triplex.rare.weighted_estimate`) is the figure printed last.

``--stages 8,10,...`` runs several seed sets; ``--table`` prints them as the markdown table the
README and ``docs/explanation/rare-events.md`` show (pasted as printed). A plain script, not
part of ``python -m benchmarks`` (about 15 s a seed set).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from triplex.rare import SignatureTilt, Tilt, binomial_estimate, weighted_estimate
from triplex.system import SimulationResult, SystemConfig, reference_system, simulate


def _any_false_alarm(r: SimulationResult) -> np.ndarray:
    keys = [
        f"{p}.{c}.false_alarms" for p in ("sensor", "controller", "actuator") for c in (1, 2, 3)
    ]
    return np.any([r.metrics[k] > 0 for k in keys], axis=0)


def _one(system: SystemConfig, a: argparse.Namespace, stage: int) -> dict[str, float]:
    """One seed set: brute force's rate, the weighted runs, the bounds of the same wall time."""
    n = round(a.seconds / system.loop.controller.dt)
    seeds = [np.random.SeedSequence(2026, spawn_key=(9, i)) for i in range(a.bf_runs)]
    t0 = time.perf_counter()
    bf = simulate(system, duration=a.seconds, seeds=seeds)
    bf_rate = a.bf_runs / (time.perf_counter() - t0)
    bf_seen = int(_any_false_alarm(bf).sum())
    if a.tilt == "signature":
        tilt: Tilt | SignatureTilt = SignatureTilt.for_monitor(system.monitor, n)
    else:
        tilt = Tilt.shift_over(n - 100, n, [1.0, 0.0, 0.0]).mirrored().defensive(0.2)
    seeds = [np.random.SeedSequence(2026, spawn_key=(stage, i)) for i in range(a.runs)]
    t0 = time.perf_counter()
    r = simulate(system, duration=a.seconds, seeds=seeds, tilt=tilt)
    wall = time.perf_counter() - t0
    hit = _any_false_alarm(r)
    e = weighted_estimate(r.metrics["log_weight"], hit, run_seconds=a.seconds)
    same = binomial_estimate(0, max(2, int(wall * bf_rate)), run_seconds=a.seconds)
    if not a.table:
        print(f"brute force: {a.bf_runs} runs of {a.seconds} s at {bf_rate:.0f} runs/s "
              f"({bf_seen} with a false alarm)")  # fmt: skip
        print(f"importance sampling ({a.tilt}): {a.runs} runs in {wall:.1f} s "
              f"(frames {r.timing['frames']:.1f} s, weights {r.timing['metrics']:.1f} s); "
              f"{hit.mean():.1%} of them alarm")  # fmt: skip
        lo, hi = e.interval
        print(f"P(a false alarm in a run) {e.p:.3g} [{lo:.3g}, {hi:.3g}] (95 %), one-sided "
              f"upper {e.upper:.3g}; {e.ess_events:.1f} effective of {e.events} event runs, "
              f"largest weight share {e.max_share:.2f}")  # fmt: skip
        print(f"per flight hour: {e.rate_per_hour:.3g}, one-sided 95 % upper {e.rate_upper:.3g}")
        print(f"brute force of the same {wall:.1f} s: {same.runs} runs, no alarm: upper "
              f"{same.rate_upper:.3g} per flight hour; ratio "
              f"{same.rate_upper / e.rate_upper:.3g}")  # fmt: skip
    return {"stage": stage, "p": e.p, "lo": e.interval[0], "hi": e.interval[1],
            "ess": e.ess_events, "events": e.events, "wall": wall, "upper": e.rate_upper,
            "bf_runs": same.runs, "bf_upper": same.rate_upper, "bf_seen": bf_seen,
            "ratio": same.rate_upper / e.rate_upper}  # fmt: skip


def _table(rows: list[dict[str, float]]) -> str:
    head = ("| stage | P(false alarm) a run, 95 % | effective event runs | wall | upper /FH | "
            "brute-force runs, same wall | their upper /FH | ratio |\n"
            "|---|---|---|---|---|---|---|---|\n")  # fmt: skip
    body = "".join(
        f"| {r['stage']} | {r['p']:.3g} [{r['lo']:.3g}, {r['hi']:.3g}] | {r['ess']:.1f} of "
        f"{r['events']} | {r['wall']:.1f} s | {r['upper']:.3g} | {r['bf_runs']} | "
        f"{r['bf_upper']:.3g} | {r['ratio']:.3g} |\n"
        for r in rows
    )
    met = sum(r["ratio"] >= 1e4 for r in rows)
    ratios = sorted(r["ratio"] for r in rows)
    mid = (
        ratios[len(ratios) // 2]
        if len(ratios) % 2
        else 0.5 * sum(ratios[len(ratios) // 2 - 1 :][:2])
    )
    return head + body + f"\nratio >= 1e4 on {met} of {len(rows)} seed sets; median {mid:.3g}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--bf-runs", type=int, default=None)
    ap.add_argument("--seconds", type=float, default=0.5)
    ap.add_argument("--tilt", choices=("signature", "shift"), default="signature")
    ap.add_argument("--stage", type=int, default=8, help="the runs' seeds: spawn_key (stage, i)")
    ap.add_argument("--stages", default=None, help="several seed sets, e.g. 8,10,11")
    ap.add_argument("--table", action="store_true", help="one markdown row a seed set")
    a = ap.parse_args(argv)
    a.bf_runs = a.runs if a.bf_runs is None else a.bf_runs
    system = reference_system()
    simulate(system, duration=0.01, seeds=[0])  # load the compiled kernels before timing
    SignatureTilt.for_monitor(system.monitor, 4).run_log_weights([0, 1], 4)
    stages = [a.stage] if a.stages is None else [int(x) for x in a.stages.split(",")]
    rows = [_one(system, a, st) for st in stages]
    if a.table:
        print(_table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
