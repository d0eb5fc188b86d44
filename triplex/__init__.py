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

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "DimensionError",
    "NonFiniteError",
    "ScenarioError",
    "ThresholdError",
    "TriplexError",
    "mid_value_select",
]
