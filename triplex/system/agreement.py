"""Agreement on the sensor words with signed messages: SM(1) of Lamport, Shostak and Pease.

Each channel sends its sensor word to the three receivers (:meth:`Channel.sense
<triplex.system.channel.Channel.sense>`); a Byzantine sender (the ``asymmetric`` fault: a
faulty sensor interface) sends each receiver a different word. With oral messages, three
channels cannot agree despite one such sender (four are needed); with **signed** messages,
three suffice for one (Lamport, Shostak and Pease 1982, "The Byzantine Generals Problem",
algorithm SM(1)):

1. every sender signs its word: an authentication code over (sender, frame index, word) that
   no other channel can forge (:func:`sign`; in the process engine it travels in the
   ``SENSOR`` frame);
2. every receiver relays, signed by the sender, each word it received (one more exchange per
   frame: the ``RELAY`` phase of :mod:`triplex.system.processes`; in the batched engine the
   copy of what the other receivers got);
3. every receiver then holds, for each sender, the copies addressed to each receiver that
   reached it (its own directly, the others relayed) with a valid code. Copies that differ are
   proof that the sender signed two words for one frame: the sender is faulty (a relay
   cannot forge the sender's code, so a faulty relay can only drop a copy).

:func:`agree` makes every receiver's decision from those copies alone: with one faulty channel
at most, the healthy receivers hold the same copies, so they take the **same value** (the copies'
median, deterministic) and reach the **same verdict** (``proven``) on the sender **in the same
frame**, whatever the sender sent to whom. The sensor monitor then isolates a proven sender as a
sensor failing its own check (:class:`~triplex.sensors.monitor.SensorMonitor`, ``proven``): its
words cannot be trusted any more, even those that happen to agree.

What it does not settle: a sender that sends the **same** wrong word to everyone is no
Byzantine fault, it is a sensor fault, for the monitor to locate; two faulty channels at once
(a Byzantine sender and a relay that drops copies) are outside SM(1)'s one-fault guarantee.

Model of the code: :func:`sign` is a 24-bit keyed CRC-32 over (key, sender, frame index, word),
carried as two 12-bit words beside the word. It detects any corruption of the word or its
attribution to another sender or frame; unforgeability is the signature's assumption (in
hardware a public-key signature gives it), and no fault kind of :mod:`faults` forges one.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from triplex._arrays import BoolArray, IntArray
from triplex.system._agreement_kernels import agree_groups, relay_copies
from triplex.system.words import OMITTED, crc32_rows

__all__ = ["SIGNED_WIDTH", "Agreement", "agree", "relayed_copies", "sign", "verify"]

SIGNED_WIDTH = 3
"""Words of one signed sensor word on a link: the word, then its 24-bit code (high, low)."""

_KEYS = (0x5EED_0001, 0x5EED_0002, 0x5EED_0003)
"""Each channel's signing key (the model's; a channel signs with its own only)."""


def _code(sender: int, k: int, words: IntArray) -> IntArray:
    """The 24-bit authentication code of ``words`` (B,) signed by ``sender`` at frame ``k``."""
    w = np.ascontiguousarray(np.asarray(words, dtype="<u2").reshape(-1, 1)).view(np.uint8)
    prefix = np.array([_KEYS[sender], sender, k & 0xFFFFFFFF], dtype="<u4").tobytes()
    return np.asarray(crc32_rows(w, prefix), dtype=np.int64) & 0xFFFFFF


def sign(sender: int, k: int, words: IntArray) -> IntArray:
    """``words`` (B,) as signed words ``(B, 3)``: the word and its code's high and low 12 bits.

    >>> s = sign(0, 7, np.array([2048]))
    >>> bool(verify(0, 7, s)[0]), bool(verify(1, 7, s)[0]), bool(verify(0, 8, s)[0])
    (True, False, False)
    """
    code = _code(sender, k, words)
    w = np.asarray(words, dtype=np.int64).reshape(-1)
    return np.stack([w, code >> 12, code & 0xFFF], axis=1)


def verify(sender: int, k: int, signed: IntArray) -> BoolArray:
    """Signed words ``(B, 3)`` whose code is ``sender``'s at frame ``k`` (B,)."""
    s = np.asarray(signed, dtype=np.int64)
    code = (s[:, 1] << 12) | s[:, 2]
    return np.asarray(_code(sender, k, s[:, 0]) == code, dtype=np.bool_)


class Agreement(NamedTuple):
    """What each receiver takes of each sender after SM(1) (arrays ``(B, n, 3)``: run,
    receiver, sender)."""

    words: IntArray
    """The agreed word (``OMITTED`` if no valid copy reached the receiver)."""
    proven: BoolArray
    """The receiver holds two valid copies that differ: the sender signed two words."""
    arrived: BoolArray
    """At least one valid copy reached the receiver."""


def relayed_copies(received: IntArray, omitted: BoolArray) -> tuple[IntArray, BoolArray]:
    """The copies every receiver holds in the batched engine: ``received`` ``(B, 3, 3)``
    (receiver, sender) and ``omitted`` ``(B, 3)`` (channels whose frames did not arrive this
    frame: down or garbled). Returns ``copies`` ``(B, 3, 3, 3)`` (receiver, sender,
    addressee) and ``valid`` alike: receiver ``i`` holds the copy addressed to ``a`` if the
    sender's frame arrived and, for ``a != i``, ``a``'s relay did."""
    r = np.ascontiguousarray(received, dtype=np.int64)
    b = r.shape[0]
    copies = np.empty((b, 3, 3, 3), dtype=np.int64)
    valid = np.empty((b, 3, 3, 3), dtype=np.bool_)
    relay_copies(r, np.ascontiguousarray(omitted, dtype=np.bool_), copies, valid)
    return copies, valid


def agree(copies: IntArray, valid: BoolArray) -> Agreement:
    """SM(1)'s decision of every receiver from the copies it holds.

    ``copies`` ``(B, n, 3, 3)``: receiver ``i``'s copy of sender ``s``'s word addressed to
    receiver ``a``; ``valid`` alike: the copy reached it with a valid code. A receiver takes the
    value all its valid copies share; if they differ, the sender is ``proven`` faulty and the
    receiver takes their median (the lower of two): a function of the copies alone, so two
    receivers holding the same copies take the same word. Compiled
    (:func:`~triplex.system._agreement_kernels.agree_groups`).

    >>> c = np.array([2048, 2048, 2054])  # sender 0 sent receiver 3 six LSB more
    >>> copies = np.broadcast_to(c, (1, 3, 3, 3)).copy()
    >>> r = agree(copies, np.ones((1, 3, 3, 3), dtype=bool))
    >>> r.words[0, :, 0].tolist(), r.proven[0, :, 0].tolist()
    ([2048, 2048, 2048], [True, True, True])
    """
    w = np.ascontiguousarray(copies, dtype=np.int64)
    ok = np.empty(w.shape, dtype=np.bool_)  # writable and C-contiguous: one specialisation
    ok[...] = valid
    shape = w.shape[:-1]
    words = np.empty(shape, dtype=np.int64)
    proven = np.empty(shape, dtype=np.bool_)
    arrived = np.empty(shape, dtype=np.bool_)
    agree_groups(w.reshape(-1, 3), ok.reshape(-1, 3), OMITTED, words.reshape(-1),
                 proven.reshape(-1), arrived.reshape(-1))  # fmt: skip
    return Agreement(words=words, proven=proven, arrived=arrived)
