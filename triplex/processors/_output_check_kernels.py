"""Compiled steps of :class:`~triplex.processors.output_check.GainOutputCheck` (numba): the
fail-silent processor's three checks of its gain words, row by row over a row range, the state
arrays (the class's attributes) updated in place; what the class calls and what a compiled frame
kernel calls.

The read-back is integer words and counters only, the same bits as the numpy expressions it
replaced (``tests/test_output_check.py`` runs both on random streams). The plausibility ratios
do numpy's floating-point operations in numpy's order, its complex products and ``abs`` fused as
its SIMD loops are on x86-64-v3 (:func:`triplex._kernels.cmul`, :func:`~triplex._kernels.cdiv`,
:func:`~triplex._kernels.cabs`): the same bits on that machine (checked on recorded runs with
faults and 800,000 random rows), a relative 1e-12 on any CPU (``tests/test_output_check_step.py``),
and the latches exactly.

Shapes: ``R`` rows (processors), ``m = 2 n`` words per row (``K_op``, ``C_op`` of harmonic ``i``
at ``2 i``, ``2 i + 1``), ``n`` harmonics, ``W`` points of the small-gain grid. Every step
processes rows ``lo .. hi - 1``; a row's result depends on its own arrays only.

:func:`read_back_rows` ``(lo, hi, meant, now, skip, wrap_frames, stuck_frames, stuck_lsb, top,
differs_for, unchanged, intended_then, sent, wrapped, stuck) -> None`` (checks 1 and 2):

- inputs: ``meant`` (R, m) int64 the intended words, ``now`` (R, m) int64 the words sent,
  ``skip`` (R,) bool the frames an omission kept off the bus;
- parameters: ``wrap_frames``, ``stuck_frames`` (0: off), ``stuck_lsb``, ``top`` (``2**bits -
  1``) int;
- state, in place: ``differs_for`` (R,) int64, ``unchanged``, ``intended_then``, ``sent`` (R,
  m) int64, ``wrapped``, ``stuck`` (R,) bool (latched).

(:func:`read_back_step`: the same without ``lo``, ``hi``, every row.)

:func:`plausible_step` ``(lo, hi, checked, ratio, implausible, q, design, reference, scale, mid,
lsb, limit, intended) -> None`` (check 3, the small-gain ratio of eq. 6):

- state, in place: ``checked`` (R, m) int64 the words the ratio is of, ``ratio`` (R,) float64,
  ``implausible`` (R,) bool (latched);
- parameters: ``q`` (W, m) complex128, ``design`` (m,) float64 (:class:`SmallGainBound`'s),
  ``reference``, ``scale`` (m,) float64, ``mid``, ``lsb`` float (its codec's), ``limit`` float;
- input: ``intended`` (R, m) int64.

:func:`identified_step` ``(lo, hi, previous, has_previous, predicted, implausible, h, omegas,
min_excitation, mu, leakage, design_abs, reference, scale, mid, lsb, word_top, top, rounding,
plant_limit, intended, voted, e, d, has_phasors, updated, adapt) -> int`` (check 3, the change
at the identified plant, :class:`IdentifiedPlant`):

- state, in place: ``previous`` (R, m) int64 the intended words of the frame before,
  ``has_previous`` (R,) bool, ``predicted`` (R,) float64 the ratio, ``implausible`` (R,) bool
  (latched above ``plant_limit``);
- parameters (:attr:`IdentifiedPlant.params`, then the limit): ``h`` (n,) complex128 the
  identifier's secondary-path model, ``omegas`` (n,) float64, ``min_excitation``, ``mu``,
  ``leakage`` float, ``design_abs`` (n,) float64 ``|K + j w C|`` of the design gains,
  ``reference``, ``scale`` (m,) float64, ``mid``, ``lsb`` float the codec's, ``word_top`` int
  its largest word, ``top`` int the plant's rail word, ``rounding`` int the dead band (LSB),
  ``plant_limit`` float;
- inputs: ``intended``, ``voted`` (R, m) int64, ``e``, ``d`` (R, n) complex128 the identifier's
  phasors, ``has_phasors`` bool (False: the identifier has not run; only ``previous`` and
  ``has_previous`` change, and ``voted``, ``e``, ``d``, ``adapt`` are not read: zero-row arrays
  will do), ``updated`` bool, ``adapt`` (R, n) bool the branches the identifier let adapt;
- returns how many of the law's gains were not finite (the class raises
  :class:`~triplex.errors.NonFiniteError` then, as its codec did; their words read 0).

:func:`identified_ratio` ``(lo, hi, <the plant parameters>, intended, previous, voted, e, d,
updated, adapt, out) -> int``: :meth:`IdentifiedPlant.ratio` into ``out`` (R,) float64 (``previous``
(R, m) int64, the rest as above), no state.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from triplex._kernels import cabs, cdiv, cmul
from triplex.system._words_kernels import gain_decode_value, gain_encode_value

__all__ = [
    "identified_ratio",
    "identified_step",
    "plausible_step",
    "read_back_rows",
    "read_back_step",
    "small_gain_ratio",
]


@numba.njit(cache=True, nogil=True)
def read_back_rows(
    lo: int,
    hi: int,
    meant: np.ndarray,  # (R, n) int64: the intended words
    now: np.ndarray,  # (R, n) int64: the words sent
    skip: np.ndarray,  # (R,) bool: an omission kept the frame off the bus
    wrap_frames: int,
    stuck_frames: int,
    stuck_lsb: int,
    top: int,
    differs_for: np.ndarray,  # (R,) int64, in place
    unchanged: np.ndarray,  # (R, n) int64, in place
    intended_then: np.ndarray,  # (R, n) int64, in place
    sent: np.ndarray,  # (R, n) int64, in place
    wrapped: np.ndarray,  # (R,) bool, in place (latched)
    stuck: np.ndarray,  # (R,) bool, in place (latched)
) -> None:
    """One frame of the read-back (see the method): ``wrapped`` after ``wrap_frames`` frames in
    a row with a sent word not the intended one (0: off); ``stuck`` when a word sent unchanged
    for ``stuck_frames`` frames (0: off) is off the rails while the intended one moved at least
    ``stuck_lsb`` since the sent one last changed. Rows ``lo .. hi - 1``."""
    n = meant.shape[1]
    for r in range(lo, hi):
        if skip[r]:
            if wrap_frames > 0:
                wrapped[r] = wrapped[r] or differs_for[r] >= wrap_frames
            continue
        if wrap_frames > 0:
            differs = False
            for j in range(n):
                if now[r, j] != meant[r, j]:
                    differs = True
            differs_for[r] = differs_for[r] + 1 if differs else 0
            wrapped[r] = wrapped[r] or differs_for[r] >= wrap_frames
        hit = False
        for j in range(n):
            if now[r, j] != sent[r, j]:
                unchanged[r, j] = 0
                intended_then[r, j] = meant[r, j]
            else:
                unchanged[r, j] += 1
            sent[r, j] = now[r, j]
            if (
                stuck_frames > 0
                and unchanged[r, j] >= stuck_frames
                and abs(meant[r, j] - intended_then[r, j]) >= stuck_lsb
                and now[r, j] > 0
                and now[r, j] < top
            ):
                hit = True
        stuck[r] = stuck[r] or hit


@numba.njit(cache=True, nogil=True)
def read_back_step(
    meant: np.ndarray, now: np.ndarray, skip: np.ndarray, wrap_frames: int, stuck_frames: int,
    stuck_lsb: int, top: int, differs_for: np.ndarray, unchanged: np.ndarray,
    intended_then: np.ndarray, sent: np.ndarray, wrapped: np.ndarray, stuck: np.ndarray,
) -> None:  # fmt: skip
    """:func:`read_back_rows` of every row (the signature :mod:`triplex.system.warmup` loads)."""
    read_back_rows(
        0, meant.shape[0], meant, now, skip, wrap_frames, stuck_frames, stuck_lsb, top,
        differs_for, unchanged, intended_then, sent, wrapped, stuck,
    )  # fmt: skip


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _small_gain_row(
    words: np.ndarray, r: int, q: np.ndarray, design: np.ndarray, reference: np.ndarray,
    scale: np.ndarray, mid: float, lsb: float,
) -> float:  # fmt: skip
    """:meth:`SmallGainBound.ratio` of row ``r``: the words decoded as the codec decodes them
    (``reference + scale * (w - mid) * lsb``), less the design gains, summed against ``q``
    (W, 2 n) in the order of the gains, the largest ``abs`` over the grid (NaN wins)."""
    m = words.shape[1]
    d = np.empty(m)
    for p in range(m):
        d[p] = (reference[p] + scale[p] * (float(words[r, p]) - mid) * lsb) - design[p]
    best = math.nan
    for w in range(q.shape[0]):
        ar = 0.0
        ai = 0.0
        for p in range(m):
            pr, pi = cmul(d[p], 0.0, q[w, p].real, q[w, p].imag)
            ar = ar + pr
            ai = ai + pi
        v = cabs(ar, ai)
        if w == 0 or (not math.isnan(best) and (math.isnan(v) or v > best)):
            best = v
    return best


@numba.njit(cache=True, nogil=True, error_model="numpy")
def small_gain_ratio(
    words: np.ndarray, q: np.ndarray, design: np.ndarray, reference: np.ndarray,
    scale: np.ndarray, mid: float, lsb: float, out: np.ndarray,
) -> None:  # fmt: skip
    """:meth:`SmallGainBound.ratio` of every row of ``words`` (R, 2 n) int64 into ``out`` (R,)."""
    for r in range(words.shape[0]):
        out[r] = _small_gain_row(words, r, q, design, reference, scale, mid, lsb)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def plausible_step(
    lo: int, hi: int,
    checked: np.ndarray, ratio: np.ndarray, implausible: np.ndarray,
    q: np.ndarray, design: np.ndarray, reference: np.ndarray, scale: np.ndarray, mid: float,
    lsb: float, limit: float,
    intended: np.ndarray,
) -> None:  # fmt: skip
    """One frame of :meth:`GainOutputCheck.plausible` for rows ``lo .. hi - 1``: the ratio of
    the intended words (R, 2 n) int64 recomputed where they moved from ``checked`` (R, 2 n)
    int64 (in place, with ``ratio`` (R,) float64), ``implausible`` (R,) bool latched above
    ``limit``. ``q`` (W, 2 n) complex128, ``design``, ``reference``, ``scale`` (2 n,) float64,
    ``mid``, ``lsb``: :class:`SmallGainBound`'s and its codec's parameters."""
    m = intended.shape[1]
    for r in range(lo, hi):
        moved = False
        for j in range(m):
            if intended[r, j] != checked[r, j]:
                moved = True
        if moved:
            ratio[r] = _small_gain_row(intended, r, q, design, reference, scale, mid, lsb)
            for j in range(m):
                checked[r, j] = intended[r, j]
        implausible[r] = implausible[r] or ratio[r] > limit


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _gain(
    words: np.ndarray, i: int, w: float, reference: np.ndarray, scale: np.ndarray, mid: float,
    lsb: float,
) -> tuple[float, float]:  # fmt: skip
    """:meth:`IdentifiedPlant.gains` of harmonic ``i`` of the words ``(2 n,)``: ``K + (1j w) C``
    as numpy computes it (``1j * w`` and its product with ``C`` fused, ``K`` added as ``K +
    0j``)."""
    k = gain_decode_value(float(words[2 * i]), reference[2 * i], scale[2 * i], mid, lsb)
    c = gain_decode_value(float(words[2 * i + 1]), reference[2 * i + 1], scale[2 * i + 1], mid, lsb)
    tr, ti = cmul(0.0, 1.0, w, 0.0)
    ur, ui = cmul(tr, ti, c, 0.0)
    return k + ur, 0.0 + ui


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _near_law(
    r: int, i: int, prev: np.ndarray, law: np.ndarray, intended: np.ndarray, top: int,
    rounding: int, near: np.ndarray,
) -> None:  # fmt: skip
    """Harmonic ``i``'s words of ``near``: the intended word clipped to ``rounding`` LSB of the
    law's (a word at a rail the frame before: of the intended word clipped between the rail
    and the law's)."""
    for j in range(2 * i, 2 * i + 2):
        p = prev[j]
        x = intended[r, j]
        ex = law[j]
        if p == 0 or p == top:
            ex = min(max(x, min(p, law[j])), max(p, law[j]))
        near[j] = min(max(x, ex - rounding), ex + rounding)


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _identified_row(
    r: int, prev: np.ndarray, law: np.ndarray, near: np.ndarray,
    h: np.ndarray, omegas: np.ndarray, min_excitation: float, mu: float, leakage: float,
    design_abs: np.ndarray, reference: np.ndarray, scale: np.ndarray, mid: float, lsb: float,
    word_top: int, top: int, rounding: int,
    intended: np.ndarray, voted: np.ndarray, e: np.ndarray, d: np.ndarray, updated: bool,
    adapt: np.ndarray,
) -> tuple[float, int]:  # fmt: skip
    """:meth:`IdentifiedPlant.ratio` of row ``r`` (the words of the frame before ``prev``
    (2 n,); ``law``, ``near`` (2 n,) scratch) and how many of the law's gains were not finite
    (their word 0). Per harmonic, as numpy: ``q = E / D`` where excited (``0`` elsewhere), the
    law's words ``encode((1 - leakage) g_prev + (-mu q) / H)`` at an update of an active
    branch (else ``prev``), the intended words within ``rounding`` of them, the ratio ``|H
    off| / |q - H g_v|`` (excited, ``|q - H g_v| > 0``) or ``|off| / |g_design|``; the largest
    over the harmonics (NaN wins)."""
    keep = 1.0 - leakage
    best = math.nan
    bad = 0
    for i in range(omegas.shape[0]):
        w = omegas[i]
        er, ei = e[r, i].real, e[r, i].imag
        dr, di = d[r, i].real, d[r, i].imag
        ok = (
            math.isfinite(er) and math.isfinite(ei) and math.isfinite(dr) and math.isfinite(di)
            and cabs(dr, di) > min_excitation
        )  # fmt: skip
        qr, qi = cdiv(er, ei, dr, di) if ok else cdiv(0.0, 0.0, 1.0, 0.0)
        hr, hi = h[i].real, h[i].imag
        law[2 * i] = prev[2 * i]
        law[2 * i + 1] = prev[2 * i + 1]
        if updated and ok and adapt[r, i]:
            gr, gi = _gain(prev, i, w, reference, scale, mid, lsb)
            lr, li = cmul(keep, 0.0, gr, gi)
            sr, si = cmul(-mu, 0.0, qr, qi)
            sr, si = cdiv(sr, si, hr, hi)
            gr, gi = lr + sr, li + si
            for c in range(2):
                j = 2 * i + c
                x = gr if c == 0 else gi / w
                word = gain_encode_value(x, reference[j], scale[j], lsb, int(mid), word_top)
                if word < 0:
                    bad += 1
                    word = 0
                law[j] = word
        _near_law(r, i, prev, law, intended, top, rounding, near)
        ir, ii = _gain(intended[r], i, w, reference, scale, mid, lsb)
        nr, ni = _gain(near, i, w, reference, scale, mid, lsb)
        offr, offi = ir - nr, ii - ni
        vr, vi = _gain(voted[r], i, w, reference, scale, mid, lsb)
        pr, pi = cmul(hr, hi, vr, vi)
        a = cabs(qr - pr, qi - pi)
        if ok and a > 0.0:
            xr, xi = cmul(hr, hi, offr, offi)
            v = cabs(xr, xi) / a
        else:
            v = cabs(offr, offi) / design_abs[i]
        if i == 0 or (not math.isnan(best) and (math.isnan(v) or v > best)):
            best = v
    return best, bad


@numba.njit(cache=True, nogil=True, error_model="numpy")
def identified_ratio(
    lo: int, hi: int,
    h: np.ndarray, omegas: np.ndarray, min_excitation: float, mu: float, leakage: float,
    design_abs: np.ndarray, reference: np.ndarray, scale: np.ndarray, mid: float, lsb: float,
    word_top: int, top: int, rounding: int,
    intended: np.ndarray, previous: np.ndarray, voted: np.ndarray, e: np.ndarray,
    d: np.ndarray, updated: bool, adapt: np.ndarray,
    out: np.ndarray,
) -> int:  # fmt: skip
    """:meth:`IdentifiedPlant.ratio` of rows ``lo .. hi - 1`` into ``out`` (R,) float64 (the
    arguments in the module docstring); returns how many of the law's gains were not finite."""
    m = intended.shape[1]
    law = np.empty(m, dtype=np.int64)
    near = np.empty(m, dtype=np.int64)
    bad = 0
    for r in range(lo, hi):
        v, b = _identified_row(
            r, previous[r], law, near, h, omegas, min_excitation, mu, leakage, design_abs,
            reference, scale, mid, lsb, word_top, top, rounding, intended, voted, e, d, updated,
            adapt,
        )  # fmt: skip
        out[r] = v
        bad += b
    return bad


@numba.njit(cache=True, nogil=True, error_model="numpy")
def identified_step(
    lo: int, hi: int,
    previous: np.ndarray, has_previous: np.ndarray, predicted: np.ndarray,
    implausible: np.ndarray,
    h: np.ndarray, omegas: np.ndarray, min_excitation: float, mu: float, leakage: float,
    design_abs: np.ndarray, reference: np.ndarray, scale: np.ndarray, mid: float, lsb: float,
    word_top: int, top: int, rounding: int, plant_limit: float,
    intended: np.ndarray, voted: np.ndarray, e: np.ndarray, d: np.ndarray, has_phasors: bool,
    updated: bool, adapt: np.ndarray,
) -> int:  # fmt: skip
    """One frame of :meth:`GainOutputCheck.identified` for rows ``lo .. hi - 1`` (the arguments
    in the module docstring): with the phasors (``has_phasors``), the ratio of every row at an
    update, of the rows whose words changed between updates (0 for the others), into
    ``predicted``, ``implausible`` latched above ``plant_limit``; then every row's intended
    words become its ``previous``. Returns how many of the law's gains were not finite."""
    m = intended.shape[1]
    prev = np.empty(m, dtype=np.int64)
    law = np.empty(m, dtype=np.int64)
    near = np.empty(m, dtype=np.int64)
    bad = 0
    for r in range(lo, hi):
        if has_phasors:
            changed = False
            for j in range(m):
                prev[j] = previous[r, j] if has_previous[r] else intended[r, j]
                if intended[r, j] != prev[j]:
                    changed = True
            ratio = 0.0
            if updated or changed:
                ratio, b = _identified_row(
                    r, prev, law, near, h, omegas, min_excitation, mu, leakage, design_abs,
                    reference, scale, mid, lsb, word_top, top, rounding, intended, voted, e, d,
                    updated, adapt,
                )  # fmt: skip
                bad += b
            predicted[r] = ratio
            implausible[r] = implausible[r] or ratio > plant_limit
        for j in range(m):
            previous[r, j] = intended[r, j]
        has_previous[r] = True
    return bad
