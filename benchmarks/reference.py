"""The whole system written the straightforward way: the baseline of benchmark 3.

What a first implementation would do: one run at a time (a Python loop over runs), one object
per channel and per detector (each channel's own sensor monitor, no sharing), filterpy's
``KalmanFilter`` for every pair filter, and GLR tests that keep the window's innovations and
recompute every candidate's sums at every step (O(W^2) per step, numpy over the candidates of
one run). The rest of each run (channel processors and controllers, voting node, servovalve,
plant, recorders) is the library's, at a batch of one.

:func:`straightforward` swaps these parts in for the duration of a ``with`` block (the monitor
class the channels build and the bank's ``share_monitor``) and :func:`simulate_reference` runs
the runs one by one; the decisions are compared with the batched engine's in benchmark 3.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Iterator, Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np
from filterpy.kalman import KalmanFilter as FilterpyKF

import triplex.system.channel as channel_module
import triplex.system.simulation as simulation_module
from faults import Fault
from triplex.sensors.glrt import GLRResult
from triplex.sensors.monitor import SensorMonitor
from triplex.system import SimulationResult, simulate
from triplex.system.config import SystemConfig
from triplex.system.engines import BatchedChannels


class _Kalman:
    """One filterpy filter per pair of each run, looped."""

    def __init__(self, q: float, r: float, p0: float, rows: int) -> None:
        self.filters = []
        for _ in range(rows):
            f = FilterpyKF(dim_x=1, dim_z=1)
            f.F[:], f.H[:], f.Q[:], f.R[:], f.P[:] = 1.0, 1.0, q, r, p0
            self.filters.append(f)

    def predict(self) -> None:
        for f in self.filters:
            f.predict()

    def update(self, z: np.ndarray) -> SimpleNamespace:
        y = np.empty((len(self.filters), 1))
        for i, f in enumerate(self.filters):
            f.update(z[i])
            y[i, 0] = f.y[0, 0]
        return SimpleNamespace(y=y)


class _Recompute:
    """A GLR test of one pair of one run: the window kept, every candidate recomputed."""

    def __init__(self, window: int, gv: np.ndarray | None, cinv: np.ndarray | None,
                 ident: np.ndarray | None, threshold: float, v: float) -> None:  # fmt: skip
        self.w, self.gv, self.cinv, self.ident, self.v = window, gv, cinv, ident, v
        self.threshold = threshold
        self.e: list[float] = []
        self.k = 0
        self.alarm, self.jump, self.at = False, -1, -1

    def update(self, e: float) -> tuple[float, int]:
        self.e = [*self.e[-(self.w - 1) :], e]
        n = len(self.e)
        rev = np.array(self.e[::-1])  # e(t), e(t-1), ...
        if self.gv is None:  # variance test: s(a) = sum of the a + 1 newest e^2 / V
            s = np.cumsum(rev**2 / self.v)
            cnt = np.arange(1, n + 1)
            lam = s / cnt
            stat = np.where(lam > 1.0, cnt * (lam - 1.0 - np.log(np.maximum(lam, 1.0))), 0.0)
        else:  # d(a) = sum_{i <= a} G(i)^T V^-1 e(t - a + i), for every age a
            hank = np.zeros((n, n))
            for a in range(n):
                hank[a, : a + 1] = rev[: a + 1][::-1]
            d = hank @ self.gv[:n]
            stat = np.einsum("ap,apq,aq->a", d, self.cinv[:n], d)
            stat = np.where(self.ident[:n], stat, -np.inf)
        a = int(np.argmax(stat))
        best = float(stat[a]) if np.isfinite(stat[a]) else 0.0
        theta = self.k - a if np.isfinite(stat[a]) else -1
        if not self.alarm and best >= self.threshold:
            self.alarm, self.jump, self.at = True, theta, self.k
        self.k += 1
        return best, (self.jump if self.alarm else theta)


class _Looped:
    """The batched detector interface the monitor calls, over one object per row."""

    def __init__(self, tests: list[_Recompute]) -> None:
        self.tests = tests

    def update(self, e: np.ndarray) -> GLRResult:
        out = [t.update(float(e[i, 0])) for i, t in enumerate(self.tests)]
        stat = np.array([o[0] for o in out])
        theta = np.array([o[1] for o in out], dtype=np.int64)
        alarm = np.array([t.alarm for t in self.tests])
        return GLRResult(stat, alarm, theta, np.zeros((len(out), 1)),
                         np.array([t.at for t in self.tests], dtype=np.int64))  # fmt: skip


class StraightforwardMonitor(SensorMonitor):
    """:class:`~triplex.sensors.monitor.SensorMonitor` with filterpy filters and recomputing
    GLR tests, one object per pair of each run (the isolation logic is the library's)."""

    def _allocate(self, b: int) -> None:
        super()._allocate(b)
        c, rows = self.config, 3 * b
        # the test's constants (signature over V, the pseudo-inverse of C(a)) as the library
        # computes them: where C(a) is ill-conditioned (young ages) a pseudo-inverse of its own
        # would decide differently near the threshold; the sums are the reference's own
        gv = self._signature[:, 0, :] / self.innovation_var  # (W, p)
        cinv = self._probe._cinv  # (W, p, p)
        ident = self._probe.rank > 0
        self._kf = _Kalman(c.bias_process_noise, c.pair_noise_var, float(self._p0[0, 0]), rows)  # type: ignore[assignment]
        v = self.innovation_var
        self._glr = _Looped([_Recompute(c.window, gv, cinv, ident, self.threshold, v)  # type: ignore[assignment]
                             for _ in range(rows)])  # fmt: skip
        self._var = _Looped([_Recompute(c.window, None, None, None, self.variance_threshold, v)  # type: ignore[assignment]
                             for _ in range(rows)])  # fmt: skip


@contextlib.contextmanager
def straightforward() -> Iterator[None]:
    """Within the block, channels build a :class:`StraightforwardMonitor` each (no sharing)."""
    saved = channel_module.SensorMonitor, simulation_module.BatchedChannels
    channel_module.SensorMonitor = StraightforwardMonitor  # type: ignore[misc]
    simulation_module.BatchedChannels = functools.partial(  # type: ignore[misc]
        BatchedChannels, share_monitor=False
    )
    try:
        yield
    finally:
        channel_module.SensorMonitor, simulation_module.BatchedChannels = saved  # type: ignore[misc]


def _run_faults(faults: Sequence[Fault], i: int) -> list[Fault]:
    """The faults of run ``i`` alone (per-run arrays sliced)."""
    out = []
    for f in faults:
        pick = lambda a: a if np.ndim(a) == 0 else np.asarray(a).reshape(-1)[i]  # noqa: E731
        out.append(Fault(f.plane, f.channel, f.kind, at=pick(f.at),
                         until=None if f.until is None else pick(f.until),
                         **{k: pick(v) for k, v in f.params.items()}))  # fmt: skip
    return out


def simulate_reference(system: SystemConfig, faults: Sequence[Fault], duration: float,
                       seeds: Sequence[int], **kw: Any) -> list[SimulationResult]:  # fmt: skip
    """The runs of ``seeds`` one by one, the straightforward way."""
    with straightforward():
        return [simulate(system, _run_faults(faults, i), duration=duration, seeds=[s], **kw)
                for i, s in enumerate(seeds)]  # fmt: skip
