"""The channel's own compiled steps and the recorder's (issue 20) against the numpy expressions
they replaced, on random states whose values sit at every boundary the logic compares against
(a hold ending exactly now, ``identify_after`` exactly reached, the release frame exactly, the
fail-passive count one short of its limit and at it)."""

from __future__ import annotations

import numpy as np
import pytest

from triplex.system import _channel_kernels as ck
from triplex.system._recorder_kernels import record_frame

N = 3
DT = 5e-4


def _state(rng: np.random.Generator, rows: int, k: int) -> dict[str, np.ndarray]:
    tk = k * DT
    return {
        # hold_until: exactly now, an ulp either side, long past, far ahead
        "hold_until": rng.choice(
            [tk, np.nextafter(tk, 0.0), np.nextafter(tk, 1.0), 0.0, tk + 0.2], rows
        ),
        "await_steady": rng.random(rows) < 0.5,
        "steady_run": rng.integers(0, 3, rows),
        "last_event": k - rng.choice([0, 1, 799, 800, 801, 2**40], rows),
        "event": rng.random(rows) < 0.3,
        "failsafe": rng.random(rows) < 0.2,
        "k0": k - rng.choice([0, 599, 600, 601, k], rows),
        "invalid_for": rng.choice([0, 198, 199, 200, 500], rows),
    }


@pytest.mark.parametrize("seed", range(20))
def test_flag_events_is_the_numpy_expression(seed: int) -> None:
    rng = np.random.default_rng(seed)
    b, k, hold = 7, int(rng.choice([0, 1, 1200])), 0.25
    st = _state(rng, b * N, k)
    servo = rng.random(b) < 0.3
    event = st["event"] | np.repeat(servo, N)
    want = {n: st[n].copy() for n in ("hold_until", "await_steady", "steady_run", "last_event")}
    if k > 0:
        want["hold_until"] = np.where(event, (k - 1) * DT + hold, want["hold_until"])
        want["await_steady"] |= event
        want["steady_run"][event] = 0
        want["last_event"] = np.where(event, k - 1, want["last_event"])
    got = {n: st[n].copy() for n in want}
    ck.flag_events(0, b * N, N, k, DT, hold, st["event"], servo, got["hold_until"],
                   got["await_steady"], got["steady_run"], got["last_event"])  # fmt: skip
    for n in want:
        assert np.array_equal(got[n], want[n]), n


@pytest.mark.parametrize("seed", range(20))
def test_adapt_rows_and_after_identification_are_the_numpy_expressions(seed: int) -> None:
    rng = np.random.default_rng(seed)
    b, k, after, release = 6, 1400, 0.3, 800
    rows = b * N
    st = _state(rng, rows, k)
    tk = k * DT
    adapt = (tk >= st["hold_until"]) & ~st["failsafe"]
    adapt &= (k - st["k0"]) * DT >= after
    await_want = st["await_steady"] & (k - st["last_event"] < release)
    only_want = await_want.copy()
    adapt &= ~only_want | (st["steady_run"] >= 1)
    got_await = st["await_steady"].copy()
    got_adapt, got_only = np.empty(rows, np.bool_), np.empty(rows, np.bool_)
    ck.adapt_rows(0, rows, k, DT, after, release, 1, st["hold_until"], st["failsafe"], st["k0"],
                  st["last_event"], got_await, st["steady_run"], got_adapt, got_only)  # fmt: skip
    assert np.array_equal(got_adapt, adapt)
    assert np.array_equal(got_only, only_want)
    assert np.array_equal(got_await, await_want)
    # after an update: rep 3 (one identifier row per run) and rep 1; misfits at the limit,
    # an ulp above it, NaN
    for rep in (1, N):
        misfit = rng.choice([0.01, 0.05, np.nextafter(0.05, 1.0), np.nan], rows // rep)
        steady = np.repeat(misfit <= 0.05, rep)
        run_want = np.where(steady & only_want, st["steady_run"] + 1, 0)
        wait_want = await_want & ~(adapt & steady)
        run_got, wait_got = st["steady_run"].copy(), await_want.copy()
        ck.after_identification(0, rows, rep, misfit, 0.05, got_only, got_adapt, run_got,
                                wait_got)  # fmt: skip
        assert np.array_equal(run_got, run_want)
        assert np.array_equal(wait_got, wait_want)


@pytest.mark.parametrize("seed", range(20))
def test_after_monitor_is_the_numpy_expression(seed: int) -> None:
    rng = np.random.default_rng(seed)
    b, failed, steps = 8, 4, 200
    for rep in (1, N):
        m = b * N // rep
        pa, iso = rng.random((m, 3)) < 0.4, rng.random((m, 3)) < 0.3
        status, valid = rng.integers(0, 5, m), rng.random(m) < 0.6
        st = _state(rng, b * N, 1000)
        pa_r, iso_r = np.repeat(pa, rep, axis=0), np.repeat(iso, rep, axis=0)
        in_use = ~(iso_r | np.roll(iso_r, -1, axis=1))
        alarm_want = (pa_r & in_use).any(axis=1)
        inv_want = np.where(np.repeat(valid, rep), 0, st["invalid_for"] + 1)
        fs_want = st["failsafe"] | (np.repeat(status, rep) == failed) | (inv_want >= steps)
        alarm, inv, fs = np.empty(b * N, np.bool_), st["invalid_for"].copy(), st["failsafe"].copy()
        ck.after_monitor(0, b * N, rep, failed, steps, pa, iso, status, valid, alarm, inv, fs)
        assert np.array_equal(alarm, alarm_want)
        assert np.array_equal(inv, inv_want)
        assert np.array_equal(fs, fs_want)


def _record(lo: int, hi: int, k: int, tk: float, up: np.ndarray, proven: np.ndarray,
            f_t: np.ndarray, fault_at: np.ndarray, peak: np.ndarray,
            proofs: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:  # fmt: skip
    b = up.shape[0]
    b3, i3, i1, f1 = (np.zeros((b, 3), np.bool_), np.zeros((b, 3), np.int64),
                      np.zeros(b, np.int64), np.zeros(b))  # fmt: skip
    b33 = np.zeros((b, 3, 3), np.bool_)
    record_frame(
        lo, hi, k, tk, up, b33, b33, i3, b3, b3, i1, b3, np.ones((b, 3), np.bool_), i1, b3, b3,
        f_t, f1, np.full(b, np.inf), np.full((3, b, 3), -1, np.int64),
        np.zeros((3, b, 3), np.bool_), np.zeros((3, b, 3), np.int64), np.full((3, b, 3), np.inf),
        np.full((3, b, 3), -1, np.int64), np.full((3, b), -1, np.int64),
        np.zeros((3, b), np.int64), i1.copy(), i3.copy(), i3.copy(), np.full(b, -1, np.int64),
        np.full((b, 3), -1, np.int64), np.full(b, -1, np.int64), np.full((b, 3), -1, np.int64),
        i3.copy(), np.full(b, -np.inf), f1.copy(), fault_at, peak, proven, *proofs,
    )  # fmt: skip


def test_the_recorders_fault_peaks_and_proofs_are_the_numpy_expressions() -> None:
    """Frames before, at, inside and exactly 0.3 s after each onset (and an onset at inf);
    proofs by every pattern of channels up, in two row ranges (a chunk and the rest)."""
    rng = np.random.default_rng(3)
    b = 64
    at = rng.choice([0.1, 0.25, np.inf], (2, b))
    peak_want, peak_got = np.full((2, b), -np.inf), np.full((2, b), -np.inf)
    pa, pb, ps = np.full((b, 3), -1, np.int64), np.zeros((b, 3), np.int64), np.zeros(b, np.int64)
    wa, wb, ws = pa.copy(), pb.copy(), ps.copy()
    for k, tk in enumerate([0.0, 0.1, 0.2, 0.25, 0.4, 0.1 + 0.3, 0.55, 0.25 + 0.3, 0.6]):
        up = rng.random((b, 3)) < 0.7
        proven = rng.random((b, 3, 3)) < 0.15
        f_t = rng.normal(0.0, 100.0, b)
        for i in range(2):  # the loop the recorder ran
            inside = (tk >= at[i]) & (tk < at[i] + 0.3)
            peak_want[i] = np.where(inside, np.maximum(peak_want[i], np.abs(f_t)), peak_want[i])
        if proven.any():  # the recorder's _record_proofs
            p = proven & up[:, :, None]
            n = p.sum(axis=1)
            first = (n > 0) & (wa < 0)
            wa, wb = np.where(first, k, wa), np.where(first, n, wb)
            ws += ((n > 0) & (n < up.sum(axis=1)[:, None])).any(axis=1)
        for lo, hi in ((0, 16), (16, b)):
            _record(lo, hi, k, tk, up, proven, f_t, at, peak_got, (pa, pb, ps))
    assert np.array_equal(peak_got, peak_want)
    assert np.isfinite(peak_got).sum() == np.isfinite(peak_want).sum() > 0
    assert np.array_equal(pa, wa) and np.array_equal(pb, wb) and np.array_equal(ps, ws)
    assert (wa >= 0).any() and ws.sum() > 0
