"""A hypothesis ``RuleBasedStateMachine`` over the system step: inject a fault now, advance,
and check the invariants at every step.

:class:`SystemMachine` starts one run of the reference system (batched engine) with up to three
faults pending (drawn by :mod:`triplex.testing.strategies`, onset at infinity), then hypothesis
chooses rules: ``inject`` one pending fault at the current frame
(:meth:`faults.FaultInjector.schedule`), ``advance`` 1 to 400 frames. After every frame:

- the per-step invariants of :class:`~triplex.claims.invariants.InvariantRecorder` (isolation
  latches, status consistent with what is isolated, no isolated channel in the output);
- **blame**: in a plane with one fault begun, no healthy channel is isolated; in a plane with
  two, a healthy channel isolated while a faulty one is in use is resolved to an explicit
  status (``FAILED``, or fail-passive) within ``resolve_s`` (50 ms), or it is a violation.

Faults that comparison cannot tell apart from one fault of the third channel (the same kind and
size at the same frame: the limit of claim ``two-identical-faults``) are not injected.
A failing sequence is shrunk by hypothesis to the fewest rules that still fail. Run it with
``TestSystem = SystemMachine.TestCase`` in a test module, or
``hypothesis.stateful.run_state_machine_as_test(SystemMachine)``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, precondition, rule

from faults import PLANES
from triplex.claims.claims import identical_class
from triplex.claims.invariants import InvariantRecorder
from triplex.claims.space import DisturbanceCase, Example, FaultCase
from triplex.processors.voting import VoterStatus
from triplex.sensors.monitor import SensorStatus
from triplex.system.config import reference_system
from triplex.system.recorders import Frame
from triplex.system.simulation import Simulation
from triplex.testing.strategies import disturbances, fault_cases

__all__ = ["SystemMachine"]

DURATION = 1.5
"""Length (s) of a machine's run."""


class SystemMachine(RuleBasedStateMachine):
    """See the module docstring."""

    resolve_s = 0.05

    def __init__(self) -> None:
        super().__init__()
        self.sim: Simulation | None = None
        self.pending: list[int] = []
        self.cases: list[FaultCase] = []
        self.begun: list[FaultCase] = []
        self.unresolved_since: dict[str, int] = {}
        self.inv = InvariantRecorder(1)
        self.example: Example | None = None

    @initialize(
        cases=st.lists(fault_cases(at=st.just(math.inf), transient=False), min_size=1,
                       max_size=3),
        dist=disturbances(manoeuvre=True),
        entropy=st.integers(0, 2**62),
    )  # fmt: skip
    def start(self, cases: list[FaultCase], dist: DisturbanceCase, entropy: int) -> None:
        self.cases = cases
        self.example = Example(tuple(cases), dist, entropy)
        self.sim = Simulation(
            reference_system(),
            [c.fault() for c in cases],
            DURATION,
            [self.example.seed()],
            dist.disturbance(),
            recorders=[self.inv],
        )
        self.pending = list(range(len(cases)))
        # the identification starts at 0.3 s: inject after it has begun
        self._advance(round(0.35 / self.sim.dt))

    def teardown(self) -> None:
        if self.sim is not None:
            self.sim.close()

    @precondition(lambda self: bool(self.pending) and self.sim is not None and not self.sim.done)
    @rule(which=st.integers(0, 2))
    def inject(self, which: int) -> None:
        assert self.sim is not None
        i = self.pending[which % len(self.pending)]
        now = round(self.sim.t, 6)
        case = replace(self.cases[i], at=now)
        assume(not any(identical_class(b, case) for b in self.begun if b.plane == case.plane))
        self.pending.remove(i)
        self.sim.injector.schedule(i, now)
        self.begun.append(case)

    @precondition(lambda self: self.sim is not None and not self.sim.done)
    @rule(frames=st.integers(1, 400))
    def advance(self, frames: int) -> None:
        self._advance(frames)

    def _advance(self, frames: int) -> None:
        assert self.sim is not None
        for _ in range(frames):
            if self.sim.done:
                return
            frame = self.sim.step()
            v = self.inv.violation(0)
            assert v is None, f"{v} | {self._state()}"
            self._blame(frame)

    def _state(self) -> str:
        fs = "; ".join(str(f) for f in self.begun) or "none begun"
        return f"faults {fs}; t={self.sim.t if self.sim else 0:.4f} s"

    def _blame(self, frame: Frame) -> None:
        up = frame.up[0]
        s_iso = frame.channels.sensor_isolated[0]  # (n, 3) per monitor
        votes = s_iso[up].sum(axis=0) if up.any() else np.zeros(3)
        iso = {
            "sensor": votes >= min(2, int(up.sum())) if up.any() else np.zeros(3, bool),
            "controller": np.asarray(frame.node.isolated[0]),
            "actuator": ~np.asarray(frame.servo.active[0]),
        }
        status = frame.channels.sensor_status[0][up]
        explicit = {
            "sensor": bool((status == SensorStatus.FAILED).any()),
            "controller": int(frame.node.status[0]) >= VoterStatus.HOLDING,
            "actuator": False,
        }
        failsafe = bool(np.asarray(frame.channels.failsafe[0]).any())
        for p in PLANES:
            faulty = np.zeros(3, dtype=bool)
            for f in self.begun:
                if f.plane in (p, "channel"):
                    faulty[f.channel - 1] = True
            healthy_iso = bool((iso[p] & ~faulty).any())
            if faulty.sum() == 1:
                assert not healthy_iso, (
                    f"{p}: a healthy channel isolated with one fault | {self._state()}"
                )
            elif healthy_iso and (faulty & ~iso[p]).any() and not (explicit[p] or failsafe):
                since = self.unresolved_since.setdefault(p, frame.k)
                assert (frame.k - since) * self.inv.dt <= self.resolve_s, (
                    f"{p}: a healthy channel isolated while a faulty one is in use, not "
                    f"resolved within {self.resolve_s * 1e3:g} ms | {self._state()}"
                )
            else:
                self.unresolved_since.pop(p, None)
