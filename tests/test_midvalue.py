"""Mid-value select."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from triplex.errors import DimensionError
from triplex.midvalue import mid_value_select

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@given(arrays(np.float64, st.tuples(st.integers(1, 20), st.just(3)), elements=finite))
def test_mid_value_is_the_median_and_between_min_and_max(x: np.ndarray) -> None:
    m = mid_value_select(x)
    assert (m >= x.min(axis=1)).all() and (m <= x.max(axis=1)).all()
    assert (m == np.median(x, axis=1)).all()


@given(a=finite, b=finite, bad=finite)
def test_a_single_outlier_never_moves_the_output_outside_the_good_pair(
    a: float, b: float, bad: float
) -> None:
    for order in ([bad, a, b], [a, bad, b], [a, b, bad]):
        m = float(mid_value_select(np.array(order)))
        assert min(a, b) <= m <= max(a, b)


def test_shape_errors() -> None:
    with pytest.raises(DimensionError, match="last axis of size 3"):
        mid_value_select(np.zeros((4, 2)))
