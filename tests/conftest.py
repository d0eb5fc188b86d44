"""Shared test configuration.

Hypothesis profiles: ``ci`` (the default: bounded examples, derandomized, no deadline) and
``thorough`` (many more examples, random). Choose with ``HYPOTHESIS_PROFILE=thorough``.
Thorough Monte Carlo tests are marked ``slow`` and run with ``pytest -m slow``.

The suite runs one test process per core (``-n auto``, pytest-xdist, in ``pyproject.toml``);
each of them runs numba's parallel kernels on one thread, as a campaign worker does: two
processes of two threads each on two cores would wait at every parallel region for a
descheduled thread. Every kernel gives the same bits on any number of threads (rows are
independent), which ``tests/test_kernels.py`` checks on one.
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

if os.environ.get("PYTEST_XDIST_WORKER"):
    import numba

    numba.set_num_threads(1)


@pytest.fixture
def rng(request: pytest.FixtureRequest) -> np.random.Generator:
    """A generator seeded from the test's name: every test gets its own reproducible stream."""
    seed = np.random.SeedSequence([int.from_bytes(request.node.nodeid.encode()[:32], "little")])
    return np.random.default_rng(seed)
