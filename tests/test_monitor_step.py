"""Plane 1's compiled step (:mod:`triplex.sensors._plane1_kernels`): called as a frame kernel
would call it (chunks of runs, the monitor's own arrays), it gives the monitor's results
bit for bit; the warm-up at construction compiles what :meth:`SensorMonitor.update` calls;
the analytical GLRs' magnitude limit still refuses an innovation."""

from __future__ import annotations

import numpy as np
import pytest

from triplex.errors import NonFiniteError
from triplex.sensors import _plane1_kernels as pk
from triplex.sensors.analytical import AnalyticalModel
from triplex.sensors.monitor import SensorMonitor, SensorMonitorConfig

MODEL = AnalyticalModel(2.0e5, 300.0, 300.0, 2e-3, 2e-4, 5e-4)
LSB = 10e-3 / 4096


def _stream(b: int, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quantised readings of a vibration, a bias on sensor 1 of run 0 and a zero on sensor 3
    of the last run from sample 40; a force and a command."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * 5e-4
    delta = 1.8e-3 * np.sin(135.72 * t[None, :] + rng.uniform(0.0, 6.0, (b, 1)))
    y = delta[:, :, None] + 5e-6 * rng.standard_normal((b, steps, 3))
    y[0, 40:, 0] += 40e-6
    y[-1, 40:, 2] = 0.0
    y = np.round(y / LSB) * LSB
    f = 2.0e5 * delta + rng.standard_normal((b, steps))
    return y, f, 0.3 * rng.standard_normal((b, steps))


CONFIG = SensorMonitorConfig(analytical_after=10, analytical_min_age=3)


def _by_hand(mon: SensorMonitor, y: np.ndarray, f: np.ndarray, c: np.ndarray,
             chunks: list[tuple[int, int]]) -> dict[str, np.ndarray]:  # fmt: skip
    """One update of ``mon`` through monitor_step on each chunk of runs, with the arrays the
    module docstring lists (the residual from the analytical sensor, as the wrapper does)."""
    b = y.shape[0]
    assert mon._check is not None
    y_c, residual, inh = mon._check._residual(y, f, c, None)
    outputs = (np.empty((b, 3)), np.empty(b), np.empty(b, np.bool_), np.empty((b, 3), np.bool_),
               np.empty((b, 3)), np.empty((b, 3), np.bool_), np.empty(b, np.int64),
               np.empty(b, np.bool_), np.empty(b, np.bool_), np.empty((b, 3), np.bool_),
               np.empty((b, 3)))  # fmt: skip
    pair, mean, var, tables, params = mon._step_state
    state, m_mean, m_var, m_tables, m_params = mon._check._state()
    for lo, hi in chunks:
        worst = pk.monitor_step(
            lo, hi, mon._k, (y_c, residual, inh, np.zeros((b, 3), np.bool_)), pair, mean, var,
            tables, params, state, m_mean, m_var, m_tables, (True, *m_params),
            mon._decide_params, mon._decide_state, outputs,
        )  # fmt: skip
        assert worst >= 0.0
    mon._k += 1
    mon._glr._k += 1
    mon._var._k += 1
    mon._check._advance(0.0)
    names = ("values", "selected", "valid", "pair_alarm", "pair_statistic", "inlane_failed",
             "status", "can_isolate", "can_detect", "model_alarm", "model_statistic")  # fmt: skip
    return dict(zip(names, outputs, strict=True)) | {
        "isolated": mon._isolated.copy(), "isolated_at": mon._isolated_at.copy(),
        "fault_onset": mon._onset.copy(), "isolated_by_model": mon._by_model.copy(),
    }  # fmt: skip


def test_the_step_on_chunks_of_runs_is_the_monitors_update_bit_for_bit() -> None:
    """Five runs, 120 samples: the step called on the chunks (0, 2), (2, 5) of the monitor's
    own state arrays, as a frame kernel would, gives every field of ``update`` bit for bit,
    and the fault of run 0 (sensor 1) and of run 4 (sensor 3) are isolated."""
    b, steps = 5, 120
    y, f, c = _stream(b, steps, 3)
    ref, hand = SensorMonitor(CONFIG, MODEL), SensorMonitor(CONFIG, MODEL)
    hand._allocate(b)  # as update does at its first call
    for k in range(steps):
        r = ref.update(y[:, k], f[:, k], c[:, k])
        h = _by_hand(hand, np.ascontiguousarray(y[:, k]), f[:, k], c[:, k], [(0, 2), (2, 5)])
        for name, v in h.items():
            u = np.asarray(getattr(r, name))
            assert u.dtype == v.dtype and u.tobytes() == v.tobytes(), (k, name)
    assert r.isolated[0].tolist() == [True, False, False]
    assert r.isolated[4].tolist() == [False, False, True]


def _spoil(arrays: tuple[np.ndarray, ...]) -> None:
    """Junk in the step's scratch: NaN, -7, True."""
    for a in arrays:
        a[...] = np.nan if a.dtype.kind == "f" else (True if a.dtype.kind == "b" else -7)


def test_the_steps_scratch_carries_nothing_from_a_call_to_the_next() -> None:
    """The scratch the monitor preallocates for the step (after the 14 state arrays of
    ``_decide_state``) spoiled before every chunk's call: every field still bit for bit as
    ``update`` (each call writes what it reads), and the scratch is what the step used (the
    spoiled values are gone from the rows it wrote)."""
    b, steps = 3, 80
    y, f, c = _stream(b, steps, 5)
    ref, hand = SensorMonitor(CONFIG, MODEL), SensorMonitor(CONFIG, MODEL)
    hand._allocate(b)
    scratch = hand._decide_state[14:]
    assert len(scratch) == 28
    for k in range(steps):
        r = ref.update(y[:, k], f[:, k], c[:, k])
        _spoil(scratch)
        h = _by_hand(hand, np.ascontiguousarray(y[:, k]), f[:, k], c[:, k], [(0, 1), (1, 3)])
        for name, v in h.items():
            u = np.asarray(getattr(r, name))
            assert u.dtype == v.dtype and u.tobytes() == v.tobytes(), (k, name)
    assert not np.isnan(scratch[0]).any()  # the pairs' innovations, every row written


def test_a_run_alone_equals_its_row_of_a_parallel_batch() -> None:
    """A batch above PARALLEL_RUNS (the parallel driver, chunks of RUN_CHUNK runs): the
    first and the last run alone give their rows bit for bit."""
    b, steps = pk.PARALLEL_RUNS + 7, 60
    y, f, c = _stream(b, steps, 4)
    big = SensorMonitor(CONFIG, MODEL)
    alone = {i: SensorMonitor(CONFIG, MODEL) for i in (0, b - 1)}
    for k in range(steps):
        r = big.update(y[:, k], f[:, k], c[:, k])
        for i, mon in alone.items():
            s = mon.update(y[i : i + 1, k], f[i : i + 1, k], c[i : i + 1, k])
            for name in r._fields:
                u, v = np.asarray(getattr(r, name))[i : i + 1], np.asarray(getattr(s, name))
                assert u.tobytes() == v.tobytes(), (k, i, name)


def test_building_a_monitor_compiles_what_update_calls() -> None:
    """After the first monitor is built, updates of every kind (one run and a parallel batch,
    with and without a model, the variance test off, offset filters on) add no compiled
    specialisation of the step or its drivers."""
    SensorMonitor()

    def counts() -> dict[str, int]:
        return {n: len(getattr(pk, n).signatures) for n in ("monitor_step", "_monitor_par")}

    before = counts()
    assert before["monitor_step"] >= 1 and before["_monitor_par"] >= 1
    for cfg in (CONFIG, SensorMonitorConfig(variance_test=False, analytical_offset_noise=1e-14)):
        for b in (1, pk.PARALLEL_RUNS + 1):
            y, f, c = _stream(b, 3, 5)
            with_model, without = SensorMonitor(cfg, MODEL), SensorMonitor(cfg)
            for k in range(3):
                with_model.update(y[:, k], f[:, k], c[:, k], np.zeros(b, bool))
                without.update(y[:, k], proven=np.zeros((b, 3), bool))
    assert counts() == before


def test_the_analytical_glrs_still_refuse_an_innovation_beyond_their_limit() -> None:
    """A force of 1e100 N through a mount of 1 N/m: the residual, judged from the first
    sample (``analytical_after`` 0), exceeds the mean GLR's magnitude limit; the update is a
    NonFiniteError naming ``e``, as the detector's own check made it."""
    mon = SensorMonitor(SensorMonitorConfig(analytical_after=0), AnalyticalModel(
        1.0, 1.0, 300.0, 2e-3, 2e-4, 5e-4))  # fmt: skip
    with pytest.raises(NonFiniteError, match="e: expected values of magnitude <= "):
        for _ in range(3):
            mon.update(np.zeros((1, 3)), np.array([1e100]), np.zeros(1))
