"""Compiled steps of the fault injector's ports (:class:`faults.inject.FaultInjector`).

:class:`~faults.inject.FaultInjector` lays a batch's faults out as a **table** of plain arrays
(``n`` faults, ``B`` runs), in the order the faults were given:

- ``kind`` ``(n,)`` int64: the fault's kind code, one per (plane, kind) (:data:`KIND_CODE`);
- ``channel`` ``(n,)`` int64: its channel, 0-based;
- ``at``, ``until`` ``(n, B)`` float64: onset and end (s; ``inf``: never, or permanent);
- ``burst`` ``(n,)`` bool: a burst fault; ``every``, ``width`` ``(n, B)`` float64 its period and
  burst width (s; 0.0 in the rows of faults without bursts, never read);
- ``params`` ``(n, N_PARAMS, B)`` float64: the kind's parameters in the order of
  :data:`faults.model.KINDS` (e.g. ``intermittent``: size, period, duty), 0.0 beyond them.

``FaultInjector.table`` is the tuple ``(kind, channel, at, until, burst, every, width, params)``
in this order, the leading arguments of every step below after ``lo, hi, t``. The state is what
the ``stuck`` faults remember, updated in place:

- ``held`` ``(n, B)`` float64: a stuck sensor's reading at its onset;
- ``held_words`` ``(n, B, W)`` float64: a stuck processor's words at its onset, ``W`` words per
  processor (:meth:`~faults.inject.FaultInjector.prepare_words` sizes it);
- ``caught`` ``(n, B)`` bool: the stuck fault has been active (its value is frozen).

Every step processes the rows (runs) ``lo..hi-1``; ``t`` (s, float) is the frame's time;
``channels`` ``(m,)`` int64 are the channel indices (0-based) of the columns the port is given
(``(0, 1, 2)`` in the batched engine, ``(c,)`` in channel ``c``'s process): a fault of channel
``ch`` acts on the first column ``j`` with ``channels[j] == ch``, a fault of a channel not in
``channels`` is skipped. The faults act in the order given, each on the values the ones before
it left. Outputs are preallocated by the caller:

- :func:`sensor_step` ``(lo, hi, t, kind, channel, at, until, burst, every, width, params,
  held, caught, readings, noise, has_noise, channels, out) -> int``: ``readings``, ``noise``,
  ``out`` ``(B, M)`` float64 (``out`` may be ``readings``: in place, as every step's input
  and output may be); returns -1, or without
  ``has_noise`` the index of the first ``noise`` fault met (the faults before it applied).
- :func:`asymmetric_step` ``(lo, hi, t, kind, channel, at, until, burst, every, width, params,
  top, words, channels, out)``: ``words``, ``out`` ``(B, M, 3)`` int64, ``top`` the largest
  word (``2**bits - 1``).
- :func:`controller_step` ``(lo, hi, t, kind, channel, at, until, burst, every, width, params,
  top, held_words, caught, words, channels, out)``: ``words``, ``out`` ``(B, W, M)`` int64.
- :func:`compute_step` ``(lo, hi, t, kind, channel, at, until, burst, every, width, params,
  gains, ref, channels, out)``: ``gains``, ``out`` ``(B, K, M)`` float64, ``ref`` ``(K,)``
  float64 the design gains' magnitudes.
- :func:`omitting_step`, :func:`silent_step`, :func:`garbled_step` ``(lo, hi, t, kind,
  channel, at, until, burst, every, width, channels, out)``: ``out`` ``(B, M)`` bool, set.
- :func:`actuator_step` ``(lo, hi, t, kind, channel, at, until, burst, every, width, params,
  hardover, drift_rate, loss_of_command, open_coil, loss_of_supply)``: each ``(B, 3)``
  (int64, float64, bool, bool, bool), set.

Floating point as the numpy expressions they replace, in the same order of operations (no
fastmath): the same bits for every run, alone or in any batch. :func:`warm_up` loads them all.
"""

from __future__ import annotations

import numba
import numpy as np

from .model import BURST_TOLERANCE, KINDS

__all__ = [
    "KIND_CODE",
    "N_PARAMS",
    "active_rows",
    "actuator_step",
    "asymmetric_step",
    "compute_step",
    "controller_step",
    "garbled_step",
    "omitting_step",
    "sensor_step",
    "silent_step",
    "warm_up",
]

SENSOR_BIAS = 0
SENSOR_ZERO = 1
SENSOR_STUCK = 2
SENSOR_DRIFT = 3
SENSOR_NOISE = 4
SENSOR_INTERMITTENT = 5
SENSOR_ASYMMETRIC = 6
CONTROLLER_OFFSET = 7
CONTROLLER_STUCK = 8
CONTROLLER_BITFLIP = 9
CONTROLLER_OMISSION = 10
CONTROLLER_COMPUTE = 11
ACTUATOR_HARDOVER = 12
ACTUATOR_DRIFT = 13
ACTUATOR_LOSS_OF_COMMAND = 14
ACTUATOR_OPEN_COIL = 15
ACTUATOR_LOSS_OF_SUPPLY = 16
CHANNEL_KILL = 17
CHANNEL_HANG = 18
CHANNEL_GARBLE = 19

KIND_CODE: dict[tuple[str, str], int] = {
    (plane, kind): code
    for code, (plane, kind) in enumerate(
        (plane, kind) for plane, kinds in KINDS.items() for kind in kinds
    )
}
"""``(plane, kind) -> code``: the kinds of :data:`faults.model.KINDS` numbered in their order
(the constants above; ``tests/test_inject_step.py`` checks they agree)."""

N_PARAMS = max(len(specs) for kinds in KINDS.values() for specs in kinds.values())
"""Parameters per fault in the table (the most any kind has)."""

TOL = BURST_TOLERANCE

A = np.ndarray


@numba.njit(cache=True, nogil=True)
def _active(t: float, at: float, until: float, burst: bool, every: float, width: float) -> bool:
    """Fault present at ``t`` in one run: ``at <= t < until`` and, for a burst fault, within a
    burst: ``since - n every < width - tol`` with ``since = t - at``, ``n = floor(since / every
    + tol)`` (:class:`~faults.model.Fault`)."""
    on = t >= at and t < until
    if burst and on:
        since = t - at
        n = np.floor(since / every + TOL)
        on = since - n * every < width - TOL
    return on


@numba.njit(cache=True, nogil=True)
def _column(ch: int, channels: A) -> int:
    """The first column of ``channels`` that is channel ``ch``, or -1."""
    for j in range(channels.shape[0]):
        if channels[j] == ch:
            return j
    return -1


@numba.njit(cache=True, nogil=True)
def _copy_rows(lo: int, hi: int, a: A, out: A) -> None:
    """``out[lo:hi] = a[lo:hi]`` (C-contiguous arrays of one shape), nothing if they are the
    same array (a step called in place)."""
    if a.ctypes.data == out.ctypes.data:
        return
    n = 1
    for d in range(1, out.ndim):
        n *= out.shape[d]
    af = a.reshape(-1)
    of = out.reshape(-1)
    for q in range(lo * n, hi * n):
        of[q] = af[q]


@numba.njit(cache=True, nogil=True)
def active_rows(t: float, at: A, until: A, burst: bool, every: A, width: A, out: A) -> None:
    """``out`` ``(B,)`` bool: the runs in which one fault (its rows ``at``, ``until``,
    ``every``, ``width`` ``(B,)``) is present at ``t``."""
    for b in range(out.shape[0]):
        out[b] = _active(t, at[b], until[b], burst, every[b], width[b])


@numba.njit(cache=True, nogil=True)
def sensor_step(
    lo: int, hi: int, t: float,
    kind: A, channel: A, at: A, until: A, burst: A, every: A, width: A, params: A,  # the table
    held: A,  # (n, B) float64, in place: a stuck sensor's reading at onset
    caught: A,  # (n, B) bool, in place
    readings: A,  # (B, M) float64
    noise: A,  # (B, M) float64: standard normal draws (read only by the noise kind)
    has_noise: bool,  # False: no draws given (noise is not read)
    channels: A,  # (m,) int64
    out: A,  # (B, M) float64 out (may be readings: in place)
) -> int:  # fmt: skip
    """The sensor faults at ``t`` on the readings (m) before the ADC: ``bias`` ``x + size``,
    ``zero`` 0, ``stuck`` the reading at onset, ``drift`` ``x + rate (t - at)``, ``noise``
    ``x + std noise``, ``intermittent`` ``x + size`` while ``mod(t - at, period) / period <
    duty``. Returns -1, or (no ``has_noise``) the index of the first ``noise`` fault met, the
    faults before it applied."""
    _copy_rows(lo, hi, readings, out)
    for i in range(kind.shape[0]):
        k = kind[i]
        if k > SENSOR_INTERMITTENT:
            continue  # asymmetric (on the words: asymmetric_step) or another plane
        c = _column(channel[i], channels)
        if c < 0:
            continue
        if k == SENSOR_NOISE and not has_noise:
            return i
        for b in range(lo, hi):
            if not _active(t, at[i, b], until[i, b], burst[i], every[i, b], width[i, b]):
                continue
            x = out[b, c]
            if k == SENSOR_BIAS:
                x = x + params[i, 0, b]
            elif k == SENSOR_ZERO:
                x = 0.0
            elif k == SENSOR_STUCK:
                if not caught[i, b]:
                    held[i, b] = x
                    caught[i, b] = True
                x = held[i, b]
            elif k == SENSOR_DRIFT:
                x = x + params[i, 0, b] * (t - at[i, b])
            elif k == SENSOR_NOISE:
                x = x + params[i, 0, b] * noise[b, c]
            else:  # intermittent: size, period, duty
                period = params[i, 1, b]
                phase = np.mod(t - at[i, b], period) / period
                if phase < params[i, 2, b]:
                    x = x + params[i, 0, b]
            out[b, c] = x
    return -1


@numba.njit(cache=True, nogil=True)
def asymmetric_step(
    lo: int, hi: int, t: float,
    kind: A, channel: A, at: A, until: A, burst: A, every: A, width: A, params: A,  # the table
    top: int,  # the largest word, 2**bits - 1
    words: A,  # (B, M, 3) int64: the sensor words each channel sends to receivers 1-3
    channels: A,  # (m,) int64
    out: A,  # (B, M, 3) int64 out (may be words: in place)
) -> None:  # fmt: skip
    """The ``asymmetric`` sensor faults at ``t`` on the sensor words a channel sends to
    receivers 1-3: ``to1..to3`` LSB added, saturating at 0 and ``top``."""
    _copy_rows(lo, hi, words, out)
    for i in range(kind.shape[0]):
        if kind[i] != SENSOR_ASYMMETRIC:
            continue
        c = _column(channel[i], channels)
        if c < 0:
            continue
        for b in range(lo, hi):
            if _active(t, at[i, b], until[i, b], burst[i], every[i, b], width[i, b]):
                for r in range(3):
                    w = out[b, c, r] + np.int64(params[i, r, b])
                    out[b, c, r] = min(max(w, 0), top)


@numba.njit(cache=True, nogil=True)
def controller_step(
    lo: int, hi: int, t: float,
    kind: A, channel: A, at: A, until: A, burst: A, every: A, width: A, params: A,  # the table
    top: int,  # the largest word, 2**bits - 1
    held_words: A,  # (n, B, W) float64, in place: a stuck processor's words at onset
    caught: A,  # (n, B) bool, in place
    words: A,  # (B, W, M) int64: the gain words each processor sends
    channels: A,  # (m,) int64
    out: A,  # (B, W, M) int64 out (may be words: in place)
) -> None:  # fmt: skip
    """The controller faults at ``t`` on every gain word a processor sends: ``offset``
    ``size`` LSB added (saturating at 0 and ``top``), ``stuck`` the words at onset,
    ``bitflip`` bit ``bit`` inverted, ``omission`` 0 (``compute`` acts before the words are
    formed: compute_step)."""
    n_words = out.shape[1]
    _copy_rows(lo, hi, words, out)
    for i in range(kind.shape[0]):
        k = kind[i]
        if k < CONTROLLER_OFFSET or k > CONTROLLER_OMISSION:
            continue
        c = _column(channel[i], channels)
        if c < 0:
            continue
        for b in range(lo, hi):
            if not _active(t, at[i, b], until[i, b], burst[i], every[i, b], width[i, b]):
                continue
            if k == CONTROLLER_OFFSET:
                size = np.int64(params[i, 0, b])
                for w in range(n_words):
                    out[b, w, c] = min(max(out[b, w, c] + size, 0), top)
            elif k == CONTROLLER_STUCK:
                if not caught[i, b]:
                    for w in range(n_words):
                        held_words[i, b, w] = np.float64(out[b, w, c])
                    caught[i, b] = True
                for w in range(n_words):
                    out[b, w, c] = np.int64(held_words[i, b, w])
            elif k == CONTROLLER_BITFLIP:
                mask = np.int64(1) << np.int64(params[i, 0, b])
                for w in range(n_words):
                    out[b, w, c] = out[b, w, c] ^ mask
            else:  # omission
                for w in range(n_words):
                    out[b, w, c] = 0


@numba.njit(cache=True, nogil=True)
def compute_step(
    lo: int, hi: int, t: float,
    kind: A, channel: A, at: A, until: A, burst: A, every: A, width: A, params: A,  # the table
    gains: A,  # (B, K, M) float64: the gains each processor's identification computed
    ref: A,  # (K,) float64: the design gains' magnitudes
    channels: A,  # (m,) int64
    out: A,  # (B, K, M) float64 out (may be gains: in place)
) -> None:  # fmt: skip
    """The ``compute`` faults at ``t`` on the gains a processor's identification computed:
    every gain ``g`` becomes ``g + size |g_design|``."""
    _copy_rows(lo, hi, gains, out)
    for i in range(kind.shape[0]):
        if kind[i] != CONTROLLER_COMPUTE:
            continue
        c = _column(channel[i], channels)
        if c < 0:
            continue
        for b in range(lo, hi):
            if _active(t, at[i, b], until[i, b], burst[i], every[i, b], width[i, b]):
                size = params[i, 0, b]
                for q in range(out.shape[1]):
                    out[b, q, c] = out[b, q, c] + size * ref[q]


@numba.njit(cache=True, nogil=True)
def _mask(
    lo: int, hi: int, t: float, code_a: int, code_b: int, onset_only: bool,
    kind: A, channel: A, at: A, until: A, burst: A, every: A, width: A, channels: A, out: A,
) -> None:  # fmt: skip
    """``out`` ``(B, M)`` bool: the columns a fault of kind ``code_a`` or ``code_b`` acts on at
    ``t`` (from its onset on, with ``onset_only``)."""
    for b in range(lo, hi):
        for j in range(out.shape[1]):
            out[b, j] = False
    for i in range(kind.shape[0]):
        if kind[i] != code_a and kind[i] != code_b:
            continue
        c = _column(channel[i], channels)
        if c < 0:
            continue
        for b in range(lo, hi):
            if onset_only:
                on = t >= at[i, b]
            else:
                on = _active(t, at[i, b], until[i, b], burst[i], every[i, b], width[i, b])
            out[b, c] = out[b, c] or on


@numba.njit(cache=True, nogil=True)
def omitting_step(
    lo: int, hi: int, t: float,
    kind: A, channel: A, at: A, until: A, burst: A, every: A, width: A,  # the table
    channels: A,  # (m,) int64
    out: A,  # (B, M) bool out
) -> None:  # fmt: skip
    """Processors whose controller ``omission`` is active at ``t``."""
    _mask(lo, hi, t, CONTROLLER_OMISSION, CONTROLLER_OMISSION, False,
          kind, channel, at, until, burst, every, width, channels, out)  # fmt: skip


@numba.njit(cache=True, nogil=True)
def silent_step(
    lo: int, hi: int, t: float,
    kind: A, channel: A, at: A, until: A, burst: A, every: A, width: A,  # the table
    channels: A,  # (m,) int64
    out: A,  # (B, M) bool out
) -> None:  # fmt: skip
    """Channels down at ``t``: a ``kill`` or ``hang`` begun (``t >= at``)."""
    _mask(lo, hi, t, CHANNEL_KILL, CHANNEL_HANG, True,
          kind, channel, at, until, burst, every, width, channels, out)  # fmt: skip


@numba.njit(cache=True, nogil=True)
def garbled_step(
    lo: int, hi: int, t: float,
    kind: A, channel: A, at: A, until: A, burst: A, every: A, width: A,  # the table
    channels: A,  # (m,) int64
    out: A,  # (B, M) bool out
) -> None:  # fmt: skip
    """Channels whose frames a ``garble`` fault garbles at ``t``."""
    _mask(lo, hi, t, CHANNEL_GARBLE, CHANNEL_GARBLE, False,
          kind, channel, at, until, burst, every, width, channels, out)  # fmt: skip


@numba.njit(cache=True, nogil=True)
def actuator_step(
    lo: int, hi: int, t: float,
    kind: A, channel: A, at: A, until: A, burst: A, every: A, width: A, params: A,  # the table
    hardover: A,  # (B, 3) int64 out: the polarity of the last active hardover, else 0
    drift_rate: A,  # (B, 3) float64 out: the active drifts' rates summed (mA/s)
    loss_of_command: A,  # (B, 3) bool out
    open_coil: A,  # (B, 3) bool out
    loss_of_supply: A,  # (B, 3) bool out
) -> None:  # fmt: skip
    """The servo lanes' faults at ``t`` (the fields of the servovalve's ``LaneFaults``)."""
    h, d = hardover.reshape(-1), drift_rate.reshape(-1)
    lc, oc, ls = loss_of_command.reshape(-1), open_coil.reshape(-1), loss_of_supply.reshape(-1)
    for q in range(3 * lo, 3 * hi):
        h[q] = 0
        d[q] = 0.0
        lc[q] = False
        oc[q] = False
        ls[q] = False
    for i in range(kind.shape[0]):
        k = kind[i]
        if k < ACTUATOR_HARDOVER or k > ACTUATOR_LOSS_OF_SUPPLY:
            continue
        c = channel[i]
        for b in range(lo, hi):
            if not _active(t, at[i, b], until[i, b], burst[i], every[i, b], width[i, b]):
                continue
            if k == ACTUATOR_HARDOVER:
                hardover[b, c] = np.int64(params[i, 0, b])
            elif k == ACTUATOR_DRIFT:
                drift_rate[b, c] = drift_rate[b, c] + params[i, 0, b]
            elif k == ACTUATOR_LOSS_OF_COMMAND:
                loss_of_command[b, c] = True
            elif k == ACTUATOR_OPEN_COIL:
                open_coil[b, c] = True
            else:
                loss_of_supply[b, c] = True


_warmed = False


def warm_up() -> None:
    """Load (or compile) every step once in this process, on tiny inputs of the types the
    injector passes (the same specialisations), so that none is compiled in a frame."""
    global _warmed
    if _warmed:
        return
    i1, f11, f1p1 = np.zeros(1, np.int64), np.zeros((1, 1)), np.zeros((1, N_PARAMS, 1))
    b1 = np.zeros(1, np.bool_)
    tab = (i1, i1, f11, f11, b1, f11, f11)
    ch, bb = np.zeros(1, np.int64), np.zeros((1, 1), np.bool_)
    f1 = np.zeros(1)
    active_rows(0.0, f1, f1, False, f1, f1, np.zeros(1, np.bool_))
    sensor_step(0, 1, 0.0, *tab, f1p1, f11.copy(), bb.copy(), f11, f11, True, ch, f11.copy())
    i113 = np.zeros((1, 1, 3), np.int64)
    asymmetric_step(0, 1, 0.0, *tab, f1p1, 4095, i113, ch, i113.copy())
    i111 = np.zeros((1, 1, 1), np.int64)
    controller_step(0, 1, 0.0, *tab, f1p1, 4095, np.zeros((1, 1, 1)), bb.copy(), i111, ch,
                    i111.copy())  # fmt: skip
    f111 = np.zeros((1, 1, 1))
    compute_step(0, 1, 0.0, *tab, f1p1, f111, np.zeros(1), ch, f111.copy())
    for step in (omitting_step, silent_step, garbled_step):
        step(0, 1, 0.0, *tab, ch, bb.copy())
    i13, f13, b13 = np.zeros((1, 3), np.int64), np.zeros((1, 3)), np.zeros((1, 3), np.bool_)
    actuator_step(0, 1, 0.0, *tab, f1p1, i13, f13, b13, b13.copy(), b13.copy())
    _warmed = True
