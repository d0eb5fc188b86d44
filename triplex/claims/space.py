"""The space the claims are searched over: one example is a disturbance, a list of faults and a
noise seed, all plain numbers.

An :class:`Example` is what one run of :func:`triplex.simulate` needs, in a form that prints,
compares, shrinks and turns into a campaign YAML (:mod:`triplex.claims.replay`): every fault a
:class:`FaultCase` of scalars, the disturbance a :class:`DisturbanceCase`. The ranges a claim
draws from are here, once, for the batched random search (:mod:`triplex.claims.search`, numpy
draws) and for the hypothesis strategies (:mod:`triplex.testing.strategies`):

- :data:`SIZES`: per ``(plane, kind)``, each parameter's range, drawn log-uniform (with a random
  sign where the sign matters) from far below to far above the kind's detectable size;
- :data:`DETECTION`: the declared detection of each kind: the smallest size at which a fault of
  that kind is claimed to be detected, and within what delay. The numbers are what the claims
  search holds the system to (``triplex claims``); they were set from ``scenarios/
  min-detectable.yaml`` and ``benchmarks/fault_table.py`` and are checked by every search;
- the disturbances users fly (:data:`DISTURBANCES`): a harmonic of 200-2000 N at a rotor speed
  within +-0.5 % of nominal, optionally a second harmonic and a manoeuvre of up to 3 g starting
  at any time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from faults import KINDS, Fault
from triplex.loop.closed_loop import Disturbance, Harmonic, Manoeuvre
from triplex.loop.config import OMEGA_B

__all__ = [
    "BURSTS",
    "BYZANTINE",
    "CONFIRMATION",
    "DETECTION",
    "DISTURBANCES",
    "DURATION",
    "LOCATABLE",
    "SIZES",
    "Detection",
    "DisturbanceCase",
    "Example",
    "FaultCase",
    "Locatable",
    "Range",
    "declared_delay",
    "is_detectable",
]

DURATION = 3.0
"""Length (s) of every example run: the last onset (1.4 s) is 1.1 s before the window
isolation is measured in at the end (the last 0.5 s), longer than any ring-down measured."""

ONSETS = (0.35, 1.4)
"""Onset times (s) a first fault is drawn from (the identification moves the gains from
0.3 s; the last onset leaves 0.6 s to see what happened)."""


@dataclass(frozen=True)
class Range:
    """A parameter's range: log-uniform in ``[lo, hi]`` (``log``) or uniform, integer-valued
    (``integer``), with a random sign (``signed``)."""

    lo: float
    hi: float
    log: bool = True
    signed: bool = False
    integer: bool = False


SIZES: Mapping[tuple[str, str], Mapping[str, Range]] = {
    ("sensor", "bias"): {"size": Range(1e-7, 2e-3, signed=True)},
    ("sensor", "zero"): {},
    ("sensor", "stuck"): {},
    ("sensor", "drift"): {"rate": Range(1e-6, 0.1, signed=True)},
    ("sensor", "noise"): {"std": Range(1e-7, 1e-3)},
    ("sensor", "intermittent"): {
        "size": Range(1e-7, 1e-3, signed=True),
        "period": Range(0.005, 0.3),
        "duty": Range(0.1, 0.9, log=False),
    },
    ("controller", "offset"): {"size": Range(1, 2000, signed=True, integer=True)},
    ("controller", "stuck"): {},
    ("controller", "bitflip"): {"bit": Range(0, 11, log=False, integer=True)},
    ("controller", "omission"): {},
    ("controller", "compute"): {"size": Range(1e-4, 0.5, signed=True)},
    ("actuator", "hardover"): {"polarity": Range(1, 1, log=False, signed=True, integer=True)},
    ("actuator", "drift"): {"rate": Range(0.1, 3000.0, signed=True)},
    ("actuator", "loss_of_command"): {},
    ("actuator", "loss_of_supply"): {},
    ("actuator", "open_coil"): {},
    ("channel", "kill"): {},
    ("channel", "hang"): {},
    ("channel", "garble"): {},
}
"""The parameter ranges the search draws each kind's faults from (every kind of
:data:`faults.KINDS` but the sensor's ``asymmetric``, which claim ``byzantine-sensor`` draws
from :data:`BYZANTINE`)."""

BYZANTINE = Range(1, 1000, signed=True, integer=True)
"""The ``asymmetric`` offsets the search draws (LSB, to one or two receivers): from 1 LSB
(2.4 um, half a sigma of one sensor) to 1000 (a quarter of the word's range)."""

BURSTS = {
    "count": Range(2, 50, integer=True),
    "every": Range(0.005, 0.5),
}
"""Repeated bursts (claims ``intermittent-*``): 2 to 50 bursts, 5 ms to 0.5 s apart (onset to
onset), each one sample up to its plane's confirmation (:data:`CONFIRMATION`) long."""

CONFIRMATION = {"sensor": 0.05, "controller": 0.002, "actuator": 0.01, "channel": 0.002}
"""The longest burst the search draws per plane (s): what the plane confirms a fault in (the
sensor pairs' GLR window, 100 samples; the voter's persistence, 4 frames; the lane monitor's
flows, 10 ms; a garbled channel's words are omissions, the voter's 4 frames)."""

for _k in SIZES:
    if _k[1] not in KINDS[_k[0]] or set(SIZES[_k]) - set(KINDS[_k[0]][_k[1]]):
        raise RuntimeError(f"claims.space: {_k} does not match faults.KINDS")


@dataclass(frozen=True)
class Detection:
    """A kind's declared detection: a fault whose ``param`` is at least ``min_size`` in
    magnitude (every fault of the kind, for ``param=None``) is detected within
    ``delay + scale / |param|`` s of its onset (the second term for drifts: the time the drift
    takes to grow to a detectable error), when the harmonic disturbance is at least
    ``min_amplitude`` N (a servo fault is seen in the flows, which scale with the demand).
    ``None`` in :data:`DETECTION`: latent, no detection claimed."""

    param: str | None = None
    min_size: float = 0.0
    delay: float = 0.05
    scale: float = 0.0
    min_amplitude: float = 0.0


DETECTION: Mapping[tuple[str, str], Detection | None] = {
    ("sensor", "bias"): Detection("size", 1e-5, 0.06),
    ("sensor", "zero"): Detection(delay=0.02),
    ("sensor", "stuck"): Detection(delay=0.06),
    ("sensor", "drift"): Detection("rate", 5e-4, 0.06, scale=1e-5),
    ("sensor", "noise"): Detection("std", 2e-5, 0.06),
    ("sensor", "intermittent"): None,  # seen only while on: no delay claimed
    ("controller", "offset"): Detection("size", 40, 0.01),
    ("controller", "stuck"): None,  # latent while the gains do not move
    ("controller", "bitflip"): Detection("bit", 6, 0.01),
    ("controller", "omission"): Detection(delay=0.01),
    # withheld by the processor's plausibility check at its onset from 1.5e-3 of the design
    # gains (6 LSB): `python -m benchmarks.fail_silent sweep 6 4 18`, 24 of 24 at every size
    # from 1.5e-3 to 0.4, 0 of 24 at 1e-3 (the 1-LSB rounding dead band); the node isolates the
    # omission after its persistence
    ("controller", "compute"): Detection("size", 1.5e-3, 0.01),
    ("actuator", "hardover"): Detection(delay=0.01),
    ("actuator", "drift"): Detection("rate", 10.0, 0.02, scale=2.0),
    # the command wrap-around sees it at any demand: at 200 N the slowest of 64 was flagged
    # after 3.3 ms and shut down after 13.6 ms (tests/test_claims_gaps.py pins 20 ms)
    ("actuator", "loss_of_command"): Detection(delay=0.02),
    ("actuator", "loss_of_supply"): Detection(delay=0.01),
    ("actuator", "open_coil"): None,  # latent at low demand
    ("channel", "kill"): Detection(delay=0.01),
    ("channel", "hang"): Detection(delay=0.01),
    ("channel", "garble"): Detection(delay=0.01),
}
"""The declared detection of every kind the search draws (see :class:`Detection`)."""


@dataclass(frozen=True)
class Locatable:
    """A kind's declared location as the **second** fault of its plane (the two-fail-operative
    matrix, :mod:`triplex.claims.matrix`): a second fault whose ``param`` is at least
    ``min_size`` in magnitude (every fault of the kind, for ``param=None``) after a first fault
    of any kind in another channel of the same plane leaves the system operative with
    P >= 0.99 (measured by a sweep; the command is in the entry's comment). ``None`` in
    :data:`LOCATABLE`: no means of the plane locates it as a second fault (a limit the README
    names); its cells are measured and shown, not claimed."""

    param: str | None = None
    min_size: float = 0.0
    same_sample: bool = True
    """Whether the declaration covers the second fault at the first's very sample."""


LOCATABLE: Mapping[tuple[str, str], Locatable | None] = {
    # a flat line fails its own check (the monitor's flat-line test), whatever is left
    ("sensor", "zero"): Locatable(),
    ("sensor", "stuck"): Locatable(),
    # the analytical sensor locates it (triplex.sensors.analytical), measured with
    # `python benchmarks/analytical_residual.py sweep --kind K --sizes S` (368 runs per size,
    # sensor 1 zero at 0.31 s, the second fault at 0.35 s, 1000 N): 368 of 368 located at
    # 5 um, 0.05 mm/s and 15 um (next size down 62, 5 of 32 and 367 of 368); the matrix draws
    # from the larger of this and the declared detectable size (DETECTION)
    ("sensor", "bias"): Locatable("size", 5e-6),
    ("sensor", "drift"): Locatable("rate", 5e-5),
    ("sensor", "noise"): Locatable("std", 1.5e-5),
    # located at 7 um with a 20 ms period and 50 % duty (368 of 368), not swept over the
    # periods and duties drawn (5-300 ms, 10-90 %): not declared
    ("sensor", "intermittent"): None,
    # a frozen word fails the processor's own check; an omission is one
    ("controller", "stuck"): Locatable(),
    ("controller", "omission"): Locatable(),
    # the processor's wrap-around withholds its own frame at the onset (an offset or a bit
    # flip), its plausibility check a corrupted computation (triplex.processors.output_check):
    # `python -m benchmarks.fail_silent matrix 24 24 21 1.5e-3`, every cell (first fault any
    # controller kind, second offset / bitflip / compute at these sizes) 24 of 24 operative
    ("controller", "offset"): Locatable("size", 40),
    ("controller", "bitflip"): Locatable("bit", 6),
    ("controller", "compute"): Locatable("size", 1.5e-3),
    # the lane monitor compares each lane with its model of a healthy lane
    ("actuator", "hardover"): Locatable(),
    ("actuator", "drift"): Locatable("rate", 10.0),
    ("actuator", "loss_of_command"): Locatable(),
    ("actuator", "loss_of_supply"): Locatable(),
    # the in-lane current check at 1 % of i_max (ServovalveConfig.current_threshold) shuts it
    # down at every demand flown: `python benchmarks/open_coil.py 12 16 5`, 192 of 192 within
    # 29 ms, no other lane (its detection delay is not declared in DETECTION: the one-fault
    # claim has not been run against one)
    ("actuator", "open_coil"): Locatable(),
    # the servo lanes select among the command words that arrived, so the last channel flies
    # alone (operative 0.5 ms to 0.3 s apart, tests/test_channel_loss.py); two channels lost at
    # the same sample are outvoted in plane 1 by their two missing sensor words (explicitly
    # fail-passive): the matrix measures the rest
    ("channel", "kill"): Locatable(same_sample=False),
    ("channel", "hang"): Locatable(same_sample=False),
    ("channel", "garble"): Locatable(same_sample=False),
}
"""The declared second-fault location of every kind the search draws (see :class:`Locatable`)."""


@dataclass(frozen=True)
class FaultCase:
    """One fault of an example, in plain numbers: ``plane``, ``channel`` (1-3), ``kind``,
    onset ``at`` and end ``until`` (s, None: permanent), the kind's parameters, and for a
    fault that comes back in bursts ``every`` and ``width`` (s; :class:`faults.Fault`)."""

    plane: str
    channel: int
    kind: str
    at: float
    until: float | None = None
    params: tuple[tuple[str, float], ...] = ()
    every: float | None = None
    width: float | None = None

    @property
    def label(self) -> str:
        return f"{self.plane}.{self.channel}.{self.kind}"

    def param(self, name: str) -> float:
        return dict(self.params)[name]

    def fault(self) -> Fault:
        """This fault as a :class:`faults.Fault`."""
        return Fault(self.plane, self.channel, self.kind, at=self.at, until=self.until,
                     every=self.every, width=self.width, **dict(self.params))  # fmt: skip

    @property
    def bursts(self) -> int:
        """Bursts of a burst fault (0: not one)."""
        if self.every is None:
            return 0
        n = self.fault().bursts
        return int(n) if n is not None and np.isfinite(n) else -1

    def as_dict(self) -> dict[str, Any]:
        """The campaign YAML's fault mapping."""
        d: dict[str, Any] = {"plane": self.plane, "channel": self.channel, "kind": self.kind}
        d["at"] = self.at
        if self.until is not None:
            d["until"] = self.until
        if self.every is not None:
            d["every"] = self.every
            d["width"] = self.width
        for k, v in self.params:
            spec = KINDS[self.plane][self.kind][k]
            d[k] = int(v) if spec.integer else float(v)
        return d

    def __str__(self) -> str:
        ps = "".join(f", {k}={_fmt(v)}" for k, v in self.params)
        until = "" if self.until is None else f"-{_fmt(self.until)}"
        if self.every is not None and self.width is not None:
            until += f" every {_fmt(self.every)} for {_fmt(self.width)}"
        return f"{self.label}@{_fmt(self.at)}{until}{ps}"


@dataclass(frozen=True)
class DisturbanceCase:
    """A disturbance in plain numbers: the harmonic (``amplitude`` N at ``speed`` times
    ``omega_b``, ``phase`` rad), an optional second harmonic of ``second`` N at twice the
    speed, and an optional manoeuvre of ``g`` g ramped over ``ramp`` s from ``start`` s."""

    amplitude: float = 1000.0
    speed: float = 1.0
    phase: float = 0.0
    second: float = 0.0
    g: float = 0.0
    ramp: float = 1.0
    start: float = 0.0

    @property
    def omega(self) -> float:
        return OMEGA_B * self.speed

    def harmonics(self) -> list[Harmonic]:
        hs = [Harmonic(self.amplitude, self.omega, self.phase)]
        if self.second > 0:
            hs.append(Harmonic(self.second, 2.0 * self.omega))
        return hs

    def disturbance(self) -> Disturbance:
        """This disturbance for :func:`triplex.simulate`."""
        man = Manoeuvre(self.g, self.ramp, self.start) if self.g != 0 else None
        return Disturbance(harmonics=tuple(self.harmonics()), manoeuvre=man)

    def as_list(self) -> list[dict[str, Any]]:
        """The campaign YAML's disturbance list."""
        out: list[dict[str, Any]] = [
            {"kind": "harmonic", "amplitude": h.amplitude, "omega": h.omega, "phase": h.phase}
            for h in self.harmonics()
        ]
        if self.g != 0:
            out.append({"kind": "manoeuvre", "g": self.g, "ramp": self.ramp, "start": self.start})
        return out

    def __str__(self) -> str:
        s = f"{_fmt(self.amplitude)} N x{_fmt(self.speed)}"
        if self.phase:
            s += f" ph {_fmt(self.phase)}"
        if self.second:
            s += f" +2nd {_fmt(self.second)} N"
        if self.g:
            s += f" +{_fmt(self.g)} g/{_fmt(self.ramp)} s@{_fmt(self.start)}"
        return s


NOMINAL = DisturbanceCase()
"""The paper's ``1000 sin(135.72 t)`` N."""


@dataclass(frozen=True)
class Example:
    """One run: its disturbance, its faults and its noise seed (the entropy of
    ``SeedSequence(entropy, spawn_key=(0, 0))``, the seed of run 0 of case 0 of a campaign
    with that entropy, so the replay YAML gives the same bits)."""

    faults: tuple[FaultCase, ...] = ()
    disturbance: DisturbanceCase = field(default_factory=DisturbanceCase)
    entropy: int = 0

    def seed(self) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.entropy, spawn_key=(0, 0))

    def with_faults(self, faults: tuple[FaultCase, ...]) -> Example:
        return replace(self, faults=faults)

    def __str__(self) -> str:
        fs = "; ".join(str(f) for f in self.faults) or "no fault"
        return f"{fs} | {self.disturbance} | entropy {self.entropy}"


def is_detectable(f: FaultCase, dist: DisturbanceCase | None = None) -> Detection | None:
    """The declared detection that applies to ``f`` under ``dist`` (None: none is claimed,
    the kind is latent, ``f`` is below its kind's minimum size or the disturbance below the
    kind's minimum amplitude)."""
    d = DETECTION.get((f.plane, f.kind))
    if d is None:
        return None
    if d.param is not None and abs(f.param(d.param)) < d.min_size:
        return None
    amp = NOMINAL.amplitude if dist is None else dist.amplitude
    if amp < d.min_amplitude:
        return None
    return d


def declared_delay(f: FaultCase, dist: DisturbanceCase | None = None) -> float | None:
    """The delay (s) within which ``f`` is claimed to be detected, None if it is not."""
    d = is_detectable(f, dist)
    if d is None:
        return None
    extra = d.scale / abs(f.param(d.param)) if d.param is not None and d.scale else 0.0
    return d.delay + extra


DISTURBANCES = {
    "amplitude": Range(200.0, 2000.0),
    "speed": Range(0.995, 1.005, log=False),
    "phase": Range(0.0, 2 * math.pi, log=False),
    "second": Range(0.0, 0.5, log=False),  # times the amplitude, half the time
    "g": Range(0.0, 3.0, log=False, signed=True),  # half the time
    "ramp": Range(0.2, 2.0),
    "start": Range(0.0, DURATION, log=False),
}
"""The disturbances the claims are searched over (see the module docstring)."""


def _fmt(v: float) -> str:
    return f"{v:.4g}"
