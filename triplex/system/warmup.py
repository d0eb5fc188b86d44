"""Load every compiled kernel the system uses, once per process, before the first frame.

The kernels (:mod:`triplex._kernels`, :mod:`triplex.sensors._glrt_kernels`,
:mod:`triplex.processors._voting_kernels`, :mod:`triplex.processors._output_check_kernels`,
:mod:`triplex.sensors._monitor_kernels`,
:mod:`triplex.system._recorder_kernels`, :mod:`triplex.system._agreement_kernels`,
:mod:`triplex.sensors._kalman_kernels`, :mod:`triplex.actuators._servovalve_kernels`) are
compiled by numba on their first call and cached on disk (``cache=True``: in ``__pycache__``
beside the source, or ``NUMBA_CACHE_DIR``), so a later process only loads them. Either costs
time that must not fall in a frame: a channel process that loaded its kernels in its first
frame would miss its deadline. :func:`warm_up` calls each kernel once on tiny inputs of the
types the system passes (the same specialisations), when a channel or the physics is built.

:func:`kernels_cached` tells beforehand whether that will be a load (about a second) or a
compilation (:data:`COMPILE_SECONDS`), so that a campaign can say so instead of sitting at 0.
"""

from __future__ import annotations

import importlib
import time

import numpy as np

__all__ = ["COMPILE_SECONDS", "KERNEL_MODULES", "kernels_cached", "warm_up"]

_done: float | None = None

COMPILE_SECONDS = 45
"""About how long the one-time compilation takes on one idle core: measured 43.7 s of CPU
(85.8 s of wall time on the shared, loaded 2-core development machine) with an empty cache,
``NUMBA_CACHE_DIR=$(mktemp -d) python -c "from triplex.system.warmup import warm_up; warm_up()"``
under ``time``; loading the cached kernels took 0.6 s."""

KERNEL_MODULES = (
    "triplex._kernels",
    "triplex.actuators._servovalve_kernels",
    "triplex.processors._voting_kernels",
    "triplex.processors._output_check_kernels",
    "triplex.system._words_kernels",
    "triplex.sensors._glrt_kernels",
    "triplex.sensors._kalman_kernels",
    "triplex.sensors._monitor_kernels",
    "triplex.system._recorder_kernels",
    "triplex.system._agreement_kernels",
    "triplex.system._channel_kernels",
    "triplex.system._node_kernels",
    "triplex.system._physics_kernels",
    "triplex._health_kernels",
    "triplex.loop._identification_kernels",
    "triplex._quantizer_kernels",
    "triplex.sensors._plane1_kernels",
    "faults._inject_kernels",
    "triplex.sensors._analytical_kernels",
)
"""The modules whose numba kernels :func:`warm_up` loads."""


def kernels_cached() -> bool | None:
    """Whether :func:`warm_up` will only load kernels: True if this process has them already or
    each module of :data:`KERNEL_MODULES` has an up-to-date entry in numba's on-disk cache (an
    index whose source stamp matches the file: an edited module counts as not cached; helpers
    only ever inlined into other kernels have no entry of their own, hence per module), False
    if a module has none; None if numba's cache cannot be inspected (its layout is numba's own,
    not a public API). Nothing is compiled or loaded."""
    if _done is not None:
        return True
    try:
        from numba.core.dispatcher import Dispatcher

        for name in KERNEL_MODULES:
            caches = [
                getattr(obj, "_cache")  # noqa: B009 - numba's own attribute, not typed
                for obj in vars(importlib.import_module(name)).values()
                if isinstance(obj, Dispatcher)
                and type(getattr(obj, "_cache", None)).__name__ not in ("NullCache", "NoneType")
            ]
            if not any(c._cache_file._load_index() for c in caches):
                return False
    except Exception:  # numba's internals moved: say nothing rather than something wrong
        return None
    return True


def warm_up() -> float:
    """Load (or compile) the kernels in this process; the seconds it took the first time
    (0.0 on later calls)."""
    global _done
    if _done is not None:
        return 0.0
    import triplex.system._channel_kernels as ck
    from triplex._kernels import row_matmul
    from triplex.actuators._servovalve_kernels import servo_step
    from triplex.processors._output_check_kernels import read_back_step
    from triplex.processors._voting_kernels import vote_step
    from triplex.sensors import _glrt_kernels as g
    from triplex.sensors._kalman_kernels import kalman_predict, kalman_update
    from triplex.sensors._monitor_kernels import decide
    from triplex.system._agreement_kernels import agree_groups, relay_copies
    from triplex.system._recorder_kernels import record_frame

    t0 = time.perf_counter()
    from triplex._kernels import _row_matmul_par, controller_step

    row_matmul(np.zeros((1, 2)), np.zeros((3, 2)))
    _row_matmul_par(np.zeros((1, 2)), np.zeros((3, 2)))
    controller_step(
        np.zeros((1, 6)), np.zeros(1), np.zeros((1, 2, 2)), np.zeros((2, 2, 6)), np.zeros((2, 2)),
        np.zeros(6), 0.0, np.zeros((6, 6)), np.zeros(6),
    )  # fmt: skip
    for rows in (1, g.PARALLEL_ROWS + 1):  # the serial and the parallel driver
        w, p = 4, 5
        start = np.zeros(rows, dtype=np.int64)
        for pp in (1, p):
            g.mean_glr_step(
                np.zeros((rows, pp, w)), np.zeros((rows, 1)), np.zeros((1, pp, w)),
                np.zeros((pp, pp, w)), np.zeros((pp * (pp + 1) // 2, w)), np.ones(w, np.bool_),
                start, 0, np.empty(rows), np.empty(rows, np.int64), np.empty((rows, pp)),
            )  # fmt: skip
        g.variance_glr_step(
            np.zeros((rows, w)), np.zeros((rows, 1)), np.ones((1, 1)), start, 0,
            np.full(rows, -1, np.int64), np.empty(rows), np.empty(rows, np.int64), np.empty(rows),
        )  # fmt: skip
    x, p1 = np.zeros((1, 1)), np.ones((1, 1, 1))
    kalman_predict(x, p1, p1, p1, np.zeros((1, 1, 0)), np.zeros((1, 0)))
    kalman_update(x, p1, x, p1, p1)
    f33, b33s, i33 = np.zeros((1, 3)), np.zeros((1, 3), np.bool_), np.zeros((1, 3), np.int64)
    servo_step(
        np.zeros(1), f33, np.zeros(1), f33, b33s, i33, i33, 0, f33, i33, f33, b33s, b33s, b33s,
        np.ones(3), np.zeros(3), 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1, True, True, 1.0, 1, True, 1,
        True, 1.0, 1.0, 1,
    )  # fmt: skip
    i3, b3i = np.zeros((1, 3), np.int64), np.zeros((1, 3), np.bool_)
    vote_step(
        i3, b3i.copy(), b3i.copy(), 1.0, 1, 0, b3i, i3.copy(), b3i.copy(), i3.copy(), i3.copy(),
        np.zeros(1, np.int64), np.zeros(1, np.bool_), np.zeros(1), np.empty(1),
        np.empty(1, np.int64), np.empty(1, np.bool_), b3i.copy(),
    )  # fmt: skip
    y3, i1, f1 = np.zeros((1, 3)), np.zeros(1, np.int64), np.zeros(1)
    bb = np.zeros(1, np.bool_)
    decide(
        y3, np.zeros(3), np.zeros(3, np.int64), np.zeros(3), np.zeros(3, np.int64), True, 1.0,
        1.0, 1, 1, 1.0, 1, 1, 0, np.zeros((1, 3), np.int64), b3i.copy(), i3.copy(), b3i.copy(),
        i3.copy(), bb.copy(), i1.copy(), y3.copy(), i3.copy(), i3.copy(), y3.copy(), f1.copy(),
        bb.copy(), b3i.copy(), y3.copy(), b3i.copy(), i1.copy(), bb.copy(), bb.copy(), True,
        b3i.copy(), b3i.copy(), b3i.copy(), b3i.copy(), i3.copy(), 1, 1, 0, b3i.copy(), i1.copy(),
        i1.copy(), b3i.copy(),
    )  # fmt: skip
    b33 = np.zeros((1, 3, 3), np.bool_)
    record_frame(
        0, 1, 0, 0.0, b3i, b33, b33, i3, b3i, b3i, i1, b3i, b3i, i1, b3i, b3i, f1, f1, f1,
        np.zeros((3, 1, 3), np.int64), np.zeros((3, 1, 3), np.bool_), np.zeros((3, 1, 3), np.int64),
        np.zeros((3, 1, 3)), np.zeros((3, 1, 3), np.int64), np.zeros((3, 1), np.int64),
        np.zeros((3, 1), np.int64), i1.copy(), i3.copy(), i3.copy(), i1.copy(), i3.copy(),
        i1.copy(), i3.copy(), i3.copy(), f1.copy(), f1.copy(), np.zeros((1, 1)),
        np.zeros((1, 1)), b33, i3.copy(), i3.copy(), i1.copy(),
    )  # fmt: skip
    i33c, b33c = np.zeros((1, 3, 3, 3), np.int64), np.zeros((1, 3, 3, 3), np.bool_)
    relay_copies(np.zeros((1, 3, 3), np.int64), b3i, i33c, b33c)
    agree_groups(i33c.reshape(-1, 3), b33c.reshape(-1, 3), 0, np.empty(9, np.int64),
                 np.empty(9, np.bool_), np.empty(9, np.bool_))  # fmt: skip
    i14, b1 = np.zeros((1, 4), np.int64), np.zeros(1, np.bool_)
    read_back_step(i14, i14, b1, 1, 1, 1, 4095, np.zeros(1, np.int64), i14.copy(), i14.copy(),
                   i14.copy(), b1.copy(), b1.copy())  # fmt: skip
    b1f, i1f, f1f = np.zeros(1, np.bool_), np.zeros(1, np.int64), np.zeros(1)
    ck.flag_events(0, 1, 1, 1, 1.0, 1.0, b1f, b1f, f1f.copy(), b1f.copy(), i1f.copy(), i1f.copy())
    ck.adapt_rows(0, 1, 0, 1.0, 1.0, 1, 1, f1f, b1f, i1f, i1f, b1f.copy(), i1f, b1f.copy(),
                  b1f.copy())  # fmt: skip
    ck.after_identification(0, 1, 1, f1f, 1.0, b1f, b1f, i1f.copy(), b1f.copy())
    ck.after_monitor(0, 1, 1, 4, 1, b3i, b3i, i1f, b1f, b1f.copy(), i1f.copy(), b1f.copy())
    from triplex._quantizer_kernels import decode_array, encode_array

    encode_array(np.zeros(1), 1.0, 2048, 4095, np.zeros(1, np.int64))
    decode_array(np.zeros(1, np.int64), 2048, 1.0, np.zeros(1))
    from triplex.sensors import _analytical_kernels as ak

    f2, f1a = np.zeros((1, 1)), np.zeros(1)
    y3 = np.zeros((1, 3))
    ak.residual_rows(0, 1, np.zeros((1, 3, 1)), f2.copy(), f2.copy(), f2, f1a, f1a, 0.0, f2,
                     f1a, f1a, 0.0, f2, f1a, f1a, y3, f1a, f1a, y3.copy())  # fmt: skip
    _done = time.perf_counter() - t0
    return _done
