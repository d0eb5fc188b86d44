"""The compiled steps of the fail-silent processor
(:mod:`triplex.processors._output_check_kernels`) against the numpy expressions they replaced.
The plausibility step (the same :class:`SmallGainBound` with its codec unknown, so numpy):
every ratio the numpy one to a relative 1e-12 on random words, the rails included (not bit for
bit: numpy's complex product fuses by CPU, see
``tests/test_identification_step.py``), and the latch the same frame by frame. The identified
plant's step likewise (the ratio to 1e-12, the latches exactly), the row ranges of both it and
the read-back."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest

from faults import FaultInjector
from triplex.errors import DimensionError, NonFiniteError
from triplex.processors._output_check_kernels import (
    identified_step,
    read_back_rows,
    read_back_step,
)
from triplex.processors.output_check import GainOutputCheck
from triplex.system.channel import Channel
from triplex.system.config import reference_system


def _bounds() -> tuple[object, object]:
    ch = Channel(reference_system(), 1, FaultInjector([], 1), ids=(0,))
    bound = ch._check.bound
    assert bound is not None and bound.codec is not None
    numpy_bound = copy.copy(bound)
    numpy_bound.codec = None
    return bound, numpy_bound


def test_the_compiled_ratio_is_the_numpy_one() -> None:
    bound, numpy_bound = _bounds()
    rng = np.random.default_rng(0)
    words = rng.integers(0, 4096, (500, 4))
    words[:50] = rng.choice([0, 2047, 2048, 4095], (50, 4))
    a = bound.ratio(words)  # type: ignore[attr-defined]
    b = numpy_bound.ratio(words)  # type: ignore[attr-defined]
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=0.0)
    assert (a[50:] > 0).all()


def test_the_compiled_plausibility_check_latches_as_the_numpy_one() -> None:
    """Random walks of words from the design words, 6 processors, 200 frames, at a limit some
    of them cross: ``ratio``, ``checked``, ``implausible`` equal at every frame."""
    bound, numpy_bound = _bounds()
    rng = np.random.default_rng(1)
    checks = [
        GainOutputCheck(6, 4, bits=12, stuck_frames=0, stuck_lsb=1, wrap_frames=1,
                        bound=bd, limit=0.03)  # type: ignore[arg-type]
        for bd in (bound, numpy_bound)
    ]  # fmt: skip
    w = np.full((6, 4), 2048, dtype=np.int64)
    for _ in range(200):
        w = np.clip(w + rng.integers(-30, 31, (6, 4)) * (rng.random((6, 1)) > 0.5), 0, 4095)
        out = [c.plausible(w) for c in checks]
        np.testing.assert_array_equal(out[0], out[1])
        np.testing.assert_allclose(checks[0].ratio, checks[1].ratio, rtol=1e-12, atol=0.0)
        np.testing.assert_array_equal(checks[0].checked, checks[1].checked)
    assert checks[0].implausible.any() and not checks[0].implausible.all()


# -- the identified plant: identified_step, identified_ratio ----------------------------------
def _plants() -> tuple[Any, Any, float]:
    """The channel's identified plant (its codec: the compiled steps) and a copy without its
    parameters (numpy), with the channel's limit."""
    ch = Channel(reference_system(), 1, FaultInjector([], 1), ids=(0,))
    plant = ch._check.plant
    assert plant is not None and plant.params is not None
    numpy_plant = copy.copy(plant)
    numpy_plant.params = None
    return plant, numpy_plant, ch._check.plant_limit


def _stream(rng: np.random.Generator, r: int) -> tuple[np.ndarray, ...]:
    """Words of the frame before (the rails included), intended words a few LSB off them (or
    not moved), voted words, phasors over six decades (some NaN: no window yet), ``adapt``."""
    prev = rng.integers(0, 4096, (r, 4))
    prev[rng.random((r, 4)) < 0.1] = 0
    prev[rng.random((r, 4)) < 0.1] = 4095
    moved = rng.random((r, 1)) < 0.8
    intended = np.clip(prev + rng.integers(-12, 13, (r, 4)) * moved, 0, 4095)
    voted = np.clip(prev + rng.integers(-30, 31, (r, 4)), 0, 4095)
    size = 10.0 ** rng.uniform(-3.0, 0.5, (r, 2))
    d = (rng.normal(0, 1e-3, (r, 2)) + 1j * rng.normal(0, 1e-3, (r, 2))) * size
    gain = 10.0 ** rng.uniform(1.0, 5.0, (r, 2))
    q = (rng.normal(0, 1, (r, 2)) + 1j * rng.normal(0, 1, (r, 2))) * gain
    e = q * d
    e[rng.random((r, 2)) < 0.02] = np.nan
    d[rng.random((r, 2)) < 0.02] = np.nan
    return prev, intended, voted, e, d, rng.random((r, 2)) < 0.7


def test_the_compiled_identified_ratio_is_the_numpy_one() -> None:
    """Random streams, at an update and between updates: every ratio the numpy one to 1e-12
    (bit for bit on the machine the helpers were written for; numpy's complex product fuses by
    CPU), NaN where numpy's is NaN, 0 exactly where numpy's is, and most rows judged (> 0)."""
    plant, numpy_plant, _ = _plants()
    rng = np.random.default_rng(2)
    for updated in (True, False):
        prev, intended, voted, e, d, adapt = _stream(rng, 4000)
        a = plant.ratio(intended, prev, voted, e, d, updated, adapt)
        b = numpy_plant.ratio(intended, prev, voted, e, d, updated, adapt)
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
        np.testing.assert_array_equal(a == 0.0, b == 0.0)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=0.0)
        assert 0.5 < float((b > 0).mean()) < 0.99


def test_the_compiled_identified_check_latches_as_the_numpy_one() -> None:
    """Two checks (compiled, numpy) fed the same 150 frames of 40 processors (updates every
    fifth frame, a reset of some rows, the phasors missing at the first frames): ``predicted``
    to 1e-12, ``implausible``, ``previous``, ``has_previous`` equal at every frame, at a limit
    some rows cross."""
    plant, numpy_plant, _ = _plants()
    rng = np.random.default_rng(3)
    r = 40
    checks = [
        GainOutputCheck(
            r, 4, bits=12, stuck_frames=0, stuck_lsb=1, wrap_frames=1, plant=p, plant_limit=0.3
        )
        for p in (plant, numpy_plant)
    ]
    w = np.full((r, 4), 2048, dtype=np.int64)
    for k in range(150):
        _, step, voted, e, d, adapt = _stream(rng, r)
        w = np.clip(w + (step - 2048) // 8 * (rng.random((r, 1)) < 0.3), 0, 4095)
        if k == 90:
            for c in checks:
                c.reset(np.arange(r) % 3 == 0)
        args = (None, None) if k < 3 else (e, d)
        out = [c.identified(w, voted, *args, k % 5 == 0, adapt) for c in checks]
        np.testing.assert_array_equal(out[0], out[1])
        np.testing.assert_allclose(checks[0].predicted, checks[1].predicted, rtol=1e-12, atol=0)
        for name in ("implausible", "previous", "has_previous"):
            np.testing.assert_array_equal(getattr(checks[0], name), getattr(checks[1], name))
    assert checks[0].implausible.any() and not checks[0].implausible.all()


def test_identified_step_touches_its_rows_only_and_a_row_is_its_own() -> None:
    """Rows ``lo .. hi - 1`` of a batch get exactly the bits each row gets alone; the others'
    state is not touched."""
    plant, _, limit = _plants()
    rng = np.random.default_rng(4)
    prev, intended, voted, e, d, adapt = _stream(rng, 30)

    def state(r: int) -> list[np.ndarray]:
        return [prev[:r].copy(), np.ones(r, np.bool_), np.full(r, -1.0), np.zeros(r, np.bool_)]

    batch = state(30)
    bad = identified_step(5, 20, *batch, *plant.params, limit, intended, voted, e, d, True,
                          True, adapt)  # fmt: skip
    assert bad == 0
    for i in range(30):
        one = state(1)
        one[0][:] = prev[i]
        identified_step(0, 1, *one, *plant.params, limit, intended[i : i + 1], voted[i : i + 1],
                        e[i : i + 1], d[i : i + 1], True, True, adapt[i : i + 1])  # fmt: skip
        if 5 <= i < 20:
            for x, y in zip(batch, one, strict=True):
                assert x[i].tobytes() == y[0].tobytes()
    assert (batch[2][:5] == -1.0).all() and (batch[2][20:] == -1.0).all()
    np.testing.assert_array_equal(batch[0][:5], prev[:5])
    np.testing.assert_array_equal(batch[0][20:], prev[20:])
    np.testing.assert_array_equal(batch[0][5:20], intended[5:20])


def test_a_law_gain_that_is_not_finite_is_refused_as_numpy_refuses_it() -> None:
    """A phasor ratio that overflows (``E`` 1e308 over ``D`` 1e-4) makes the law's gain NaN:
    the codec refuses it, in both paths (:class:`NonFiniteError`)."""
    plant, numpy_plant, _ = _plants()
    w = np.full((1, 4), 2048, dtype=np.int64)
    e = np.array([[1e308 + 0j, 0.0]])
    d = np.array([[1e-4 + 0j, 0.0]])
    for p in (plant, numpy_plant):
        chk = GainOutputCheck(1, 4, bits=12, stuck_frames=0, stuck_lsb=1, wrap_frames=1,
                              plant=p, plant_limit=1.0)  # fmt: skip
        chk.identified(w, w, e, d)
        with np.errstate(over="ignore", invalid="ignore"):  # numpy's overflow on the way
            with pytest.raises(NonFiniteError, match="finite"):
                p.ratio(w, w, w, e, d, True, np.array([True]))
            with pytest.raises(NonFiniteError, match="finite"):
                chk.identified(w, w, e, d, True)


def test_identified_refuses_arrays_of_another_shape() -> None:
    plant, _, _ = _plants()
    chk = GainOutputCheck(2, 4, bits=12, stuck_frames=0, stuck_lsb=1, wrap_frames=1,
                          plant=plant, plant_limit=1.0)  # fmt: skip
    w = np.full((2, 4), 2048, dtype=np.int64)
    d = np.full((2, 2), 1e-3 + 0j)
    with pytest.raises(DimensionError, match="intended"):
        chk.identified(w[:1], w, d, d)
    with pytest.raises(DimensionError, match="voted, e, d"):
        chk.identified(w, w, d[:, :1], d)
    with pytest.raises(DimensionError, match="adapt"):
        chk.identified(w, w, d, d, True, np.ones(3, np.bool_))


# -- the read-back: a row range -------------------------------------------------------------
def test_read_back_rows_touches_its_rows_only() -> None:
    """``read_back_rows`` on rows 2 .. 4 of 6: those rows as the whole-batch step gives them,
    the others untouched."""
    rng = np.random.default_rng(5)
    meant = rng.integers(0, 4096, (6, 4))
    now = meant.copy()
    now[:, 0] += 1
    skip = np.zeros(6, np.bool_)

    def state() -> list[np.ndarray]:
        i6, i64 = np.zeros(6, np.int64), np.zeros((6, 4), np.int64)
        return [i6, i64, i64.copy(), np.full((6, 4), -1, np.int64), np.zeros(6, np.bool_),
                np.zeros(6, np.bool_)]  # fmt: skip

    part, whole = state(), state()
    read_back_rows(2, 5, meant, now, skip, 1, 0, 1, 4095, *part)
    read_back_step(meant, now, skip, 1, 0, 1, 4095, *whole)
    fresh = state()
    for x, y, z in zip(part, whole, fresh, strict=True):
        np.testing.assert_array_equal(x[2:5], y[2:5])
        np.testing.assert_array_equal(x[:2], z[:2])
        np.testing.assert_array_equal(x[5:], z[5:])
    assert part[4][2:5].all()
