"""The root of every error triplex and faults raise, and the fault specification's own error.

``faults`` is the lower layer (:mod:`triplex` imports it, never the reverse), so the base class
:class:`TriplexError` lives here where both can see it; :mod:`triplex.errors` re-exports it
(``triplex.errors.TriplexError is faults.errors.TriplexError``), and ``except TriplexError``
catches a :class:`FaultError` like any other triplex error.

>>> from faults import Fault
>>> try:
...     Fault("sensor", 4, "bias", at=0.0, size=1e-3)
... except TriplexError as e:
...     print(type(e).__name__, isinstance(e, ValueError))
FaultError True
"""

from __future__ import annotations

__all__ = ["FaultError", "TriplexError"]


class TriplexError(Exception):
    """Base class of every triplex error (and of :class:`FaultError`)."""


class FaultError(TriplexError, ValueError):
    """A fault specification is invalid (unknown plane or kind, bad parameter).

    A :class:`TriplexError` (the command line reports it like the others) and a ``ValueError``
    (``except ValueError`` still works).
    """
