"""triplex: triplex (three-channel) fault-tolerant redundancy management."""

from __future__ import annotations

from .errors import (
    ConfigError,
    DimensionError,
    NonFiniteError,
    ScenarioError,
    ThresholdError,
    TriplexError,
)
from .midvalue import mid_value_select
from .parity import isolate, isolate_paper, parity_flags, parity_residuals
from .quantizer import Quantizer
from .voting import MajorityVoter, VoteResult, VoterStatus

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "DimensionError",
    "MajorityVoter",
    "NonFiniteError",
    "Quantizer",
    "ScenarioError",
    "ThresholdError",
    "TriplexError",
    "VoteResult",
    "VoterStatus",
    "isolate",
    "isolate_paper",
    "mid_value_select",
    "parity_flags",
    "parity_residuals",
]
