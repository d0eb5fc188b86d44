"""Claims: what the system survives, as predicates, searched for counterexamples.

:mod:`~triplex.claims.space` (the examples and the ranges drawn), :mod:`~triplex.claims.claims`
(the claims), :mod:`~triplex.claims.invariants` (checked at every step),
:mod:`~triplex.claims.search` (batched random search and shrinking) and
:mod:`~triplex.claims.replay` (a failure as a campaign YAML), :mod:`~triplex.claims.matrix`
(two-fail operative measured per ordered pair of kinds and gap class) and
:mod:`~triplex.claims.tables` (its matrices as Markdown). ``triplex claims`` runs them all.
"""

from triplex.claims.claims import (
    CLAIMS,
    MANOEUVRE_DB,
    MANOEUVRE_SETTLE,
    MIN_ISOLATION_DB,
    Claim,
    get_claim,
    isolation_bound,
)
from triplex.claims.invariants import INVARIANTS, InvariantRecorder
from triplex.claims.matrix import MATRIX_CLAIMS, MatrixClaim, MatrixResult, search_matrix
from triplex.claims.search import ClaimResult, Outcome, run_examples, search, shrink
from triplex.claims.space import (
    DETECTION,
    LOCATABLE,
    SIZES,
    Detection,
    DisturbanceCase,
    Example,
    FaultCase,
    Locatable,
)

__all__ = [
    "CLAIMS",
    "DETECTION",
    "INVARIANTS",
    "LOCATABLE",
    "MANOEUVRE_DB",
    "MANOEUVRE_SETTLE",
    "MATRIX_CLAIMS",
    "MIN_ISOLATION_DB",
    "SIZES",
    "Claim",
    "ClaimResult",
    "Detection",
    "DisturbanceCase",
    "Example",
    "FaultCase",
    "InvariantRecorder",
    "Locatable",
    "MatrixClaim",
    "MatrixResult",
    "Outcome",
    "get_claim",
    "isolation_bound",
    "run_examples",
    "search",
    "search_matrix",
    "shrink",
]
