"""How long a manoeuvre's end costs isolation, fault-free
(:data:`triplex.claims.claims.MANOEUVRE_SETTLE`).

Run: ``python benchmarks/manoeuvre_settle.py [--disturbances 40] [--seeds 2] [--entropy 31]``.
Fault-free runs of 3 s of :func:`triplex.simulate` over the manoeuvres of disturbances drawn as
the claims draw them (:func:`triplex.claims.draw.draw_disturbance`, kept when the load factor is
not 0 and the ramp ends by 2.5 s, so that windows after it fit in the run). Per run, the
isolation over windows of 0.25 s (whole periods, the recorder's own fit:
``isolation_db_recovered`` is one of them) starting ``s`` after the ramp's end, ``s`` from 0 to
0.5 s in 10 ms steps; printed per disturbance: the lowest isolation during the ramp, the
lowest over windows starting within ``MANOEUVRE_SETTLE`` after its end and after that, and the
smallest ``s`` from which every window is at least ``MIN_ISOLATION_DB``. Writes nothing.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from triplex.claims.claims import MANOEUVRE_SETTLE, MIN_ISOLATION_DB
from triplex.claims.draw import draw_disturbance
from triplex.system import reference_system, simulate
from triplex.system.recorders import (
    _filter_response,
    _whole_periods,
    _windowed_fit,
    measurement_frequency,
)

WINDOW = 0.25  # s: the recovery window's length (0.75-1 s after the last isolation)


def _isolation(res: object, d: object, t0: float, system: object) -> np.ndarray:
    """Isolation (dB) of every run over ``[t0, t0 + WINDOW)`` (whole periods)."""
    tr = res.traces  # type: ignore[attr-defined]
    dist = d.disturbance()  # type: ignore[attr-defined]
    cfg = system.loop  # type: ignore[attr-defined]
    wb = measurement_frequency(dist, cfg.controller.omega_b)
    gain = float(np.abs(_filter_response(cfg, np.array([wb]))[0]))
    fd = sum(h.amplitude for h in dist.harmonics if math.isclose(h.omega, wb))
    y = tr["f_t_filtered"]
    a0 = np.full(y.shape[0], t0)
    a1 = _whole_periods(a0, a0 + WINDOW, wb)
    amp = _windowed_fit(y, tr["t"], wb, a0, a1) / gain
    return np.asarray(20.0 * np.log10(fd / amp))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--disturbances", type=int, default=40)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--entropy", type=int, default=31)
    a = ap.parse_args()
    system = reference_system()
    rng = np.random.default_rng(a.entropy)
    shown = 0
    worst_after, latest = math.inf, 0.0
    while shown < a.disturbances:
        d = draw_disturbance(rng)
        end = d.start + d.ramp
        if not d.g or end > 2.5 or d.start < 0.6:
            continue
        shown += 1
        seeds = [int(s) for s in rng.integers(0, 2**31, a.seeds)]
        res = simulate(system, [], 3.0, seeds=seeds, disturbance=d.disturbance(), traces=True)
        during = min(
            float(_isolation(res, d, t, system).min())
            for t in np.arange(d.start, end - WINDOW + 1e-9, 0.05)
        ) if d.ramp > WINDOW else math.nan  # fmt: skip
        offs = np.round(np.arange(0.0, 0.5 + 1e-9, 0.01), 2)
        offs = offs[end + offs + WINDOW <= 3.0]  # windows inside the run
        iso = np.stack([_isolation(res, d, end + s, system) for s in offs])  # (S, runs)
        low = iso.min(axis=1)
        settle = offs <= MANOEUVRE_SETTLE
        bad = np.nonzero(low < MIN_ISOLATION_DB)[0]
        first_ok = float(offs[bad[-1] + 1]) if bad.size else 0.0
        if (~settle).any():
            worst_after = min(worst_after, float(low[~settle].min()))
        latest = max(latest, first_ok)
        print(
            f"{d.amplitude:7.1f} N {d.g:+.2f} g ramp {d.ramp:.2f} s from {d.start:.2f}: "
            f"during {during:5.1f} dB, within {MANOEUVRE_SETTLE} s after {low[settle].min():5.1f},"
            f" later {low[~settle].min() if (~settle).any() else math.nan:5.1f}; "
            f">= {MIN_ISOLATION_DB:g} dB from {first_ok:.2f} s"
        )
    print(
        f"{shown} manoeuvres x {a.seeds} seeds: every window from {latest:.2f} s after the ramp "
        f"at least {MIN_ISOLATION_DB:g} dB; lowest from {MANOEUVRE_SETTLE} s: {worst_after:.1f} dB"
    )


if __name__ == "__main__":
    main()
