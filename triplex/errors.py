"""Exception classes of triplex.

Every error triplex raises on bad input is one of these. They subclass the builtin that a caller
would otherwise expect (``ValueError``), so ``except ValueError`` still works, and each message
says which argument was wrong and what was expected. :class:`FaultError` (a bad fault
specification) lives in :mod:`faults`, the lower layer, and is re-exported here; it subclasses
``ValueError``, and the command line reports it like the others.
"""

from __future__ import annotations

from faults.model import FaultError

__all__ = [
    "ConfigError",
    "DimensionError",
    "FaultError",
    "NonFiniteError",
    "ScenarioError",
    "ThresholdError",
    "TriplexError",
]


class TriplexError(Exception):
    """Base class of every triplex error."""


class ConfigError(TriplexError, ValueError):
    """A configuration value is out of its legal range (the message names the legal values)."""


class ThresholdError(ConfigError):
    """A value that must be strictly positive is not: a detection threshold, persistence or
    window, and any other positive quantity (a mass, a time constant, a full scale, a
    duration)."""


class DimensionError(TriplexError, ValueError):
    """An array has the wrong number of dimensions or the wrong size along an axis."""


class NonFiniteError(TriplexError, ValueError):
    """An array that must be finite holds NaN or infinity."""


class ScenarioError(TriplexError, ValueError):
    """A scenario (YAML campaign) is invalid; the message names the file, field and line."""
