"""The sensor monitor's decision kernel, :func:`decide` (numba), and the status codes.

The code lives in :mod:`triplex.sensors._plane1_kernels`, beside the monitor's compiled step
that inlines it (numba caches a function on its own file, so the step and the decision must
share one); this module keeps the names that :mod:`triplex.system.warmup` and the tests
import. :func:`decide` is the whole batch at once: each sensor's in-lane checks (range,
flat line), the pair alarms, the isolation logic of eq. 11, the status and the validated
values, row by row (the same bits alone or in a batch), the state arrays updated in place;
the logic is the monitor's (its module and class docstrings).
"""

from __future__ import annotations

from triplex.sensors._plane1_kernels import (
    _ALL_GOOD,
    _DISAGREEMENT,
    _FAILED,
    _ONE_ISOLATED,
    _SIMPLEX,
    decide,
)

__all__ = ["decide"]
_CODES = (  # private; tests/test_kernels.py compares them with SensorStatus
    _ALL_GOOD,
    _DISAGREEMENT,
    _ONE_ISOLATED,
    _SIMPLEX,
    _FAILED,
)
