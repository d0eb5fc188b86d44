"""The machine's limit: the flops of one run-step counted from the kernels, the flop rate measured
here, and their ratio, the run-steps per second no implementation of this arithmetic can pass.

Run alone: ``python -m benchmarks.limit [--quick]``; :mod:`benchmarks.bench_system` prints every
whole-system figure as a fraction of :func:`limit`.

**Counted.** One run-step (one run advanced one 0.5 ms frame, fault-free, steady state, the
three channels' monitor shared: ``share_monitor``) does, part by part (a flop is an add, a
subtract, a multiply, or a compare used as a min, max or argmax; divisions, square roots and
logs apart; as the code is written, numba without ``fastmath``, so no FMA contraction):

- plane-1 mean GLR (``_glrt_kernels._mean_rows``, per pair): ``W (2 p m + p^2 + 2 p - 1)`` for
  ``d += G^T V^-1 e`` and the quadratic form (``_seg5``: 10 + 34 per candidate at p = 5), ``W``
  for the argmax, ``2 p^2`` for ``nu_hat`` of the winner;
- variance GLR (``_variance_core``, per pair or residual): ``10 + 3 W + 9 pos + 4 L`` and
  ``L + V`` divisions, ``L`` logs, where ``pos`` is the candidates above their mean, ``L`` the
  logs the exact pruning leaves (the hint's one included) and ``V`` the new maxima; the
  monitor's pairs first scan their candidates against the variance threshold (their floor:
  below it the statistic decides nothing) at :data:`REACH_FLOPS` each, and a row none of whose
  candidates can reach it takes no logarithm:
  data-dependent, so **measured** by :func:`pruning` (an exact replica of the kernel's
  candidate loop on a short run);
- the analytical check's mean and variance GLR per residual (W_a, p_a = 1: ``_seg1``);
- the rest, counted once from the code (2026-12-22, reference system: :data:`FIXED`):
  Kalman filters of the pairs 75, decision and in-lane checks 18, the analytical model 130,
  identification 225 and controller 163 (once per run, as the monitor: the three channels'
  are the same computation on the same inputs), per processor (x 3) amortised output checks
  158.5, gain coding 24, converters 16, lanes 4; servovalve 836, plant 518, node and the rest 70.

**Measured.** :func:`rates`: multiply-adds on vectors in L1 (a chain of 8 per element over
512 elements, so that the loop vectorises and many chains are in flight), logarithms and
divisions, each on every core at once; the limit is ``cores x flops/s / flops per run-step``
(the FP limit, the issue's definition) and, stricter, with the logs and divisions at their own
measured rates added (``limit_with_logs``).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from ._harness import table

# Counted from the code (see the module docstring), per run-step of the reference system.
FIXED = {
    "plane-1 Kalman filters": 75.0,
    "plane-1 decision, in-lane checks, input checks": 18.0,
    "analytical model and input checks": 130.0,
    # once per run where the monitor is shared (no asymmetric fault): the same inputs
    "identification (one for the three processors)": 225.3,
    "controller (one for the three channels)": 163.0,
    "processors x 3: output checks (amortised)": 3 * 158.5,
    "processors x 3: gain coding, converters, lanes": 3 * 44.0,
    "servovalve": 836.0,
    "plant": 518.0,
    "node, voted decode, recorder": 70.0,
}
FIXED_DIVISIONS = 125.0  # servovalve 65, codec, converters, identification, ratios
FIXED_LOGS = 3.0  # the pairs' Kalman log-likelihoods


@dataclass(frozen=True)
class Dims:
    """The detector dimensions of a system (``window``, signature size ``p``, pairs)."""

    w: int
    p: int
    pairs: int
    w_a: int
    residuals: int


def dims(system: Any) -> Dims:
    """The GLR dimensions of ``system`` (read off its monitor)."""
    from faults import FaultInjector
    from triplex.system.engines import BatchedChannels

    mon = BatchedChannels(system, 1, FaultInjector([], 1)).channel._monitor
    p = int(np.shape(mon._signature)[2])
    res = 3 if mon.model is not None else 0
    return Dims(mon.config.window, p, 3, mon.config.analytical_window, res)


def mean_glr_flops(w: int, p: int, m: int = 1) -> float:
    """Flops of one step of ``_mean_rows`` for one row (see the module docstring)."""
    return float(w * (2 * p * m + p * p + 2 * p - 1) + w + 2 * p * p)


def variance_glr_flops(w: int, pos: float, logs: float) -> float:
    """Flops of one step of ``_variance_rows`` for one row (m = 1)."""
    return 10.0 + 3.0 * w + 9.0 * pos + 4.0 * logs


REACH_FLOPS = 8.0
"""Flops per candidate of the monitor's pairs' branch-free pass against their variance floor
(``_glrt_kernels._reaches``: ``n``, ``x - n``, ``q``'s 4, the floor's product and compare)."""


def _replay(
    det: Any, hint: np.ndarray, k: int, floor: float = -math.inf
) -> tuple[list[tuple[int, int, int, int, int]], float]:
    """The variance kernel's candidate loop (``_variance_core``) replayed in Python on a
    detector's state after its step ``k``, from the hint it had before, with its ``floor`` (the
    monitor's pairs: the variance threshold, below which the statistic need not be exact;
    -inf: exact): per row the counts ``(candidates, pos, logs, wins, reach)`` (``reach``: the
    candidates the floor's branch-free pass scanned), and how far the pruned maximum is from
    the full one where it decides (relative), whose slot must be the detector's new hint."""
    s_, start, new_hint = det._s, det._start, det._hint
    w = s_.shape[1]
    slot0 = k % w
    counts, worst = [], 0.0
    for row in range(s_.shape[0]):
        sr = s_[row].tolist()
        hi_age = min(k - int(start[row]), w - 1)
        segments = ((max(0, slot0 - hi_age), slot0 + 1, slot0),
                    (max(slot0 + 1, slot0 + w - hi_age), w, slot0 + w))  # fmt: skip
        full, full_s = -math.inf, -1
        reach, through = 0, 0
        for s0, s1, top in segments:
            for s in range(s0, s1):
                n, x = float(top - s + 1), sr[s]
                exact = n * (x / n - 1.0 - math.log(x / n)) if x > n else 0.0
                if exact > full:
                    full, full_s = exact, s
                if floor > -math.inf:
                    reach += 1
                    q = (x - n) * (x - n) * (1.0 + 1e-9) + 1e-9 * (x + n)
                    through += int(x > n and not (q < math.inf and q <= floor * (x + n)))
        if floor > -math.inf and through == 0:  # gated: no logarithm, reported as 0
            counts.append((reach, 0, 0, 0, reach))
            if full >= floor or int(new_hint[row]) != -1:
                worst = math.inf  # the replica is not the kernel's loop
            continue
        best, pos, logs, wins, cand, ref, best_s = -math.inf, 0, 0, 0, 0, floor, -1
        hs = int(hint[row])
        if 0 <= hs < w:
            age_h = slot0 - hs if hs <= slot0 else slot0 - hs + w
            if age_h <= hi_age and sr[hs] > age_h + 1.0:
                lm = sr[hs] / (age_h + 1.0)
                ref, logs = max(floor, (age_h + 1.0) * (lm - 1.0 - math.log(lm))), 1
        for s0, s1, top in segments:
            for s in range(s0, s1):
                cand += 1
                n, x = float(top - s + 1), sr[s]
                v = 0.0
                if x > n:
                    pos += 1
                    r = best if best > ref else ref
                    q = (x - n) * (x - n) * (1.0 + 1e-9) + 1e-9 * (x + n)
                    if q < math.inf and q <= r * (x + n):
                        continue
                    v = n * (x / n - 1.0 - math.log(x / n))
                    logs += 1
                if v > best:
                    best, wins, best_s = v, wins + 1, s
        counts.append((cand, pos, logs, wins, reach))
        if full >= floor:  # where the statistic decides, it is exact
            worst = max(worst, abs(best - full) / max(abs(full), 1e-300))
            if best_s != full_s:
                worst = math.inf
        if best_s != int(new_hint[row]):
            worst = math.inf  # the replica is not the kernel's loop
    return counts, worst


def pruning(frames: int = 1600, seed: int = 1) -> dict[str, dict[str, float]]:
    """Per row-step, from frame 700 on (steady state), for the pairs' and the analytical
    variance GLR: candidates, ``pos`` (above their mean), ``logs`` (after the exact pruning),
    ``wins`` (new maxima): the kernel's candidate loop replayed in Python after each frame on
    the detectors' state (results unchanged; ``replica`` says how far the replayed statistic is
    from the full evaluation's, and it must pick the kernel's slot), one fault-free run of
    ``frames`` frames. The monitor runs both detectors inside its compiled step
    (:mod:`triplex.sensors._plane1_kernels`), so the replay reads their arrays after it."""
    from triplex.system import reference_system
    from triplex.system.simulation import Simulation

    counts: dict[str, list[tuple[int, int, int, int, int]]] = {"pairs": [], "analytical": []}
    worst = 0.0
    with Simulation(reference_system(), duration=frames * 5e-4, seeds=[seed]) as sim:
        for frame in range(frames):
            mon = sim._bank.channel._monitor  # type: ignore[attr-defined]
            dets, floors = {}, {"pairs": float(mon.variance_threshold), "analytical": -math.inf}
            if mon._batch is not None:
                dets = {"pairs": mon._var, "analytical": mon._check._var}
            hints = {key: det._hint.copy() for key, det in dets.items()}
            sim.step()
            if frame < 700:
                continue
            for key, det in dets.items():
                rows, w = _replay(det, hints[key], det._k - 1, floors[key])
                counts[key].extend(rows)
                worst = max(worst, w)
    out = {"replica": {"max_rel_diff": worst}}
    for key, rows in counts.items():
        a = np.asarray(rows, dtype=np.float64).reshape(-1, 5)
        names = ("candidates", "pos", "logs", "wins", "reach")
        out[key] = dict(zip(names, a.mean(axis=0), strict=True))
    return out


def flops_per_run_step(d: Dims, pr: dict[str, dict[str, float]]) -> dict[str, float]:
    """Flops of one run-step, part by part (see the module docstring)."""
    pp, pa = pr["pairs"], pr["analytical"]
    parts = {
        "plane-1 mean GLR": d.pairs * mean_glr_flops(d.w, d.p),
        "plane-1 variance GLR": d.pairs
        * (variance_glr_flops(d.w, pp["pos"], pp["logs"]) + REACH_FLOPS * pp["reach"]),
        "analytical mean GLR": d.residuals * mean_glr_flops(d.w_a, 1),
        "analytical variance GLR": d.residuals * variance_glr_flops(d.w_a, pa["pos"], pa["logs"]),
    }
    parts.update(FIXED)
    return parts


def logs_and_divisions(d: Dims, pr: dict[str, dict[str, float]]) -> tuple[float, float]:
    """Logs and divisions of one run-step."""
    pp, pa = pr["pairs"], pr["analytical"]
    logs = d.pairs * pp["logs"] + d.residuals * pa["logs"] + FIXED_LOGS
    divs = (
        d.pairs * (pp["logs"] + pp["wins"])
        + d.residuals * (pa["logs"] + pa["wins"])
        + FIXED_DIVISIONS
    )
    return logs, divs


@numba.njit(nogil=True, cache=True)
def _madd(x: np.ndarray, n: int, a: float, b: float) -> float:
    for _ in range(n):
        for j in range(x.shape[0]):
            v = x[j]
            v = v * a + b
            v = v * a + b
            v = v * a + b
            v = v * a + b
            v = v * a + b
            v = v * a + b
            v = v * a + b
            v = v * a + b
            x[j] = v
    return x[0]


@numba.njit(nogil=True, cache=True)
def _logs(x: np.ndarray, n: int) -> float:
    acc = 0.0
    for i in range(n):
        for j in range(x.shape[0]):
            acc += np.log(x[j] + i)
    return acc


@numba.njit(nogil=True, cache=True)
def _divs(x: np.ndarray, n: int) -> float:
    for _ in range(n):
        for j in range(x.shape[0]):
            x[j] = 1.0000001 / x[j]
    return x[0]


@numba.njit(parallel=True, cache=True)
def _on_cores(kind: int, threads: int, n: int) -> float:
    out = np.zeros(threads)
    for t in numba.prange(threads):
        x = np.empty(512)
        for j in range(512):
            x[j] = 1.0 + j * 1e-3
        if kind == 0:
            out[t] = _madd(x, n, 0.9999999, 1e-9)
        elif kind == 1:
            out[t] = _logs(x, n)
        else:
            out[t] = _divs(x, n)
    return out.sum()


def _rate(kind: int, ops_per_element: int, threads: int, seconds: float) -> float:
    """Operations per second on ``threads`` cores at once: the best of three timed calls."""
    _on_cores(kind, threads, 1)
    n = 64
    while True:  # grow the call until it lasts about a tenth of ``seconds``
        t0 = time.perf_counter()
        _on_cores(kind, threads, n)
        dt = time.perf_counter() - t0
        if dt > seconds / 10 or n > 1 << 30:
            break
        n *= 4
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        _on_cores(kind, threads, n)
        best = min(best, time.perf_counter() - t0)
    return ops_per_element * 512 * n * threads / best


def rates(threads: int | None = None, seconds: float = 1.0) -> dict[str, float]:
    """Measured flops/s, logs/s and divisions/s with ``threads`` (default all cores) busy."""
    th = threads or os.cpu_count() or 1
    numba.set_num_threads(min(th, numba.config.NUMBA_NUM_THREADS))
    return {
        "threads": float(th),
        "flops_per_s": _rate(0, 16, th, seconds),
        "logs_per_s": _rate(1, 1, th, seconds),
        "divisions_per_s": _rate(2, 1, th, seconds),
    }


_CACHE: dict[str, Any] = {}


def limit(quick: bool = False, measure: Callable[..., dict[str, float]] = rates) -> dict[str, Any]:
    """The flops of a run-step, the measured rates, and the limits in run-steps/s."""
    if "limit" in _CACHE:
        return dict(_CACHE["limit"])
    from triplex.system import reference_system

    d = dims(reference_system())
    pr = pruning(800 if quick else 1600)
    parts = flops_per_run_step(d, pr)
    flops = sum(parts.values())
    logs, divs = logs_and_divisions(d, pr)
    r = measure(seconds=0.1 if quick else 1.0)
    fp = r["flops_per_s"] / flops
    strict = 1.0 / (flops / r["flops_per_s"] + logs / r["logs_per_s"] + divs / r["divisions_per_s"])
    out = {"parts": parts, "flops": flops, "logs": logs, "divisions": divs, "pruning": pr,
           "rates": r, "limit": fp, "limit_with_logs": strict}  # fmt: skip
    _CACHE["limit"] = out
    return dict(out)


def run(quick: bool = False) -> dict[str, Any]:
    """The limit, as a table (``python -m benchmarks --only limit``)."""
    lim = limit(quick)
    rows = [[k, f"{v:,.0f}", f"{100 * v / lim['flops']:.1f} %"] for k, v in lim["parts"].items()]
    rows.append(["total", f"{lim['flops']:,.0f}", "100 %"])
    r = lim["rates"]
    print(table(
        "\nThe machine's limit: flops per run-step counted from the kernels (plus "
        f"{lim['logs']:.0f} logs, {lim['divisions']:.0f} divisions)",
        ["part", "flops", "share"], rows,
    ))  # fmt: skip
    print(
        f"measured on {r['threads']:.0f} cores at once: {r['flops_per_s'] / 1e9:.1f} GFLOP/s "
        f"(multiply-adds in L1), {r['logs_per_s'] / 1e6:.0f} M logs/s, "
        f"{r['divisions_per_s'] / 1e6:.0f} M divisions/s\n"
        f"limit: {lim['limit']:,.0f} run-steps/s (flops only), {lim['limit_with_logs']:,.0f} "
        "with the logs and divisions at their own rates"
    )
    return {"limit": lim}


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m benchmarks.limit", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--quick", action="store_true")
    run(ap.parse_args().quick)
