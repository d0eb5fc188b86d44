"""A claim's counterexample as a campaign YAML (``scenarios/`` format) that replays it.

The example's noise seed is run 0 of case 0 of a campaign whose entropy is the example's, so
``triplex run FILE`` gives the bits the search saw (``tests/test_claims.py`` checks it).
"""

from __future__ import annotations

import re

import yaml

from triplex.claims.space import DURATION, Example

__all__ = ["campaign_yaml"]


def campaign_yaml(claim: str, example: Example, failure: str, duration: float = DURATION) -> str:
    """The campaign YAML that replays ``example`` (a comment says which claim it breaks)."""
    name = re.sub(r"[^A-Za-z0-9_.-]", "-", f"counterexample-{claim}")
    body = {
        "name": name,
        "duration": duration,
        "disturbance": example.disturbance.as_list(),
        "faults": [f.as_dict() for f in example.faults],
        "sweep": {"seeds": 1, "entropy": example.entropy},
    }
    head = (
        f"# Counterexample to the claim {claim!r}, found and shrunk by `triplex claims`.\n"
        f"# What failed: {failure}\n"
        f"# Replay: triplex run THIS_FILE (one run: run 0 of case 0 has the search's seed)\n"
    )
    return head + yaml.safe_dump(body, sort_keys=False, default_flow_style=None, width=100)
