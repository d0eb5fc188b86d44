"""The reference fault catalogue: one representative size for every fault kind.

These are the faults the test suite, ``benchmarks/fault_table.py`` and the thorough tests inject,
so one table says what "every fault kind" means: a sensor bias of 10 sigma, a gain word 200 LSB
off, a coil current drifting 100 mA/s, and so on. A stuck gain word is only visible while the
true gain moves, so :func:`reference_onset` puts it at 0.35 s, while the on-line identification
(which starts at 0.3 s) still moves the gains; every other kind starts at 1.0 s.

>>> f = reference_fault("sensor", 2, "bias")
>>> f.label, float(f.at), float(f.params["size"])
('sensor.2.bias', 1.0, 5e-05)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .model import Fault

__all__ = ["REFERENCE_SIZES", "reference_fault", "reference_onset"]

REFERENCE_SIZES: Mapping[tuple[str, str], Mapping[str, float]] = {
    ("sensor", "bias"): {"size": 5e-5},  # m, 10 sigma of one sensor
    ("sensor", "zero"): {},
    ("sensor", "stuck"): {},
    ("sensor", "drift"): {"rate": 0.02},  # m/s
    ("sensor", "noise"): {"std": 5e-5},  # m, 10x the nominal noise
    ("sensor", "intermittent"): {"size": 1e-4, "period": 0.1, "duty": 0.5},
    ("controller", "offset"): {"size": 200},  # LSB
    ("controller", "stuck"): {},
    ("controller", "bitflip"): {"bit": 10},
    ("controller", "omission"): {},
    ("controller", "compute"): {"size": 0.05},  # design gain: 5 %, about 205 LSB per word
    ("actuator", "hardover"): {"polarity": 1},
    ("actuator", "drift"): {"rate": 100.0},  # mA/s
    ("actuator", "loss_of_command"): {},
    ("actuator", "loss_of_supply"): {},
    ("actuator", "open_coil"): {},
}
"""Parameters of the reference fault of every (plane, kind)."""


def reference_onset(plane: str, kind: str) -> float:
    """Onset (s) of the reference fault: 0.35 s for a stuck gain word, else 1.0 s."""
    return 0.35 if (plane, kind) == ("controller", "stuck") else 1.0


def reference_fault(plane: str, channel: int, kind: str, at: Any = None) -> Fault:
    """The reference fault of ``(plane, kind)`` in ``channel`` (``at`` defaults to
    :func:`reference_onset`; it may be an array over runs)."""
    onset = reference_onset(plane, kind) if at is None else at
    return Fault(plane, channel, kind, at=onset, **REFERENCE_SIZES[(plane, kind)])
