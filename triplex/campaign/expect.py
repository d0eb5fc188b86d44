"""A campaign's ``expect:``, judged run by run from the system's metrics.

:func:`judge` takes the metrics of a batch (arrays over runs, the names of
:func:`triplex.simulate`) and returns ``passed`` (B,) and ``reason`` (B,) strings: the failed
expectations of each run, joined by ``"; "`` (empty when it passed).

- ``isolated: [plane.c, ...]``: ``plane.c.isolated`` is 1 at the end of the run;
- ``not_isolated: [...]``: it is 0;
- ``max_detection_delay`` (s): every fault that happens in the run (onset before its end) has a
  ``detection_delay`` no larger (a fault never detected fails it);
- ``min_isolation_db``: ``isolation_db`` at least this (NaN fails: no measurement is no pass);
- ``max_false_alarms``: the false alarms of all planes and channels, summed, at most this;
- ``no_failsafe``: ``system.failsafe_at`` is NaN (the system never went fail-passive);
- ``min_recovered_db``: ``isolation_db_recovered`` (over 0.75-1 s after the last isolation in
  any plane) at least this; a run where nothing was isolated, or too late to measure it, has
  NaN there and is not judged by it (``isolated`` says what must be).

>>> import numpy as np
>>> from triplex.campaign.schema import Expect
>>> m = {"sensor.2.isolated": np.array([1.0, 0.0]), "isolation_db": np.array([45.0, 30.0])}
>>> judge(Expect(isolated=["sensor.2"], min_isolation_db=40.0), m, [], duration=2.0)
(array([ True, False]), ['', 'sensor.2 not isolated; isolation_db 30.0 < 40.0'])
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from faults.model import PLANES

from .schema import Expect

__all__ = ["judge"]


def judge(
    expect: Expect,
    metrics: Mapping[str, np.ndarray],
    faults: Sequence[tuple[str, np.ndarray]],
    *,
    duration: float,
) -> tuple[np.ndarray, list[str]]:
    """``(passed, reason)`` of every run; ``faults`` is ``(label, onset over runs)`` per fault
    (the labels of :func:`triplex.system.fault_labels`)."""
    n = len(next(iter(metrics.values()))) if metrics else 0
    reasons: list[list[str]] = [[] for _ in range(n)]

    def fail(mask: np.ndarray, text: str | np.ndarray) -> None:
        for i in np.flatnonzero(mask):
            reasons[i].append(text if isinstance(text, str) else str(text[i]))

    for ref in expect.isolated:
        fail(metrics[f"{ref}.isolated"] != 1, f"{ref} not isolated")
    for ref in expect.not_isolated:
        fail(metrics[f"{ref}.isolated"] == 1, f"{ref} isolated")
    if expect.max_detection_delay is not None:
        lim = expect.max_detection_delay
        for label, at in faults:
            happens = np.broadcast_to(np.asarray(at, dtype=np.float64), (n,)) < duration
            delay = metrics[f"{label}.detection_delay"]
            fail(happens & np.isnan(delay), f"{label} not detected")
            late = happens & (delay > lim)
            fail(late, np.array([f"{label} detected after {d:.4g} s > {lim} s" for d in delay]))
    if expect.min_isolation_db is not None:
        db = metrics["isolation_db"]
        lim_db = expect.min_isolation_db
        fail(
            ~(db >= lim_db),
            np.array([f"isolation_db {d:.1f} < {lim_db}" for d in db]),
        )
    if expect.max_false_alarms is not None:
        total = false_alarms(metrics)
        fail(
            total > expect.max_false_alarms,
            np.array([f"{int(c)} false alarms > {expect.max_false_alarms}" for c in total]),
        )
    if expect.min_recovered_db is not None:
        rec = metrics["isolation_db_recovered"]
        lim_rec = expect.min_recovered_db
        fail(
            rec < lim_rec,
            np.array([f"isolation_db_recovered {d:.1f} < {lim_rec}" for d in rec]),
        )
    if expect.no_failsafe:
        at = metrics["system.failsafe_at"]
        fail(np.isfinite(at), np.array([f"system went fail-passive at {a:.4g} s" for a in at]))
    passed = np.array([not r for r in reasons], dtype=bool)
    return passed, ["; ".join(r) for r in reasons]


def false_alarms(metrics: Mapping[str, np.ndarray]) -> np.ndarray:
    """False alarms of every plane and channel of each run, summed."""
    keys = [f"{p}.{c}.false_alarms" for p in PLANES for c in (1, 2, 3)]
    return np.asarray(np.sum([np.asarray(metrics[k]) for k in keys], axis=0))
