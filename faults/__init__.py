"""Fault models and their injection at the ports of the triplex system.

This package depends on numpy and numba only (its ports are compiled steps:
:mod:`faults._inject_kernels`); :mod:`triplex` imports it, never the reverse.

>>> from faults import Fault, FaultInjector
>>> import numpy as np
>>> inj = FaultInjector([Fault("sensor", 1, "zero", at=0.5)], batch=2)
>>> inj.sensor(0.6, np.ones((2, 3))).tolist()
[[0.0, 1.0, 1.0], [0.0, 1.0, 1.0]]
"""

from __future__ import annotations

from .catalogue import REFERENCE_SIZES, reference_fault, reference_onset
from .errors import TriplexError
from .inject import ALL_CHANNELS, CompiledFault, FaultInjector, LaneFaultArrays
from .model import FAULT_PLANES, KINDS, PLANES, PROCESS_KINDS, Fault, FaultError, ParamSpec

__all__ = [
    "ALL_CHANNELS",
    "FAULT_PLANES",
    "KINDS",
    "PLANES",
    "PROCESS_KINDS",
    "REFERENCE_SIZES",
    "CompiledFault",
    "Fault",
    "FaultError",
    "FaultInjector",
    "LaneFaultArrays",
    "ParamSpec",
    "TriplexError",
    "reference_fault",
    "reference_onset",
]
