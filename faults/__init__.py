"""Fault models and their injection into the triplex system.

>>> from faults import Fault, FaultInjector
>>> import numpy as np
>>> inj = FaultInjector([Fault("sensor", 1, "zero", at=0.5)], batch=2)
>>> inj.sensor(0.6, np.ones((2, 3))).tolist()
[[0.0, 1.0, 1.0], [0.0, 1.0, 1.0]]
"""

from __future__ import annotations

import triplex  # noqa: F401  (initialise triplex first: faults and triplex import each other)

from .catalogue import REFERENCE_SIZES, reference_fault, reference_onset
from .inject import CompiledFault, FaultInjector
from .model import KINDS, PLANES, Fault, FaultError, ParamSpec

__all__ = [
    "KINDS",
    "PLANES",
    "REFERENCE_SIZES",
    "CompiledFault",
    "Fault",
    "FaultError",
    "FaultInjector",
    "ParamSpec",
    "reference_fault",
    "reference_onset",
]
