"""Compiled row steps of the intermittent-fault accounting (:mod:`triplex.health`, numba).

The only implementation of :meth:`~triplex.health.EventCounter.update` and
:meth:`~triplex.health.PairEventLocator.update`: the classes, the voting node's kernel
(:mod:`triplex.system._node_kernels`) and the physics' (:mod:`triplex.system._physics_kernels`)
all call the row functions here, so a run gives the same bits alone or in a batch (integer
logic only). Every state array is updated in place.

``event_rows(lo, hi, count, since, previous, tripped, window, events, enabled, flags, ok, trip)``
(rows ``lo..hi-1``; ``U`` units):

- state: ``count`` (B, U) int64 (events in the current chain), ``since`` (B, U) int64 (samples
  since the last event), ``previous`` (B, U) bool (last sample's flags), ``tripped`` (B, U)
  bool (latched: ever isolated by its count);
- parameters: ``window`` int (samples), ``events`` int, ``enabled`` bool;
- inputs: ``flags`` (B, U) bool (the plane flags the unit now), ``ok`` (B, U) bool (in service);
- output: ``trip`` (B, U) bool (isolated by its count at this sample).

``pair_event_rows(lo, hi, previous, pair_since, count, since, age, pairs, window, events,
enabled, alarms, in_use, located)``: plane 1's locator (eq. 11 over the event window);
state ``previous`` (B, 3) bool, ``pair_since``, ``count``, ``since``, ``age``, ``pairs``
(B, 3) int64; parameters as above; inputs ``alarms``, ``in_use`` (B, 3) bool of pairs
(1,2), (2,3), (3,1); output ``located`` (B, 3) bool of sensors.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["NEVER", "event_rows", "pair_event_rows"]

NEVER = np.iinfo(np.int64).max // 4
"""The locator's "no event yet" age (:class:`~triplex.health.PairEventLocator`)."""


@numba.njit(cache=True, nogil=True, inline="always")
def _event_row(
    r: int, count: np.ndarray, since: np.ndarray, previous: np.ndarray, tripped: np.ndarray,
    window: int, events: int, enabled: bool, f: np.ndarray, ok: np.ndarray, trip: np.ndarray,
) -> bool:  # fmt: skip
    """One row ``r`` of :meth:`EventCounter.update`: ``f``, ``ok``, ``trip`` are the row's
    (U,) flags, units in service and (written) trips; returns whether any unit tripped."""
    any_trip = False
    for u in range(count.shape[1]):
        if not enabled:  # nothing counted, nothing isolated: only the flags remembered
            previous[r, u] = f[u]
            trip[u] = False
            continue
        since[r, u] += 1
        # an event: the flag rises on a unit in service (one sample is one event)
        event = f[u] and not previous[r, u] and ok[u]
        chained = since[r, u] <= window
        if event:
            count[r, u] = count[r, u] + 1 if chained else 1
            since[r, u] = 0
        t = event and count[r, u] >= events
        if t:
            count[r, u] = 0
            tripped[r, u] = True
        previous[r, u] = f[u]
        trip[u] = t
        any_trip = any_trip or t
    return any_trip


@numba.njit(cache=True, nogil=True)
def event_rows(
    lo: int, hi: int, count: np.ndarray, since: np.ndarray, previous: np.ndarray,
    tripped: np.ndarray, window: int, events: int, enabled: bool, flags: np.ndarray,
    ok: np.ndarray, trip: np.ndarray,
) -> None:  # fmt: skip
    """:meth:`EventCounter.update` for rows ``lo..hi-1`` (the module docstring)."""
    for r in range(lo, hi):
        _event_row(r, count, since, previous, tripped, window, events, enabled, flags[r], ok[r],
                   trip[r])  # fmt: skip


@numba.njit(cache=True, nogil=True, inline="always")
def _pair_row(
    r: int, previous: np.ndarray, pair_since: np.ndarray, count: np.ndarray, since: np.ndarray,
    age: np.ndarray, pairs: np.ndarray, window: int, events: int, enabled: bool,
    a: np.ndarray, u: np.ndarray, out: np.ndarray, event: np.ndarray,
) -> None:  # fmt: skip
    """One row of :meth:`PairEventLocator.update`: ``a``, ``u`` the row's (3,) alarms and
    pairs in use, ``out`` (3,) the sensors located (written), ``event`` (3,) scratch."""
    any_event = False
    for p in range(3):
        event[p] = a[p] and not previous[r, p] and u[p]
        previous[r, p] = a[p]
        out[p] = False
        any_event = any_event or event[p]
    if not enabled:
        return
    for s in range(3):
        pair_since[r, s] += 1
        since[r, s] += 1
        age[r, s] += 1
    if not any_event:
        return
    three = u[0] and u[1] and u[2]  # all three sensors in use (eq. 11 needs three)
    for s in range(3):
        mine, other, opposite = s, (s + 2) % 3, (s + 1) % 3  # pair p = sensors (p, p+1)
        ev = event[mine] or event[other]
        if ev:
            bits = int(event[mine]) * (1 << mine) + int(event[other]) * (1 << other)
            n = 2 if event[mine] and event[other] else 1
            if since[r, s] <= window:  # chained
                count[r, s] += n
                pairs[r, s] |= bits
            else:
                count[r, s] = n
                pairs[r, s] = bits
                age[r, s] = 0
            since[r, s] = 0
        both = pairs[r, s] == (1 << mine) | (1 << other)
        # the third pair quiet over the window (not only since the chain began: an alarm of
        # it just before is a second fault's), and all three sensors in use (eq. 11)
        quiet = not event[opposite] and pair_since[r, opposite] > window
        out[s] = ev and count[r, s] >= events and both and quiet and three
    for p in range(3):
        if event[p]:
            pair_since[r, p] = 0
    if out[0] or out[1] or out[2]:
        for s in range(3):
            count[r, s] = 0
            pairs[r, s] = 0
            since[r, s] = NEVER


@numba.njit(cache=True, nogil=True)
def pair_event_rows(
    lo: int, hi: int, previous: np.ndarray, pair_since: np.ndarray, count: np.ndarray,
    since: np.ndarray, age: np.ndarray, pairs: np.ndarray, window: int, events: int,
    enabled: bool, alarms: np.ndarray, in_use: np.ndarray, located: np.ndarray,
) -> None:  # fmt: skip
    """:meth:`PairEventLocator.update` for rows ``lo..hi-1`` (the module docstring)."""
    event = np.empty(3, dtype=np.bool_)
    for r in range(lo, hi):
        _pair_row(r, previous, pair_since, count, since, age, pairs, window, events, enabled,
                  alarms[r], in_use[r], located[r], event)  # fmt: skip
