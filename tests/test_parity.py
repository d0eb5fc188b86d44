"""Plane 2 parity equations and Boolean isolation (eq. 12-18)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from triplex.errors import DimensionError, NonFiniteError, ThresholdError
from triplex.processors.parity import isolate, isolate_paper, parity_flags, parity_residuals

# Flags (F1, F2, F3) for pairs (1,2), (2,3), (3,1) -> the channel to isolate (0-based) or None.
ISOLATE_TABLE = {
    (False, False, False): None,
    (True, False, False): None,  # only 1-2 disagree, both agree with 3: symmetric, blame nobody
    (False, True, False): None,
    (False, False, True): None,
    (True, True, False): 1,  # pairs 1-2 and 2-3 violated, 3-1 holds: channel 2
    (False, True, True): 2,  # pairs 2-3 and 3-1: channel 3
    (True, False, True): 0,  # pairs 1-2 and 3-1: channel 1
    (True, True, True): None,  # no two channels agree
}


@pytest.mark.parametrize("flags", list(itertools.product([False, True], repeat=3)))
def test_isolate_truth_table(flags: tuple[bool, bool, bool]) -> None:
    expected = np.zeros(3, dtype=bool)
    if ISOLATE_TABLE[flags] is not None:
        expected[ISOLATE_TABLE[flags]] = True
    assert isolate(np.array(flags)).tolist() == expected.tolist()


@pytest.mark.parametrize("flags", list(itertools.product([False, True], repeat=3)))
def test_paper_isolation_truth_table(flags: tuple[bool, bool, bool]) -> None:
    f1, f2, f3 = flags
    expected = [f1 and not f2, f2 and not f3, f3 and not f1]  # eq. 16-18 as printed
    assert isolate_paper(np.array(flags)).tolist() == expected
    # The two agree everywhere except on the single-flag patterns.
    if sum(flags) != 1:
        assert isolate_paper(np.array(flags)).tolist() == isolate(np.array(flags)).tolist()
    else:
        assert isolate_paper(np.array(flags)).any() and not isolate(np.array(flags)).any()


def test_isolate_is_batched_over_all_patterns() -> None:
    table = np.array(list(itertools.product([False, True], repeat=3)))
    out = isolate(table.reshape(2, 4, 3))
    assert out.shape == (2, 4, 3)
    assert (out.reshape(8, 3) == np.stack([isolate(row) for row in table])).all()


def test_residuals_follow_eq_12_to_14() -> None:
    y = np.array([[3.0, 1.0, 7.0]])
    assert parity_residuals(y).tolist() == [[2.0, -6.0, 4.0]]


def test_negative_deviation_is_flagged() -> None:
    # Channel 1 reads far too LOW: P1 = y1 - y2 < 0. The paper's eq. 15 (P > F_th) would miss
    # it on pair (1,2); |P| catches it and channel 1 is isolated.
    y = np.array([-100.0, 0.0, 0.5])
    p = parity_residuals(y)
    assert p[0] < 0
    assert not (p > 10.0)[0]
    assert isolate(parity_flags(p, 10.0)).tolist() == [True, False, False]


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: parity_residuals([1.0, 2.0]), DimensionError, "last axis of size 3"),
        (lambda: parity_residuals([1.0, np.nan, 2.0]), NonFiniteError, "finite"),
        (lambda: parity_flags([1.0, 2.0, 3.0], 0.0), ThresholdError, "threshold"),
        (lambda: parity_flags([1.0, 2.0, 3.0], -1.0), ThresholdError, "> 0"),
        (lambda: parity_flags([1.0, 2.0, 3.0], float("nan")), ThresholdError, "finite"),
        (lambda: isolate([True, False]), DimensionError, "flags"),
    ],
)
def test_bad_arguments(call: object, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        call()  # type: ignore[operator]
