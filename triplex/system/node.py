"""The majority-voting node of plane 2: one selected value of every gain word for every channel.

The node receives the gain words of the three processors (a word that did not arrive reads
``0x000`` and is marked missing: the bus knows what it did not receive, so an omission announces
itself and is never voted as a value), runs one
:class:`~triplex.processors.voting.MajorityVoter` per gain word (parity equations, thresholds
and Boolean isolation of eq. 12-18) and sends the same frame to every channel: the voted words
and a status word (:data:`~triplex.system.words.FLAG_BITS`: each channel's miscompare and
isolation; a missing frame is not a miscompare there, since it was never voted, and holds no
processor's adaptation, but it counts toward the processor's health like one).

The voter's output is the mid value of three words, or the mean of the two left after an
isolation, which may be half an LSB; the node sends a word, so that mean is rounded half up
(half an LSB of a gain word is 0.012 % of the design gain at the default span).

A processor isolated on one of its gain words, or by its count of transient events (a
miscompare or an omission that keeps coming back without confirming: :mod:`triplex.health`,
``SystemConfig.health``), is isolated on all of them from the next frame on (``force``): the
processor is faulty, not the word, and every word then votes with the same channels in service
(else a later fault could meet a word that still counts the first faulty processor in, and
outvote the healthy one there).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from triplex._arrays import BoolArray, IntArray, as_flags
from triplex.errors import DimensionError
from triplex.health import EventCounter
from triplex.processors.voting import MajorityVoter
from triplex.system._node_kernels import node_step
from triplex.system.config import SystemConfig

__all__ = ["NodeReport", "VotingNode"]


class NodeReport(NamedTuple):
    """What the node did in one frame (arrays over runs)."""

    frame: IntArray
    """The frame it sends to every channel (B, n_words + 1): voted words, status word."""
    flagged: BoolArray
    """Channels with a miscompare ``L_c`` of any of their gain words, or whose words did not
    arrive (B, 3)."""
    isolated: BoolArray
    """Channels isolated on any gain word (latched) (B, 3)."""
    status: IntArray
    """The worst :class:`~triplex.processors.voting.VoterStatus` over the gain words (B,)."""


class VotingNode:
    """Plane 2's voting node for ``batch`` runs of ``n_words`` gain words each."""

    def __init__(self, system: SystemConfig, batch: int, n_words: int) -> None:
        self.batch = batch
        self.n_words = n_words
        self._voter = MajorityVoter(
            system.voter_threshold, system.voter_persistence, bits=system.gain_bits
        )
        self._voter._init_state(batch * n_words)  # its state: plain arrays, in place
        self._iso = np.zeros((batch, 3), dtype=np.bool_)
        self._events = EventCounter(system.health, system.loop.controller.dt, batch)
        # the compiled step loaded now, not in the first frame (no rows: nothing changes)
        self._run(0, np.zeros((batch, n_words, 3), np.int64), np.zeros((batch, 3), np.bool_))

    def reset(self, mask: BoolArray) -> None:
        """Forget the isolations and counts of the runs in ``mask`` (B,); the others go on."""
        m = np.asarray(mask, dtype=np.bool_)
        if m.shape != (self.batch,):
            raise DimensionError(f"mask: expected shape ({self.batch},), got {m.shape}")
        self._voter.reset(np.repeat(m, self.n_words))
        self._iso[m] = False
        self._events.reset(m)

    def step(self, words: IntArray, missing: BoolArray | None = None) -> NodeReport:
        """Vote the gain words ``(B, n_words, 3)`` of one frame; ``missing`` (B, 3): the
        processors whose frame did not arrive."""
        b, n = self.batch, self.n_words
        miss = np.zeros((b, 3), dtype=np.bool_) if missing is None else np.asarray(missing)
        if miss.shape != (b, 3):
            raise DimensionError(f"missing: expected shape ({b}, 3), got {miss.shape}")
        voter = self._voter
        # the voter's checks of its words and flags (the same errors as MajorityVoter.vote)
        w = voter._check_words(words.reshape(b * n, 3)).reshape(b, n, 3)
        miss = np.ascontiguousarray(as_flags(miss, "missing", ndim=2, last=3))
        report = self._run(b, w, miss)
        voter.frame += 1
        return report

    def _run(self, rows: int, w: IntArray, miss: BoolArray) -> NodeReport:
        """The compiled step on runs ``0..rows-1`` (all of them, or none to load it)."""
        b, n, voter, ev = self.batch, self.n_words, self._voter, self._events
        frame = np.empty((b, n + 1), dtype=np.int64)
        flagged, viso = np.empty((b, 3), dtype=np.bool_), np.empty((b, 3), dtype=np.bool_)
        status = np.empty(b, dtype=np.int64)
        # the voters, the rounding, eq. 16-18's L, the event count and the status word: one
        # compiled step (triplex.system._node_kernels)
        node_step(
            0, rows, w, miss, float(voter.threshold), voter.persistence, voter.frame,
            voter.isolated, voter.isolated_at, voter.by_omission, voter.counts, voter.om_counts,
            voter.undecided, voter.failed, voter.hold, self._iso, ev.count, ev.since,
            ev.previous, ev.tripped, ev.window, ev.config.events, ev.config.enabled, frame,
            flagged, viso, status,
        )  # fmt: skip
        return NodeReport(frame=frame, flagged=flagged, isolated=viso, status=status)
