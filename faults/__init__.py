"""Fault models and their injection into the triplex system."""

from __future__ import annotations

__all__: list[str] = []
