"""The compiled plausibility step (:func:`triplex.processors._output_check_kernels.plausible_step`)
against the numpy expressions it replaced (the same :class:`SmallGainBound` with its codec
unknown, so numpy): every ratio the numpy one to a relative 1e-12 on random words, the rails
included (not bit for bit: numpy's complex product fuses by CPU, see
``tests/test_identification_step.py``), and the latch the same frame by frame."""

from __future__ import annotations

import copy

import numpy as np

from faults import FaultInjector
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
