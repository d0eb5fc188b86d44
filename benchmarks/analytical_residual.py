"""Plane 1's analytical sensor (:mod:`triplex.sensors.analytical`): its residual fault-free,
and the smallest second sensor fault it locates.

Run: ``python benchmarks/analytical_residual.py free [--cases 24] [--runs 4]`` or
``python benchmarks/analytical_residual.py sweep --kind bias [--runs 368] [--sizes ...]`` or
``python benchmarks/analytical_residual.py cost [--batch 256] [--duration 0.5] [--repeat 3]``
(run-steps/s of fault-free batches with the check on and off, alternating).

``free``: healthy runs of 3 s of :func:`triplex.simulate` under the extremes of the claims'
disturbances (:data:`triplex.claims.space.DISTURBANCES`: 200 N, 2000 N with a 1000 N second
harmonic, 2000 N with +/-3 g ramped over 0.2 s at 0 s and at 1 s, rotor speed -0.5 % and
+0.5 %) and ``--cases`` disturbances drawn from the space as the claims draw them
(:func:`triplex.claims.draw.draw_disturbance`, seed 18); per case ``--runs`` seeds. It prints,
over the samples each residual is judged at (``testable``), the residual's mean and std, and
the largest mean and variance GLR statistics, over their thresholds and in absolute terms:
the numbers ``SensorMonitorConfig.analytical_threshold`` and
``analytical_variance_threshold`` are set from.

``sweep``: two-fault runs of 0.55 s under the paper's 1000 N harmonic: sensor 1 reads zero
from 0.31 s (its flat-line check isolates it), the second fault on sensor 2 or 3 (alternating)
from 0.35 s (an intermittent one with period 20 ms, duty 0.5); a run is located when, at the
end, the second sensor is isolated, no healthy one is, the status is ``SIMPLEX`` and no channel
is fail-passive. Prints, per size, the located count and the exact
Clopper-Pearson two-sided 95 % interval (``scipy.stats.beta``).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from typing import Any

import numpy as np
import scipy.stats

import triplex
from faults import Fault
from triplex.claims.draw import draw_disturbance
from triplex.claims.space import DisturbanceCase
from triplex.sensors import analytical as A


class _Tap:
    """Collects what every :class:`~triplex.sensors.analytical.AnalyticalCheck` judged."""

    def __init__(self) -> None:
        self.n = 0
        self.s1 = 0.0
        self.s2 = 0.0
        self.mean_max = 0.0
        self.var_max = 0.0
        self.alarms = 0
        self._orig = A.AnalyticalCheck.update

    def install(self) -> None:
        tap = self

        def update(check: A.AnalyticalCheck, *args: Any, **kw: Any) -> A.AnalyticalResult:
            r = tap._orig(check, *args, **kw)
            ok = r.testable
            tap.n += int(ok.sum())
            tap.s1 += float(r.residual[ok].sum())
            tap.s2 += float((r.residual[ok] ** 2).sum())
            if ok.any():
                tap.mean_max = max(tap.mean_max, float(r.statistic[ok].max()))
                tap.var_max = max(tap.var_max, float(r.variance_statistic[ok].max()))
            tap.alarms += int(r.alarm.sum())
            return r

        A.AnalyticalCheck.update = update  # type: ignore[method-assign, assignment]


def _cases(n: int) -> dict[str, DisturbanceCase]:
    out = {
        "200 N": DisturbanceCase(amplitude=200.0),
        "1000 N": DisturbanceCase(),
        "2000 N + 1000 N 2nd": DisturbanceCase(amplitude=2000.0, second=1000.0),
        "2000 N 3 g/0.2 s @0": DisturbanceCase(amplitude=2000.0, g=3.0, ramp=0.2, start=0.0),
        "2000 N -3 g/0.2 s @1": DisturbanceCase(amplitude=2000.0, g=-3.0, ramp=0.2, start=1.0),
        "1000 N speed -0.5 %": DisturbanceCase(speed=0.995),
        "1000 N speed +0.5 %": DisturbanceCase(speed=1.005),
    }
    rng = np.random.default_rng(18)
    for i in range(n):
        d = draw_disturbance(rng)
        out[f"drawn {i}: {d}"] = d
    return out


def free(cases: int, runs: int) -> None:
    system = triplex.reference_system()
    c = system.monitor
    total = _Tap()
    t0 = time.perf_counter()
    for name, d in _cases(cases).items():
        tap = _Tap()
        tap.install()
        triplex.simulate(
            system,
            [],
            3.0,
            range(runs),
            disturbance=d.disturbance().harmonics
            + ((d.disturbance().manoeuvre,) if d.disturbance().manoeuvre else ()),
        )
        A.AnalyticalCheck.update = tap._orig  # type: ignore[method-assign]
        m = tap.s1 / max(tap.n, 1)
        sd = np.sqrt(max(tap.s2 / max(tap.n, 1) - m * m, 0.0))
        mean_abs = tap.mean_max * c.analytical_threshold
        var_abs = tap.var_max * c.analytical_variance_threshold
        print(f"{name}: residual mean {m * 1e6:+.3f} um std {sd * 1e6:.3f} um; max mean GLR "
              f"{tap.mean_max:.3f} x threshold ({mean_abs:.1f}), max variance GLR "
              f"{tap.var_max:.3f} x ({var_abs:.1f}); alarms {tap.alarms}", flush=True)  # fmt: skip
        total.n += tap.n
        total.s1 += tap.s1
        total.s2 += tap.s2
        total.mean_max = max(total.mean_max, tap.mean_max)
        total.var_max = max(total.var_max, tap.var_max)
        total.alarms += tap.alarms
    m = total.s1 / total.n
    sd = np.sqrt(total.s2 / total.n - m * m)
    print(f"all: {total.n} judged sensor-samples, residual mean {m * 1e6:+.3f} um std "
          f"{sd * 1e6:.3f} um; max mean GLR {total.mean_max:.3f} x threshold "
          f"{c.analytical_threshold} ({total.mean_max * c.analytical_threshold:.1f}); max variance "
          f"GLR {total.var_max:.3f} x threshold {c.analytical_variance_threshold} "
          f"({total.var_max * c.analytical_variance_threshold:.1f}); alarms {total.alarms} "
          f"({time.perf_counter() - t0:.0f} s)")  # fmt: skip


class _Last:
    """Channel 1's monitor at the last frame: isolated sensors, status, fail-passive."""

    def record(self, frame: Any) -> None:
        ch = frame.channels
        self.isolated = np.asarray(ch.sensor_isolated)[:, 0].copy()
        self.status = np.asarray(ch.sensor_status)[:, 0].copy()
        self.failsafe = np.asarray(ch.failsafe).any(axis=1)


def _second(kind: str, ch: np.ndarray, size: float) -> list[Fault]:
    params: dict[str, Any] = {
        "bias": {"size": size}, "drift": {"rate": size}, "noise": {"std": size},
        "intermittent": {"size": size, "period": 0.02, "duty": 0.5},
    }[kind]  # fmt: skip
    return [Fault("sensor", c, kind, at=np.where(ch == c, 0.35, np.inf), **params) for c in (2, 3)]


def sweep(kind: str, runs: int, sizes: list[float]) -> None:
    system = triplex.reference_system()
    ch = np.where(np.arange(runs) % 2 == 0, 2, 3)
    rows = np.arange(runs)
    for size in sizes:
        t0 = time.perf_counter()
        first = Fault("sensor", 1, "zero", at=0.31)
        rec = _Last()
        with triplex.Simulation(system, [first, *_second(kind, ch, size)], 0.55,
                                range(1000, 1000 + runs), recorders=[rec]) as sim:  # fmt: skip
            sim.run()
        iso = rec.isolated
        good = iso[:, 0] & iso[rows, ch - 1] & ~iso[rows, 4 - ch] & (rec.status == 3)
        good &= ~rec.failsafe
        k = int(good.sum())
        lo = scipy.stats.beta.ppf(0.025, k, runs - k + 1) if k > 0 else 0.0
        hi = scipy.stats.beta.ppf(0.975, k + 1, runs - k) if k < runs else 1.0
        wrong = int((iso[rows, 4 - ch]).sum())
        failed = int((rec.status == 4).sum())
        print(
            f"{kind} {size:g}: located {k} of {runs} (95 % CI {lo:.5f}-{hi:.5f}); healthy "
            f"isolated {wrong}, FAILED {failed}; {time.perf_counter() - t0:.0f} s",
            flush=True,
        )


def cost(batch: int, duration: float, repeat: int) -> None:
    """Run-steps/s of fault-free batches with the analytical check on and off, alternating."""
    on = triplex.reference_system()
    off = replace(on, monitor=replace(on.monitor, analytical=False))
    rates: dict[str, list[float]] = {"on": [], "off": []}
    steps = batch * round(duration / on.loop.controller.dt)
    for _ in range(repeat):
        for name, system in (("on", on), ("off", off)):
            t0 = time.perf_counter()
            triplex.simulate(system, [], duration, range(batch))
            rates[name].append(steps / (time.perf_counter() - t0))
    for name, r in rates.items():
        print(
            f"analytical check {name}: {batch} runs x {duration} s, run-steps/s median "
            f"{np.median(r):.0f} [{min(r):.0f}-{max(r):.0f}] over {repeat} (set-up included)"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("free")
    f.add_argument("--cases", type=int, default=24)
    f.add_argument("--runs", type=int, default=4)
    s = sub.add_parser("sweep")
    s.add_argument("--kind", choices=("bias", "drift", "noise", "intermittent"), required=True)
    s.add_argument("--runs", type=int, default=368)
    s.add_argument("--sizes", type=float, nargs="+", required=True)
    c = sub.add_parser("cost")
    c.add_argument("--batch", type=int, default=256)
    c.add_argument("--duration", type=float, default=0.5)
    c.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    if a.cmd == "free":
        free(a.cases, a.runs)
    elif a.cmd == "cost":
        cost(a.batch, a.duration, a.repeat)
    else:
        sweep(a.kind, a.runs, a.sizes)


if __name__ == "__main__":
    main()
