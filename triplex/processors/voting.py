"""The majority-voting node of plane 2 (paper section 7.b, fig. 14).

Three processors send their value of a controller parameter (an HDC gain) as 12-bit words; the
voting node compares them with the parity equations (eq. 12-14), flags magnitudes above a
threshold (eq. 15 with ``|P|``), isolates with the corrected Boolean logic (eq. 16-18, see
:mod:`triplex.processors.parity`) and sends one selected word to all three channels.

Behaviour (at least that of the Lockheed Martin triplex signal monitor requirements TSM-001..004,
``hbourbouh/lm_challenges``, ``FRET_CoCoSim/0_triplex``), per run of the batch:

- three channels in service, no miscompare: the output is the mid value (TSM-002);
- a *miscompare* is exactly one channel disagreeing with the other two beyond the threshold (one
  ``L`` true). Persisting for ``persistence`` consecutive frames it isolates that channel, and the
  isolation latches (TSM-001). While it is being confirmed the output stays the mid value, which
  a single bad channel cannot move outside the two good ones;
- one channel isolated: the output is the mean of the other two (TSM-003); while a new
  miscompare is being confirmed (the remaining two disagree beyond the threshold) the output holds
  its last value (TSM-004);
- the node can no longer decide when all three flags are set (no two channels agree) or when the
  last two disagree: the output holds the last vouched value and ``valid`` is False. If that lasts
  ``persistence`` frames the node latches :attr:`VoterStatus.FAILED`: it never again outputs a
  value it cannot vouch for (fail-safe), and says so. With two channels left a miscompare
  blames neither: comparison alone cannot say which of two is wrong;
- an *omission* (a word that did not arrive: ``missing``) announces itself: the word is left out
  of every comparison, so it never counts as a disagreement against the channels that still
  send, and a word missing for ``persistence`` frames isolates its channel (``by_omission``).
  While it is being confirmed the output is the mean of the two words that arrived (if they
  agree). After two isolations, the last channel runs alone (:attr:`VoterStatus.SIMPLEX`,
  valid): one of the two isolations at least was an omission, which a comparison cannot fake
  (the paper's scheme would compare the last sender against two ``0x000`` words and isolate it);
- ``force`` isolates channels at once: the voting node isolates a processor on all of its words
  when one of them isolated it (the processor is faulty, not one word), so two words never vote
  with different channels in service.

Thresholds count in LSB (integer words), not in floats: a check on quantised data in absolute
floats trips on healthy channels (see ``notes/glr.md``, PX4's stale-data check).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import (
    BoolArray,
    FloatArray,
    IntArray,
    as_flags,
    as_words,
    check_int,
    check_positive,
)
from triplex.errors import DimensionError
from triplex.processors._voting_kernels import vote_step

__all__ = ["MajorityVoter", "VoteResult", "VoterStatus"]


class VoterStatus(IntEnum):
    """What the voting node can vouch for, per run."""

    NOMINAL = 0
    """Three channels in service and no miscompare: output is the mid value."""
    CONFIRMING = 1
    """Three channels, one miscompares and is being confirmed: output is still the mid value."""
    DEGRADED = 2
    """One channel isolated, the other two agree: output is their mean."""
    SIMPLEX = 3
    """Two channels isolated, at least one by its own omission: the last one runs alone, its
    word is the output, ``valid`` is True."""
    HOLDING = 4
    """The node cannot decide (all three flags, or the last two disagree, or omissions are being
    confirmed and fewer than two words arrived): output holds the last vouched value, ``valid``
    is False. Clears if the disagreement goes away within ``persistence`` frames."""
    FAILED = 5
    """The node could not decide for ``persistence`` frames: latched, output frozen at the last
    vouched value, ``valid`` False for good."""


@dataclass(frozen=True)
class VoteResult:
    """One frame of the voting node, per run.

    ``output`` (B,) is the selected value in word units (a float: the mean of two words may be a
    half LSB); the same value goes to all three channels. ``isolated`` (B, 3) latches.
    ``flags`` (B, 3) are the parity flags of eq. 15 for pairs (1,2), (2,3), (3,1) (of the words
    that arrived); ``omitted`` (B, 3) the words missing in this frame; ``by_omission`` (B, 3)
    latched: isolated because its word stopped, not by a comparison.
    """

    output: FloatArray
    isolated: BoolArray
    status: IntArray
    valid: BoolArray
    flags: BoolArray
    isolated_at: IntArray
    omitted: BoolArray
    by_omission: BoolArray


class MajorityVoter:
    """A stateful majority-voting node over 12-bit words, batched over runs.

    ``threshold`` is in LSB (a pair disagrees when ``|Yi - Yj| > threshold``), ``persistence`` the
    number of consecutive frames a miscompare must last to isolate. The state is plain arrays
    (``isolated``, ``counts``, ``hold``, ...), sized on the first :meth:`vote`. Before any value
    has been vouched for, the held value is the mid-scale word ``2**(bits-1)`` (the value 0.0).

    >>> v = MajorityVoter(threshold=8, persistence=2)
    >>> r = v.vote([[2048, 2050, 2600]])
    >>> r.output.tolist(), r.isolated.tolist(), VoterStatus(int(r.status[0])).name
    ([2050.0], [[False, False, False]], 'CONFIRMING')
    >>> r = v.vote([[2048, 2050, 2600]])
    >>> r.output.tolist(), r.isolated.tolist(), VoterStatus(int(r.status[0])).name
    ([2049.0], [[False, False, True]], 'DEGRADED')
    """

    def __init__(self, threshold: float, persistence: int = 3, *, bits: int = 12) -> None:
        self.threshold = check_positive(threshold, "threshold")
        self.persistence = check_int(persistence, "persistence", 1)
        self.bits = check_int(bits, "bits", 1, 16)
        self._batch: int | None = None
        self.frame = 0

    # -- state -------------------------------------------------------------------------------
    def reset(self, mask: ArrayLike | None = None) -> None:
        """Forget all state (``mask=None``: the next :meth:`vote` starts a fresh node, any batch
        size), or only the runs where the boolean ``mask`` (B,) is true: their isolations,
        counts and held value are cleared (the frame count goes on)."""
        if mask is None or self._batch is None:
            self._batch = None
            self.frame = 0
            return
        m = as_flags(mask, "mask", ndim=1)
        if m.shape[0] != self._batch:
            raise DimensionError(f"mask: expected shape ({self._batch},), got {m.shape}")
        self.isolated[m] = False
        self.isolated_at[m] = -1
        self.by_omission[m] = False
        self.counts[m] = 0
        self.om_counts[m] = 0
        self.undecided[m] = 0
        self.failed[m] = False
        self.hold[m] = float(2 ** (self.bits - 1))

    def _init_state(self, batch: int) -> None:
        self._batch = batch
        self.isolated = np.zeros((batch, 3), dtype=np.bool_)
        self.isolated_at = np.full((batch, 3), -1, dtype=np.int64)
        self.by_omission = np.zeros((batch, 3), dtype=np.bool_)
        self.counts = np.zeros((batch, 3), dtype=np.int64)
        self.om_counts = np.zeros((batch, 3), dtype=np.int64)
        self.undecided = np.zeros(batch, dtype=np.int64)
        self.failed = np.zeros(batch, dtype=np.bool_)
        self.hold = np.full(batch, float(2 ** (self.bits - 1)))

    def _check_words(self, words: ArrayLike) -> IntArray:
        wi = as_words(words, "words", self.bits, ndim=2, last=3)
        if self._batch is not None and wi.shape[0] != self._batch:
            raise DimensionError(
                f"words: expected batch size {self._batch} (as in the first frame), "
                f"got shape {wi.shape}; call reset() to start a new batch"
            )
        return wi

    # -- step --------------------------------------------------------------------------------
    def vote(
        self, words: ArrayLike, missing: ArrayLike | None = None, force: ArrayLike | None = None
    ) -> VoteResult:
        """Vote one frame of words ``(B, 3)`` and return the selected value and status.

        ``missing`` (B, 3): words that did not arrive (their value is ignored); ``force``
        (B, 3): channels to isolate now (see the module docstring).

        ``words`` are integers in ``0..2**bits-1`` for at least one run: an integer array or a
        float array of whole numbers (:func:`triplex._arrays.as_words`, as
        :meth:`triplex.Quantizer.decode`); 2.5 or an out-of-range word is a
        :class:`~triplex.errors.ConfigError`, NaN a :class:`~triplex.errors.NonFiniteError`,
        a bool, complex, object or string array a :class:`DimensionError`. ``missing`` and
        ``force`` are booleans (or exactly 0 and 1; 0.5 or NaN is a
        :class:`~triplex.errors.ConfigError`). Every input is
        checked before anything changes: a refused frame leaves the node as it was.
        """
        w = self._check_words(words)
        b = w.shape[0]
        miss, frc = (
            np.zeros((b, 3), dtype=np.bool_) if a is None else as_flags(a, name, ndim=2, last=3)
            for a, name in ((missing, "missing"), (force, "force"))
        )
        for a, name in ((miss, "missing"), (frc, "force")):
            if a.shape[0] != b:
                raise DimensionError(f"{name}: expected shape ({b}, 3), got {a.shape}")
        if self._batch is None:
            self._init_state(b)
        out, status = np.empty(b), np.empty(b, dtype=np.int64)
        vouched, flags = np.empty(b, dtype=np.bool_), np.empty((b, 3), dtype=np.bool_)
        # eq. 12-18, row by row in a compiled kernel (triplex.processors._voting_kernels)
        vote_step(
            np.ascontiguousarray(w), miss, frc, float(self.threshold), self.persistence,
            self.frame, self.isolated, self.isolated_at, self.by_omission, self.counts,
            self.om_counts, self.undecided, self.failed, self.hold, out, status, vouched, flags,
        )  # fmt: skip
        self.frame += 1
        return VoteResult(
            output=out.astype(np.float64),
            isolated=self.isolated.copy(),
            status=status,
            valid=vouched,
            flags=flags,
            isolated_at=self.isolated_at.copy(),
            omitted=miss.copy(),
            by_omission=self.by_omission.copy(),
        )
