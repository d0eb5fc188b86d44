"""Thorough Monte Carlo runs of the triplex system (``python -m pytest -m slow``, ~10 min)."""

from __future__ import annotations

import numpy as np
import pytest

from faults import REFERENCE_SIZES, reference_fault, reference_onset
from triplex.loop.closed_loop import Harmonic, Manoeuvre
from triplex.system import reference_system, simulate

PLANES = ("sensor", "controller", "actuator")
KINDS = list(REFERENCE_SIZES)  # the open coil too: the current check sees it at any demand


@pytest.mark.slow
@pytest.mark.parametrize(("plane", "kind"), KINDS)
def test_every_kind_over_100_seeds_is_caught_in_its_channel(plane: str, kind: str) -> None:
    seeds = list(range(100))
    ch = np.array([s % 3 + 1 for s in seeds])
    at0 = reference_onset(plane, kind)
    faults = [reference_fault(plane, c, kind, at=np.where(ch == c, at0, np.inf)) for c in (1, 2, 3)]
    # 2.5 s: the last 0.5 s starts 1.0 s after the fault, past a hardover's ring-down (the
    # loop's slowest time constant is 0.14 s).
    m = simulate(reference_system(), faults, duration=2.5, seeds=seeds).metrics
    rows = np.arange(len(seeds))
    iso = np.stack([m[f"{plane}.{c}.isolated"] for c in (1, 2, 3)], 1)[rows, ch - 1]
    assert iso.all()
    wrong = sum(
        (m[f"{p}.{c}.isolated"] * ~((p == plane) & (ch == c))).sum()
        for p in PLANES
        for c in (1, 2, 3)
    )
    assert wrong == 0
    assert np.all(m["isolation_db"] > 75.0)


@pytest.mark.slow
def test_thousand_fault_free_manoeuvre_runs_isolate_nothing() -> None:
    m = simulate(
        reference_system(),
        [],
        duration=2.0,
        seeds=range(10_000, 11_000),
        disturbance=[Harmonic(1000.0, 135.72), Manoeuvre(3.0, ramp_time=1.0, start=0.5)],
    ).metrics
    for p in PLANES:
        for c in (1, 2, 3):
            assert m[f"{p}.{c}.isolated"].sum() == 0
            assert m[f"{p}.{c}.false_alarms"].sum() == 0


@pytest.mark.slow
def test_the_process_engine_gives_the_fault_tables_bits_over_whole_runs() -> None:
    # The default run checks the engines' equality on 0.3 s runs; here every kind of the
    # reference table at its reference onset, 2.5 s runs (past ring-down and re-identification).
    cases = [(p, k, c) for (p, k) in REFERENCE_SIZES for c in (1, 2, 3)]
    n = len(cases) + 1
    faults = []
    for i, (plane, kind, c) in enumerate(cases):
        at = np.full(n, np.inf)
        at[i] = reference_onset(plane, kind)
        faults.append(reference_fault(plane, c, kind, at=at))
    args = {"duration": 2.5, "seeds": range(n), "traces": True}
    a = simulate(reference_system(), faults, **args)  # type: ignore[arg-type]
    b = simulate(reference_system(), faults, engine="processes", **args)  # type: ignore[arg-type]
    for k, v in a.metrics.items():
        assert np.array_equal(v, b.metrics[k], equal_nan=True), k
    for k, v in a.traces.items():
        assert np.array_equal(v, b.traces[k]), k
