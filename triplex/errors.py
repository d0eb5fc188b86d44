"""Exception classes of triplex.

Every error triplex raises on bad input is one of these. They subclass the builtin that a caller
would otherwise expect (``ValueError``), so ``except ValueError`` still works, and each message
says which argument was wrong and what was expected. :class:`TriplexError` and
:class:`FaultError` (a bad fault specification) live in :mod:`faults.errors`, the lower layer
(triplex imports faults, never the reverse), and are re-exported here:
``triplex.errors.TriplexError is faults.errors.TriplexError``, and a ``FaultError`` is a
``TriplexError`` and a ``ValueError`` like the others. The errors that are not about the input
(:class:`CampaignError`, and :class:`triplex.system.SimulationError`) subclass ``RuntimeError``
instead: the command line exits 2 for the first kind and 3 for these.
"""

from __future__ import annotations

from pathlib import Path

from faults.errors import FaultError, TriplexError

__all__ = [
    "CampaignError",
    "ConfigError",
    "DimensionError",
    "FaultError",
    "NonFiniteError",
    "ScenarioError",
    "ThresholdError",
    "TriplexError",
]


class ConfigError(TriplexError, ValueError):
    """A configuration value is out of its legal range (the message names the legal values)."""


class ThresholdError(ConfigError):
    """A real quantity that must be strictly positive is not: a detection threshold, a
    false-alarm probability, and any other positive quantity (a mass, a time constant, a full
    scale, a duration). A count (a window, a persistence, a number of bits or samples) out of
    range is a plain :class:`ConfigError`: it is not a threshold."""


class DimensionError(TriplexError, ValueError):
    """An array has the wrong number of dimensions, the wrong size along an axis (an empty
    batch included), or elements of the wrong kind (bool, complex, object or strings where
    real numbers are expected)."""


class NonFiniteError(TriplexError, ValueError):
    """An array that must be finite holds NaN or infinity, or values so large that a part's
    arithmetic would overflow to them (beyond :data:`triplex._arrays.MAX_MAGNITUDE` or the
    limit a part's docstring gives)."""


class ScenarioError(TriplexError, ValueError):
    """A scenario (YAML campaign) is invalid; the message names the file, field and line."""


class CampaignError(TriplexError, RuntimeError):
    """A campaign could not start or go on for a reason outside the campaign file: a scheduler
    that cannot be reached, that is not a scheduler or has no workers, a worker that cannot
    import triplex or dies, a failure inside a worker. The command line exits with status 3.
    ``log``: the file holding the full traceback, when one was written."""

    def __init__(self, message: str, log: Path | None = None) -> None:
        super().__init__(message)
        self.log = log
