"""Shared test configuration.

Hypothesis profiles: ``ci`` (the default: bounded examples, derandomized, no deadline) and
``thorough`` (many more examples, random). Choose with ``HYPOTHESIS_PROFILE=thorough``.
Thorough Monte Carlo tests are marked ``slow`` and run with ``pytest -m slow``.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci",
    max_examples=60,
    derandomize=True,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "thorough",
    max_examples=2000,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def rng(request: pytest.FixtureRequest) -> np.random.Generator:
    """A generator seeded from the test's name: every test gets its own reproducible stream."""
    seed = np.random.SeedSequence([int.from_bytes(request.node.nodeid.encode()[:32], "little")])
    return np.random.default_rng(seed)
