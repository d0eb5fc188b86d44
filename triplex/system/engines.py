"""Engines: who runs the three channels, and the one frame loop they share.

An engine is a :class:`ChannelBank` (the three channels, however they run) driven by
:func:`step_frame`, the same frame for every engine (:class:`triplex.system.Simulation` calls it
once per frame): per controller frame ``k``

1. the physics shows its signals; every channel senses and sends its sensor words (to each
   receiver);
2. every channel receives the three sensor words, runs its monitor and processor and sends its
   gain words to the voting node;
3. the node votes and sends one frame to every channel; every channel runs its controller and
   sends its command word;
4. the physics drives the servo lanes with the command words and advances the plant;
5. the recorders take the frame's reports.

A word that did not arrive reads ``0x000`` (:data:`~triplex.system.words.OMITTED`). Two banks:

- :class:`BatchedChannels` (``engine="batched"``, the default): the three channels stacked on an
  axis of one :class:`~triplex.system.channel.Channel`, in this process; the words cross as
  arrays, range-checked (:func:`~triplex.system.words.check_words`) as the framing checks them.
  The channel faults are emulated at the ports: a ``kill`` or ``hang`` channel sends nothing from
  ``at`` on, a ``garble`` channel's frames are omissions while it is active.
- :class:`~triplex.system.processes.ProcessChannels` (``engine="processes"``): three OS processes,
  one channel each, exchanging framed bytes (:mod:`triplex.system.processes`).

Both give the same bits for the same system, faults and seeds.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np

from faults import FaultInjector
from triplex._arrays import BoolArray, FloatArray, IntArray
from triplex.system.agreement import relayed_copies
from triplex.system.channel import Channel, ChannelReport
from triplex.system.config import SystemConfig
from triplex.system.node import VotingNode
from triplex.system.physics import Physics, PhysicsReport
from triplex.system.recorders import Frame, MetricsRecorder, Recorder
from triplex.system.words import OMITTED, check_words

if TYPE_CHECKING:
    from triplex.system.processes import ChannelProcess

__all__ = ["ENGINES", "BatchedChannels", "ChannelBank", "step_frame"]

ENGINES = ("batched", "processes")
"""The engines :func:`triplex.simulate` can run."""


class ChannelBank(Protocol):
    """The three channels of a batch, however they run (see the module docstring)."""

    def sense(self, k: int, ph: PhysicsReport) -> None:
        """Phase 1: every channel senses and sends its sensor words."""

    def process(self, k: int, ph: PhysicsReport) -> tuple[IntArray, ChannelReport]:
        """Phase 2: the gain words ``(B, n_words, 3)`` as the node receives them, and the
        channels' reports ``(B, 3, ...)``."""

    def gain_missing(self, k: int) -> BoolArray:
        """The processors ``(B, 3)`` whose gain frame did not arrive in phase 2 of frame ``k``
        (down, garbled, a controller ``omission``, or withheld by the processor itself:
        ``ChannelReport.gain_withheld``)."""

    def command(self, k: int, frame: IntArray) -> tuple[IntArray, BoolArray]:
        """Phase 3: the command words ``(B, 3)`` as the servo lanes receive them, and which of
        them did not arrive."""

    def up(self) -> BoolArray:
        """Channels ``(B, 3)`` that were up in the frame just run."""

    def omitted(self) -> BoolArray:
        """Channels ``(B, 3)`` with an omitted word in the frame just run."""

    def readings(self) -> FloatArray | None:
        """Each sensor lane's reading ``(B, 3)`` (m) before its ADC, for the traces; ``None``
        where the channels run elsewhere (only their words cross)."""

    def pair_statistic(self) -> FloatArray | None:
        """Each channel's monitor's pair statistics ``(B, 3, 3)`` over their threshold, for
        the traces; ``None`` where the channels run elsewhere."""

    def close(self) -> tuple[ChannelProcess, ...]:
        """Stop the channels; what became of their processes (empty for one process)."""


class BatchedChannels:
    """The three channels stacked in one process (``engine="batched"``)."""

    def __init__(
        self,
        system: SystemConfig,
        batch: int,
        injector: FaultInjector,
        share_monitor: bool | None = None,
    ) -> None:
        self.channel = Channel(system, batch, injector, ids=(0, 1, 2), share_monitor=share_monitor)
        self._injector = injector
        self._dt = system.loop.controller.dt
        self._up = np.ones((batch, 3), dtype=np.bool_)
        self._omit = np.zeros((batch, 3), dtype=np.bool_)
        self._received = np.zeros((batch, 3, 3), dtype=np.int64)
        self._withheld = np.zeros((batch, 3), dtype=np.bool_)
        self._gain_bits = system.gain_bits
        self._agreement = system.agreement

    def sense(self, k: int, ph: PhysicsReport) -> None:
        t = k * self._dt
        down = self._injector.silent(t)
        self._up = ~down
        self._omit = down | self._injector.garbled(t)
        words = check_words(
            self.channel.sense(k, ph.delta, ph.noise, ph.fault_noise, ph.servo_flag), "sensor words"
        )
        words = np.where(self._omit[:, :, None], OMITTED, words)  # (B, sender, receiver)
        self._received = words.transpose(0, 2, 1)

    def process(self, k: int, ph: PhysicsReport) -> tuple[IntArray, ChannelReport]:
        # SM(1)'s relay: every receiver's copies are what the others received (their relay
        # frames arrive unless their channel is down or garbled this frame)
        copies = relayed_copies(self._received, self._omit) if self._agreement else None
        words, report = self.channel.process(k, self._received, ph.f_meas, copies)
        words = check_words(words, "gain words", self._gain_bits)
        self._withheld = report.gain_withheld  # a processor's own fail-silence
        return np.where(self._omit[:, None, :], OMITTED, words), report

    def gain_missing(self, k: int) -> BoolArray:
        return np.asarray(self._omit | self._injector.omitting(k * self._dt) | self._withheld)

    def command(self, k: int, frame: IntArray) -> tuple[IntArray, BoolArray]:
        frame = check_words(frame, "voted frame")
        words = check_words(self.channel.command(k, frame), "command words")
        return np.where(self._omit, OMITTED, words), self._omit

    def up(self) -> BoolArray:
        return self._up

    def omitted(self) -> BoolArray:
        return self._omit

    def readings(self) -> FloatArray:
        return np.asarray(self.channel.readings)

    def pair_statistic(self) -> FloatArray:
        return self.channel.pair_statistic()

    def close(self) -> tuple[ChannelProcess, ...]:
        return ()


def step_frame(
    k: int,
    physics: Physics,
    bank: ChannelBank,
    node: VotingNode,
    recorders: Sequence[Recorder] = (),
) -> Frame:
    """Run frame ``k`` of the system (see the module docstring) and feed the recorders."""
    ph = physics.sense(k)
    bank.sense(k, ph)
    gain_words, reports = bank.process(k, ph)
    node_out = node.step(gain_words, bank.gain_missing(k))
    command_words, missing = bank.command(k, node_out.frame)
    omitted = bank.omitted()
    servo = physics.actuate(k, command_words, missing)
    # The signals only traces use, given only when a recorder other than the metrics is there.
    traced = any(not isinstance(r, MetricsRecorder) for r in recorders)
    frame = Frame(
        k=k,
        physics=ph,
        channels=reports,
        node=node_out,
        servo=servo,
        commands=physics.decode_commands(command_words),
        up=bank.up(),
        omitted=omitted,
        readings=bank.readings() if traced else None,
        pair_statistic=bank.pair_statistic() if traced else None,
    )
    for r in recorders:
        r.record(frame)
    return frame
