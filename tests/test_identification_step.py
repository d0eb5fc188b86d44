"""The compiled identification step (:mod:`triplex.loop._identification_kernels`) against the
numpy expressions it replaced (kept here verbatim as the reference) on random streams, with
holds, steady-window gates, saturation, leakage, partial resets; a row alone equal to its row in
a batch, bit for bit.

Against numpy the floats are compared to a relative 1e-9 of each field's scale, not bit for
bit: numpy's complex loops, ``einsum`` and BLAS products fuse and order their sums by the CPU's
SIMD width (on this project's x86-64-v3 machine the kernel reproduces them exactly, which the
shipped scenarios' bits show: ``tools/bits.py``), so a bitwise comparison would fail on another
CPU; the kernel itself (explicit ``fma``, fixed order) gives the same bits on every CPU. Flags,
counts and the gates they drive are compared exactly.
"""

from __future__ import annotations

import math
import pickle
from typing import Any

import numba
import numpy as np
import pytest

from triplex._kernels import cabs, cdiv, cmul
from triplex.errors import ConfigError
from triplex.loop._identification_kernels import identification_step, update_due
from triplex.loop.identification import (
    TABLE_BLOCK,
    GinvTable,
    HarmonicDemodulator,
    IdentificationConfig,
    IdentificationResult,
    OnlineIdentifier,
    PhasorEstimate,
    _basis,
    ginv_table,
)

W = (135.72, 271.44)


class RefDemod(HarmonicDemodulator):
    """The demodulator as it was before the compiled step (numpy, window-major buffer)."""

    def reset(self, batch: Any = None, channels: int = 1, *, mask: Any = None) -> None:
        if mask is not None:
            m = np.asarray(mask, dtype=np.bool_)
            self._buf[:, m] = 0.0
            self._sums[m] = 0.0
            self._sq[m] = 0.0
            self._start[m] = self._k
            return
        self._buf = np.zeros((self.window, batch, channels))
        self._sums = np.zeros((batch, channels, self._p))
        self._sq = np.zeros((batch, channels))
        self._gram = np.zeros((self._p, self._p))
        self._start = np.zeros(batch, dtype=np.int64)
        self._k = 0

    @property
    def shape(self) -> tuple[int, int]:
        return (self._buf.shape[1], self._buf.shape[2])

    def update(self, x: Any) -> PhasorEstimate:
        a = np.asarray(x, dtype=np.float64)
        if a.shape != self.shape:
            self.reset(a.shape[0], a.shape[1])
        n = self.window
        k = self._k
        slot = k % n
        if k >= n:
            idx = np.array([k, k - n], dtype=np.int64)
            bb = _basis(idx, self.dt, self._w, self.fit_offset)
            old = self._buf[slot]
            self._sums += a[:, :, None] * bb[0] - old[:, :, None] * bb[1]
            self._sq += a * a - old * old
            self._gram += np.outer(bb[0], bb[0]) - np.outer(bb[1], bb[1])
        else:
            bb = _basis(np.array([k], dtype=np.int64), self.dt, self._w, self.fit_offset)
            self._sums += a[:, :, None] * bb[0]
            self._sq += a * a
            self._gram += np.outer(bb[0], bb[0])
        self._buf[slot] = a
        self._k = k + 1
        if slot == n - 1:
            bw = _basis(np.arange(self._k - n, self._k, dtype=np.int64), self.dt, self._w, True)
            if not self.fit_offset:
                bw = bw[:, 1:]
            self._sums = np.einsum("jbc,jp->bcp", self._buf, bw)
            self._sq = np.einsum("jbc,jbc->bc", self._buf, self._buf)
            self._gram = bw.T @ bw
        return self.estimate()

    def estimate(self) -> PhasorEstimate:
        b, c = self.shape
        nh = len(self.omegas)
        if self._k < self.window:
            nan = np.full((b, c), np.nan)
            return PhasorEstimate(np.full((b, c, nh), np.nan + 0j), nan, False, nan.copy())
        coef = self._sums @ np.linalg.inv(self._gram)
        off = 1 if self.fit_offset else 0
        ab = coef[:, :, off:].reshape(b, c, nh, 2)
        ph = np.asarray(ab[..., 0] - 1j * ab[..., 1], dtype=np.complex128)
        offsets = coef[:, :, 0].copy() if self.fit_offset else np.zeros((b, c))
        left = self._sq - np.einsum("bcp,bcp->bc", coef, self._sums)
        misfit = np.sqrt(np.maximum(left, 0.0) / self.window)
        fresh = self._k - self._start < self.window
        if fresh.any():
            ph[fresh] = np.nan
            offsets[fresh] = np.nan
            misfit[fresh] = np.nan
        return PhasorEstimate(phasors=ph, offsets=offsets, ready=True, misfit=misfit)


class RefIdent(OnlineIdentifier):
    """The identifier's update as it was before the compiled step (numpy)."""

    def __init__(self, config: IdentificationConfig) -> None:
        super().__init__(config)
        self._demod = RefDemod(config.dt, config.omegas, config.window_samples)

    def update(self, ft: Any, delta: Any, adapt: Any = None, steady_only: Any = None) -> Any:
        f, d = np.asarray(ft, dtype=np.float64), np.asarray(delta, dtype=np.float64)
        if self._batch == 0:
            self.reset(f.shape[0])
        mask = None if adapt is None else np.asarray(adapt, dtype=np.bool_)
        only = None if steady_only is None else np.asarray(steady_only, dtype=np.bool_)
        return self._update_numpy(f, d, mask, only)


def _random_config(rng: np.random.Generator, n: int) -> IdentificationConfig:
    h = tuple(complex(v) for v in rng.uniform(0.3, 1.5, n) * np.exp(-1j * rng.uniform(0, 2, n)))
    return IdentificationConfig(
        secondary_path=h,
        omegas=W[:n] if n <= 2 else (*W, 3 * W[0]),
        mu=float(rng.uniform(0.2, 1.5)),
        window=int(rng.choice([93, 100])) if n <= 2 else 93,
        update_every=int(rng.choice([93, 120, 200])),
        leakage=float(rng.choice([0.0, 0.01])),
        k_limit=float(rng.choice([math.inf, 2.0e5])),
        c_limit=float(rng.choice([math.inf, 300.0])),
        min_excitation=float(rng.choice([0.0, 1e-4])),
        max_misfit=float(rng.choice([math.inf, 0.05, 0.5])),
        min_signal=float(rng.choice([0.0, 2.0])),
    )


def _close(x: Any, y: Any, name: str) -> None:
    """Exact for flags and integers; floats (complex as pairs) within 1e-9 of the field's
    largest finite magnitude, NaN where NaN."""
    x, y = np.asarray(x), np.asarray(y)
    assert x.shape == y.shape, name
    if x.dtype.kind not in "fc":
        np.testing.assert_array_equal(x, y, err_msg=name)
        return
    xv = x.view(np.float64) if x.dtype.kind == "c" else x
    yv = y.view(np.float64) if y.dtype.kind == "c" else y
    np.testing.assert_array_equal(np.isnan(xv), np.isnan(yv), err_msg=name)
    fin = np.isfinite(yv)
    scale = float(np.max(np.abs(yv[fin]), initial=0.0))
    np.testing.assert_allclose(xv, yv, rtol=1e-9, atol=1e-9 * scale, equal_nan=True,
                               err_msg=name)  # fmt: skip


def _same(a: IdentificationResult, b: IdentificationResult) -> None:
    for name in IdentificationResult.__slots__:
        _close(getattr(a, name), getattr(b, name), name)


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_update_is_the_numpy_one(seed: int) -> None:
    """A static harmonic plant per run with noise, an offset and a step in its optimum; random
    holds and partial resets: 900 samples, every field of every result the numpy one's (flags
    exactly, floats to 1e-9: see the module docstring)."""
    rng = np.random.default_rng(seed)
    n = 1 + seed % 3
    cfg = _random_config(rng, n)
    b = 7
    new, ref = OnlineIdentifier(cfg), RefIdent(cfg)
    k0 = rng.uniform(-1.5e5, -0.5e5, (b, n))
    for ident in (new, ref):
        ident.reset(b, k_op=k0, c_op=np.full(n, -50.0))
    w = np.asarray(cfg.omegas)
    a = rng.uniform(1e5, 3e5, (b, n)) * np.exp(1j * rng.uniform(0, 6, (b, n)))
    dmag = rng.choice([1e-3, 1e-4, 1e-5], (b, n))
    h = np.asarray(cfg.secondary_path)
    g = new.gains
    for k in range(900):
        t = k * cfg.dt
        if k == 500:
            a = a * 1.3
        rot = np.exp(1j * w * t)
        delta = np.real(dmag * rot).sum(axis=1) + 1e-6 * rng.standard_normal(b) + 2e-5
        ft = np.real((a + h * g * rng.uniform(0.9, 1.1)) * dmag * rot).sum(axis=1)
        ft = ft + rng.standard_normal(b) * rng.choice([0.0, 1.0, 30.0])
        adapt = rng.random(b) > 0.2 if seed % 2 else None
        only = rng.random(b) > 0.5 if seed % 3 == 1 else None
        r1 = new.update(ft, delta, adapt, only)
        r2 = ref.update(ft, delta, adapt, only)
        _same(r1, r2)
        g = r1.gains
        if k in (250, 640):
            m = rng.random(b) > 0.5
            new.reset(mask=m)
            ref.reset(mask=m)


def test_a_row_alone_equals_its_row_in_a_batch() -> None:
    """Row 3 of a batch of 9 and the same run alone: the same bits at every sample."""
    rng = np.random.default_rng(11)
    cfg = _random_config(rng, 2)
    batch, alone = OnlineIdentifier(cfg), OnlineIdentifier(cfg)
    batch.reset(9, k_op=np.full(2, -1e5))
    alone.reset(1, k_op=np.full(2, -1e5))
    for k in range(400):
        ft = rng.standard_normal(9) * 1e2 + np.cos(135.72 * k * 5e-4) * 300.0
        de = rng.standard_normal(9) * 1e-5 + np.sin(135.72 * k * 5e-4) * 1e-3
        rb = batch.update(ft, de)
        ra = alone.update(ft[3:4], de[3:4])
        np.testing.assert_array_equal(rb.gains[3:4].view(np.int64), ra.gains.view(np.int64))
        np.testing.assert_array_equal(
            rb.misfit_ratio[3:4].view(np.int64), ra.misfit_ratio.view(np.int64)
        )


def test_the_demodulator_alone_is_the_numpy_one() -> None:
    """Three channels, with and without the offset, a partial reset: phasors, offsets and
    misfit the numpy ones' over 500 samples (to 1e-9 of their scale)."""
    rng = np.random.default_rng(5)
    for offset in (True, False):
        new = HarmonicDemodulator(5e-4, W, 93, fit_offset=offset)
        ref = RefDemod(5e-4, W, 93, fit_offset=offset)
        for k in range(500):
            x = rng.standard_normal((4, 3)) * 10.0 ** rng.integers(-4, 3, (4, 3))
            e1, e2 = new.update(x), ref.update(x)
            assert e1.ready == e2.ready
            for f in ("phasors", "offsets", "misfit"):
                _close(getattr(e1, f), getattr(e2, f), f)
            if k == 300:
                m = np.array([True, False, True, False])
                new.reset(mask=m)
                ref.reset(mask=m)


def test_complex_arithmetic_is_numpys() -> None:
    """The kernels' complex multiply, divide and ``abs`` against numpy's on random numbers of
    any magnitude (results within 4 ulp where numpy's are normal numbers: numpy's loops fuse by
    CPU, see the module docstring) and on zeros, infinities and NaN (the same class of
    result)."""
    rng = np.random.default_rng(3)
    m = 4000
    x = rng.standard_normal((4, m)) * 10.0 ** rng.integers(-100, 100, (4, m))
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 1.0, -3.0])
    x[:, :64] = rng.choice(special, (4, 64))
    a, b = x[0] + 1j * x[1], x[2] + 1j * x[3]
    with np.errstate(all="ignore"):
        prod, quot, mag = a * b, a / b, np.abs(a)
    tiny = np.finfo(np.float64).tiny

    def near(got: float, want: float) -> bool:
        if math.isnan(want) or math.isinf(want) or abs(want) < 1e-290:
            return (math.isnan(got) == math.isnan(want)) and (math.isinf(got) == math.isinf(want))
        return abs(got - want) <= 4 * np.spacing(abs(want)) + tiny

    for i in range(m):
        pr, pi = cmul(a[i].real, a[i].imag, b[i].real, b[i].imag)
        qr, qi = cdiv(a[i].real, a[i].imag, b[i].real, b[i].imag)
        for got, want in ((pr, prod[i].real), (pi, prod[i].imag), (qr, quot[i].real),
                          (qi, quot[i].imag), (cabs(a[i].real, a[i].imag), mag[i])):  # fmt: skip
            if i >= 64 or not (np.isnan(want) or np.isinf(want)):
                assert near(got, float(want)), (i, got, want)
            else:  # the special values: numpy's class of result (inf, NaN)
                assert math.isnan(got) == math.isnan(want) or math.isinf(got), (i, got, want)


# --------------------------------------------------------------------------------------------
# The table of inverse Gram matrices and the step's argument tuples (a frame kernel's view)
# --------------------------------------------------------------------------------------------


def _gram_inverses(dt: float, w: Any, n: int, offset: bool, samples: int) -> Any:
    """The inverse Gram matrix after each sample as the demodulator computed it per sample
    before the table (verbatim: ``HarmonicDemodulator._advance``), zeros before the window is
    full."""
    p = 2 * len(w) + (1 if offset else 0)
    gram = np.zeros((p, p))
    out = np.zeros((samples, p, p))
    for k in range(samples):
        slot = k % n
        if k >= n:
            bb = _basis(np.array([k, k - n], dtype=np.int64), dt, w, offset)
            gram += np.outer(bb[0], bb[0]) - np.outer(bb[1], bb[1])
        else:
            bb = _basis(np.array([k], dtype=np.int64), dt, w, offset)
            gram += np.outer(bb[0], bb[0])
        if slot == n - 1:
            bw = _basis(np.arange(k + 1 - n, k + 1, dtype=np.int64), dt, w, True)
            if not offset:
                bw = bw[:, 1:]
            gram = bw.T @ bw
        if k + 1 >= n:
            out[k] = np.asarray(np.linalg.inv(gram), dtype=np.float64)
    return out


@pytest.mark.parametrize(
    ("omegas", "window", "offset"),
    [(W, 93, True), (W[:1], 100, False), ((*W, 3 * W[0]), 93, True), (W, 1500, True)],
)
def test_the_inverse_gram_table_is_the_per_sample_inverse_bit_for_bit(
    omegas: tuple[float, ...], window: int, offset: bool
) -> None:
    """The table grown in uneven steps (within a window, across a re-sum, doubling; a window
    longer than the first block) against the per-sample numpy computation it replaced: every
    bit of every matrix (numpy against numpy: the same functions on the same numbers)."""
    table = GinvTable(5e-4, omegas, window, offset)
    assert table.inv.shape[0] == 0
    for upto in (1, 50, TABLE_BLOCK, TABLE_BLOCK + 1, 3 * TABLE_BLOCK):
        inv = table.cover(upto)
        assert inv.shape[0] >= upto and inv.shape[0] // TABLE_BLOCK in (1, 2, 4)
    assert inv.shape[0] == 4 * TABLE_BLOCK  # doubled from 2 blocks for 3
    ref = _gram_inverses(5e-4, np.asarray(omegas), window, offset, 3 * TABLE_BLOCK + 7)
    np.testing.assert_array_equal(inv[: ref.shape[0]].view(np.int64), ref.view(np.int64))
    assert not inv[window - 2].any() and inv[window - 1].any()  # zeros until the window is full


def test_the_table_is_shared_and_pickles_as_its_settings() -> None:
    """Two demodulators of the same settings share one table; a pickled one gets the process's
    shared table again (not a copy of its matrices); other settings, another table."""
    a = HarmonicDemodulator(5e-4, W, 93)
    b = HarmonicDemodulator(5e-4, W, 93)
    c = HarmonicDemodulator(5e-4, W, 94)
    assert a._table is b._table and a._table is not c._table
    assert a._table is ginv_table(5e-4, W, 93, True)
    assert pickle.loads(pickle.dumps(a))._table is a._table
    assert a._table.inv.shape[0] >= TABLE_BLOCK  # computed at construction


@pytest.mark.parametrize(("window", "every"), [(93, 93), (93, 40), (93, 200), (100, 1), (5, 7)])
def test_update_due_is_the_sample_counter_it_replaced(window: int, every: int) -> None:
    """``update_due(k)`` against the counter the identifier kept: incremented at each sample,
    an update when the window is full and it reached ``update_every``, then back to 0."""
    since = 0
    for k in range(1000):
        since += 1
        want = k + 1 >= window and since >= every
        if want:
            since = 0
        assert update_due(k, window, every) == want, k


def _bits(x: Any) -> Any:
    """An array's bits (floats and complex as integers: -0.0 is not 0.0, NaN is NaN)."""
    x = np.asarray(x)
    return x.view(np.int64) if x.dtype.kind in "fc" else x


@numba.njit
def _frames(
    frames: int, chunks: Any, k: int, state: Any, params: Any, tables: Any, ft: Any,
    delta: Any, adapt: Any, only: Any, outputs: Any,
) -> None:  # fmt: skip
    """A frame kernel's use of the step: every frame, the rows chunk by chunk."""
    for f in range(frames):
        for c in range(chunks.shape[0] - 1):
            inputs = (ft[f], delta[f], adapt[f], only[f])
            identification_step(chunks[c], chunks[c + 1], k + f, state, params, tables, inputs,
                                outputs)  # fmt: skip


def test_a_frame_kernel_calling_the_step_equals_update() -> None:
    """``_step_args`` then the step called from a compiled loop over 700 frames and two row
    chunks, then ``_step_done``: every state array and the last frame's outputs the bits of 700
    calls of :meth:`OnlineIdentifier.update` (holds, steady-window gates, a partial reset in
    between: the tuples are asked for again after it)."""
    rng = np.random.default_rng(8)
    cfg = _random_config(rng, 2)
    b = 7
    ref, new = OnlineIdentifier(cfg), OnlineIdentifier(cfg)
    for ident in (ref, new):
        ident.reset(b, k_op=np.full(2, -1e5), c_op=np.full(2, -40.0))
    frames = 350
    n = cfg.n_harmonics
    for part in range(2):
        t = (np.arange(frames) + part * frames)[:, None] * cfg.dt
        ft = np.cos(135.72 * t) * 300.0 + rng.standard_normal((frames, b)) * 30.0
        de = np.sin(135.72 * t) * 1e-3 + np.cos(271.44 * t) * 4e-4 + 2e-5
        de = de + rng.standard_normal((frames, b)) * 1e-6
        adapt = rng.random((frames, b)) > 0.1
        only = rng.random((frames, b)) > 0.5
        for f in range(frames):
            last = ref.update(ft[f], de[f], adapt[f], only[f])
        k, state, params, tables = new._step_args(frames)
        assert k == part * frames and tables[0].shape[0] >= k + frames
        outputs = (
            np.empty((b, n), np.complex128), np.empty((b, n), np.complex128), np.empty((b, 2)),
            np.empty(b), np.empty((b, n), np.bool_), np.empty((b, n)), np.empty((b, n)),
            np.empty((b, n), np.bool_),
        )  # fmt: skip
        _frames(frames, np.array([0, 3, b]), k, state, params, tables, ft, de, adapt, only,
                outputs)  # fmt: skip
        new._step_done(frames)
        assert new.n_samples == ref.n_samples == (part + 1) * frames
        offsets = np.stack([last.ft_offset, last.delta_offset], axis=1)
        wants = (last.ft_phasor, last.delta_phasor, offsets, last.misfit_ratio, last.allowed,
                 last.k_op, last.c_op, last.converged)  # fmt: skip
        for i, (got, want) in enumerate(zip(outputs, wants, strict=True)):
            np.testing.assert_array_equal(_bits(got), _bits(want), err_msg=str(i))
        for i, (got, want) in enumerate(zip(state, ref._step_args()[1], strict=True)):
            np.testing.assert_array_equal(_bits(got), _bits(want), err_msg=str(i))
        m = np.arange(b) % 3 == 0
        ref.reset(mask=m)
        new.reset(mask=m)
    assert np.all(ref.k_op != -1e5)  # every run adapted


def test_the_step_refuses_a_sample_beyond_its_table() -> None:
    """A ``k`` the table does not hold is an ``IndexError`` (not a read past the array); a
    ``k`` before the window is full reads no matrix."""
    ident = OnlineIdentifier(_random_config(np.random.default_rng(1), 1))
    ident.reset(2)
    _, state, params, tables = ident._step_args()
    ins = (np.zeros(2), np.zeros(2), np.ones(2, np.bool_), np.ones(2, np.bool_))
    outs = (
        np.empty((2, 1), np.complex128), np.empty((2, 1), np.complex128), np.empty((2, 2)),
        np.empty(2), np.empty((2, 1), np.bool_), np.empty((2, 1)), np.empty((2, 1)),
        np.empty((2, 1), np.bool_),
    )  # fmt: skip
    short = (tables[0][:1],)
    identification_step(0, 2, 0, state, params, short, ins, outs)  # window not full: no read
    assert np.isnan(outs[3]).all()
    with pytest.raises(IndexError, match="beyond the inverse Gram table"):
        identification_step(0, 2, tables[0].shape[0], state, params, tables, ins, outs)


def test_step_args_refuses_more_than_three_harmonics() -> None:
    """Four harmonics (9 coefficients) keep the numpy path: no compiled step to hand out."""
    cfg = IdentificationConfig(secondary_path=(1.0, 1.0, 1.0, 1.0),
                               omegas=(100.0, 200.0, 300.0, 400.0))  # fmt: skip
    ident = OnlineIdentifier(cfg)
    ident.reset(1)
    with pytest.raises(ConfigError, match="at most 7 coefficients"):
        ident._step_args()
    assert ident.update(np.ones(1), np.ones(1)).ready is False
