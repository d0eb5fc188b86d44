"""Claims: what the system survives, as predicates, searched for counterexamples.

:mod:`~triplex.claims.space` (the examples and the ranges drawn), :mod:`~triplex.claims.claims`
(the claims), :mod:`~triplex.claims.invariants` (checked at every step),
:mod:`~triplex.claims.search` (batched random search and shrinking) and
:mod:`~triplex.claims.replay` (a failure as a campaign YAML). ``triplex claims`` runs them all.
"""

from triplex.claims.claims import CLAIMS, MIN_ISOLATION_DB, Claim, get_claim
from triplex.claims.invariants import INVARIANTS, InvariantRecorder
from triplex.claims.search import ClaimResult, Outcome, run_examples, search, shrink
from triplex.claims.space import (
    DETECTION,
    SIZES,
    Detection,
    DisturbanceCase,
    Example,
    FaultCase,
)

__all__ = [
    "CLAIMS",
    "DETECTION",
    "INVARIANTS",
    "MIN_ISOLATION_DB",
    "SIZES",
    "Claim",
    "ClaimResult",
    "Detection",
    "DisturbanceCase",
    "Example",
    "FaultCase",
    "InvariantRecorder",
    "Outcome",
    "get_claim",
    "run_examples",
    "search",
    "shrink",
]
