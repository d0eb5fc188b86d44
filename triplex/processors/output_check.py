"""Plane 2's fail-silent processor: the checks a processor runs on its own gain words.

A processor must say itself that its output is wrong: with two processors left, the voting
node's comparison sees only that they disagree, not which one is faulty. So every processor
checks, every frame, the gain words of its frame (``2 n`` words: ``K_op``, ``C_op`` per
harmonic) and withholds its frame from the first frame a check trips (latched until
:meth:`GainOutputCheck.reset`). The node takes a withheld frame as an omission and isolates the
processor by omission; the last one then runs alone (``SIMPLEX``).

Three checks (:class:`GainOutputCheck`, state in plain arrays over rows):

1. **Wrap-around** (``wrap_frames``): every word it sent, read back after the output stage
   (where the controller faults of :mod:`faults` act), against the word it intended. A healthy
   output stage sends exactly the intended word: the codec saturates the intended word itself,
   so a word at a rail is sent as intended; the digital read-back has no noise. So any
   difference is a fault, and the default persistence is one frame. The only legitimate
   difference is a frame an ``omission`` keeps off the bus: nothing was sent, nothing is read
   back, the frame is skipped. An offset that runs into a rail the intended word is already at
   (a word at 4095 plus a positive offset) sends the intended word: not an error, not judged.
   Why no persistence longer than a frame: a word that differs once was wrong once on the bus
   (a transient upset too); a processor whose output stage corrupts its words is not trusted
   again, as the stuck check latches.
2. **Stuck** (``stuck_frames``, ``stuck_lsb``, the earlier check moved here): a sent word
   unchanged for ``stuck_frames`` frames while the intended one moved ``stuck_lsb`` LSB or more
   since the sent word took its value (a word at a rail is not judged). The wrap-around sees
   every stuck word that matters first (at the first frame the intended word leaves it); the
   stuck check stays for a system run with ``wrap_frames = 0``.
3. **Plausibility** (``limit``, :class:`SmallGainBound`; ``plant_limit``,
   :class:`IdentifiedPlant`): before its words are sent, the gains
   they code, against the loop the processor designed for: the small-gain ratio
   ``sup_w |Delta G(jw)| / |1 + G_0(jw)|`` (eq. 6, the additive bound on the loop gain), where
   ``G_0`` is the loop with the design gains on the processor's plant and servo model (a
   stable loop) and ``Delta G`` what the intended gains change in it. Below 1 the loop with the
   intended gains is stable (small-gain theorem: ``Delta G`` is stable, the band-pass filters
   and the plant are), so a processor whose limit is below 1 never sends gains that would
   destabilise the loop it models. It catches a corrupted identification (the ``compute``
   controller fault), which the wrap-around cannot see: the corrupted word is the intended one.
   The limit is set from the fault-free gains (see :class:`triplex.system.config.SystemConfig`).
   And the change of the intended gains since the frame before, at the plant the processor's
   identification measured (:class:`IdentifiedPlant`, ``plant_limit``): the identification's
   law says exactly how its gains move; a change beyond it, as a share of the plant's own
   numerator of eq. 2 at the harmonic, is a corrupted result. This one sees a ``compute``
   fault from about 6 LSB, whatever the residual being identified.

Where the paper is silent: it asks for fail-silent processors by comparison of three; these
self-checks are what makes the last two locatable.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from triplex._arrays import BoolArray, FloatArray, IntArray
from triplex.errors import ConfigError, DimensionError, NonFiniteError
from triplex.loop.config import LoopConfig
from triplex.loop.control import ActuatorModel, numerator_parts
from triplex.processors._output_check_kernels import (
    identified_ratio,
    identified_step,
    plausible_step,
    read_back_rows,
    small_gain_ratio,
)
from triplex.system.words import GainCodec

__all__ = [
    "GainOutputCheck",
    "IdentifiedPlant",
    "SmallGainBound",
    "small_gain_bound",
    "small_gain_grid",
]


def small_gain_grid(dt: float, omegas: FloatArray, points: int = 400) -> FloatArray:
    """Frequencies (rad/s) the small-gain ratio is evaluated at: ``points`` log-spaced from
    1 rad/s to just below the Nyquist frequency ``pi / dt`` and the harmonics themselves.

    The sampled-data loop's response is periodic beyond Nyquist, so the grid covers every
    frequency once; 400 points space it by 1.6 %, and the ratio's peak (near 67 rad/s for the
    reference design, where ``|1 + G_0|`` is smallest) is a smooth hump several grid steps wide.
    """
    nyquist = math.pi / dt
    grid = np.geomspace(1.0, 0.999 * nyquist, points)
    return np.unique(np.concatenate([grid, np.asarray(omegas, dtype=np.float64)]))


class SmallGainBound:
    """``sup_w |Delta G(jw) / (1 + G_0(jw))|`` for words against the design words.

    ``a0`` (W,) and ``b`` (W, n, 2) are the affine parts of the numerator of eq. 2 on the grid
    ``omega`` (:func:`triplex.loop.control.numerator_parts`), ``m_eff`` the plant's effective
    mass, ``design`` (n, 2) the design gains, ``decode`` the codec's word-to-gain map. With the
    loop gain broken at the command, ``1 + G = (m_eff s^2 + N(s)) / den(s)`` and
    ``Delta G = b . Delta theta / den``, so the ratio is ``|b . Delta theta| / |m_eff s^2 +
    N_0|``: no plant denominator left, and at a harmonic (``N_0 = 0``) it is the transmissibility
    the gain error leaves. The sum over the ``2 n`` gains runs in a fixed order, element-wise,
    so a row gives the same bits in any batch.
    """

    def __init__(
        self, a0: Any, b: Any, omega: FloatArray, m_eff: float, design: FloatArray, decode: Any
    ) -> None:
        w = np.asarray(omega, dtype=np.float64)
        s = 1j * w
        g = np.asarray(design, dtype=np.float64)
        n0 = np.asarray(a0) + np.einsum("nk,wnk->w", g, np.asarray(b))
        char = m_eff * s * s + n0
        if np.any(np.abs(char) == 0.0):
            raise ConfigError("design: the reference loop is singular on the small-gain grid")
        self.omega = w
        self._q = np.asarray(b).reshape(len(w), -1) / char[:, None]  # (W, 2n) per unit gain
        self._q = np.ascontiguousarray(self._q, dtype=np.complex128)
        self._design = np.ascontiguousarray(g.reshape(-1))
        self._decode = decode
        self.codec = _codec_parameters(decode, self._design.shape[0])
        """The codec's ``(reference, scale, mid, lsb)`` when ``decode`` is a
        :class:`~triplex.system.words.GainCodec`'s (the compiled steps decode as it does);
        None for any other decoder (numpy)."""

    def ratio(self, words: Any) -> FloatArray:
        """The ratio ``(R,)`` for words ``(R, 2 n)`` (order ``K_1, C_1, K_2, ...``)."""
        w = np.asarray(words)
        if self.codec is not None and w.dtype.kind in "iu" and w.ndim == 2:
            out = np.empty(w.shape[0])
            small_gain_ratio(
                np.ascontiguousarray(w, dtype=np.int64), self._q, self._design, *self.codec, out
            )
            return out
        n = w.shape[1]
        d = np.asarray(self._decode(w.reshape(w.shape[0], n // 2, 2))).reshape(w.shape[0], n)
        d = d - self._design
        acc = np.zeros((w.shape[0], self._q.shape[0]), dtype=np.complex128)
        for p in range(n):
            acc += d[:, p : p + 1] * self._q[None, :, p]
        return np.asarray(np.abs(acc).max(axis=1), dtype=np.float64)


def _codec_parameters(decode: Any, m: int) -> tuple[FloatArray, FloatArray, float, float] | None:
    """``(reference, scale, mid, lsb)`` (2 n words) of a :class:`GainCodec`'s ``decode``."""
    codec = getattr(decode, "__self__", None)
    if not isinstance(codec, GainCodec) or getattr(decode, "__func__", None) is not (
        GainCodec.decode
    ):
        return None
    ref = np.ascontiguousarray(np.broadcast_to(codec.reference, codec.scale.shape), np.float64)
    if ref.size != m:
        return None
    q = codec.quantizer
    scale = np.ascontiguousarray(codec.scale, dtype=np.float64).reshape(-1)
    return ref.reshape(-1), scale, float(q.mid_word), float(q.lsb)


PlantParameters = tuple[
    Any, FloatArray, float, float, float, FloatArray, FloatArray, FloatArray, float, float, int,
    int, int,
]  # fmt: skip
"""The types of :attr:`IdentifiedPlant.params` (``h`` complex128 first)."""


def _plant_parameters(plant: IdentifiedPlant, encode: Any, decode: Any) -> PlantParameters | None:
    """:attr:`IdentifiedPlant.params` (None unless ``encode``, ``decode`` are one codec's)."""
    n = plant._w.shape[0]
    codec = _codec_parameters(decode, 2 * n)
    if codec is None or getattr(encode, "__func__", None) is not GainCodec.encode:
        return None
    if getattr(encode, "__self__", None) is not getattr(decode, "__self__", None):
        return None
    if plant._ref.shape != (n,):
        return None
    h = np.ascontiguousarray(np.broadcast_to(plant._h, (n,)), dtype=np.complex128)
    word_top = decode.__self__.quantizer.max_word
    return (
        h, np.ascontiguousarray(plant._w), plant._min, plant._mu, plant._leak,
        np.ascontiguousarray(plant._ref, dtype=np.float64), *codec, int(word_top),
        int(plant._top), int(plant._rounding),
    )  # fmt: skip


def _phasor_arrays(
    rows: int, n_words: int, n: int, voted: Any, e: Any, d: Any, adapt: Any
) -> tuple[IntArray, Any, Any, BoolArray]:
    """``voted`` (rows, n_words) int64, ``e``, ``d`` (rows, n) complex128 and ``adapt`` (rows,
    n) bool (from (rows,), or all True for None) as the compiled steps take them, checked."""
    v = np.ascontiguousarray(voted, dtype=np.int64)
    ee = np.ascontiguousarray(e, dtype=np.complex128)
    dd = np.ascontiguousarray(d, dtype=np.complex128)
    if v.shape != (rows, n_words) or ee.shape != (rows, n) or dd.shape != (rows, n):
        raise DimensionError(
            f"voted, e, d: expected {(rows, n_words)}, {(rows, n)}, {(rows, n)}, got {v.shape}, "
            f"{ee.shape}, {dd.shape}"
        )
    a = np.ones((rows, n), dtype=np.bool_) if adapt is None else np.asarray(adapt, dtype=np.bool_)
    if a.ndim == 1 and a.shape == (rows,):
        a = np.broadcast_to(a[:, None], (rows, n))
    if a.shape != (rows, n):
        raise DimensionError(f"adapt: expected {(rows,)} or {(rows, n)}, got {a.shape}")
    return v, ee, dd, np.ascontiguousarray(a)


class IdentifiedPlant:
    """The plant at the harmonics as the processor's identification sees it, and whether the
    intended gains moved on it as the identification's law moves them.

    Per harmonic ``n`` the demodulated phasors of the measured force ``E_n`` and of ``Delta``,
    ``D_n``, give the numerator of eq. 2 the loop runs with, ``q_n = E_n / D_n`` (the measured
    ``F_t`` per unit ``Delta``), and the plant without the HDC, ``A_n = q_n - H_n g_v`` (``H_n``
    the identifier's secondary-path model, ``g_v`` the voted gains the loop runs with). A change
    ``Delta g`` of the gains moves that numerator, and ``|1 + G|`` with it, by
    ``H_n Delta g``. The identification's law (normalised LMS,
    :mod:`triplex.loop.identification`) gives the change exactly: at an update of an active
    branch ``g <- (1 - leakage) g - mu E_n / (H_n D_n)``, which scales the numerator by
    ``1 - mu``; at every other frame, and for a branch not excited (``|D_n|`` at most
    ``min_excitation``) or held (``adapt`` False), none. So the processor forms the words the
    law gives from its words of the frame before (saturating as the codec does) and the ratio

        ``|H_n (g_intended,n - g_law,n)| / |A_n|``   (excited harmonics),
        ``|g_intended,n - g_law,n| / |g_design,n|``  (the others),

    is the share of the plant's own numerator by which the intended gains move ``|1 + G|``
    beyond what the identification at this plant justifies, with every intended word within
    ``rounding`` LSB of the law's counted as the law's: the law starts from the words of the
    frame before, the identifier from its unrounded gains, half an LSB apart at most, and both
    round, so a healthy processor's words are within 1 LSB of the law's and its ratio is 0
    exactly, whatever the other processors send and whatever the plant. (Without the dead
    band the rounding itself is judged: 1 LSB of ``K_op`` and ``C_op`` is 3.5e-4 of the
    three-lane plant's numerator at the first harmonic, but 1.12e-3 of a one-lane plant's, two
    lanes shut down, at the first update after a 0.43 s hold: every healthy processor
    withheld at once, plane 2 FAILED, ``scenarios/limit-actuator-drift-hardover-same-sample-
    silent.yaml`` before this.) A corruption ``c`` of the gains appearing adds ``|c| / |g|``
    less the dead band at its onset frame, however large the residual being identified. What
    it cannot see: a corruption of the phasors themselves (the identified plant) and one that
    is already there at the first frame; the small-gain ratio bounds those.

    Why the change, not the gains against the voted ones: after a corruption entered the vote
    (two processors left, the voted value their mean) a healthy processor's gains differ from
    the voted ones as much as the faulty one's, and would be withheld with it.
    """

    def __init__(
        self, h: Any, omegas: FloatArray, min_excitation: float, mu: float, leakage: float,
        design: FloatArray, encode: Any, decode: Any, bits: int = 12, rounding: int = 1,
    ) -> None:  # fmt: skip
        self._h = np.asarray(h, dtype=np.complex128)
        self._rounding = rounding
        self._w = np.asarray(omegas, dtype=np.float64)
        self._min = float(min_excitation)
        self._mu = float(mu)
        self._leak = float(leakage)
        g = np.asarray(design, dtype=np.float64)
        self._ref = np.abs(g[:, 0] + 1j * self._w * g[:, 1])
        self._encode, self._decode = encode, decode
        self._top = 2**bits - 1
        self.params = _plant_parameters(self, encode, decode)
        """The compiled steps' plant parameters ``(h, omegas, min_excitation, mu, leakage,
        design_abs, reference, scale, mid, lsb, word_top, top, rounding)``
        (:mod:`triplex.processors._output_check_kernels`) when ``encode`` and ``decode`` are one
        :class:`~triplex.system.words.GainCodec`'s; None for any other codec (numpy)."""

    def gains(self, words: IntArray) -> Any:
        """Complex gains ``K + j w C`` ``(R, n)`` of words ``(R, 2 n)``."""
        r, n = words.shape
        g = np.asarray(self._decode(words.reshape(r, n // 2, 2)))
        return g[..., 0] + 1j * self._w * g[..., 1]

    def _law(self, previous: IntArray, step: Any) -> IntArray:
        """The words the law gives a stepped branch: ``(1 - leakage) g_prev + step``, coded as
        the processor codes them (rounded, saturated)."""
        g = (1.0 - self._leak) * self.gains(previous) + step
        kc = np.stack([g.real, g.imag / self._w], axis=-1)
        return np.asarray(self._encode(kc)).reshape(previous.shape)

    def ratio(
        self, intended: IntArray, previous: IntArray, voted: IntArray, e: Any, d: Any,
        updated: bool, adapt: BoolArray,
    ) -> FloatArray:  # fmt: skip
        """The ratio ``(R,)``, the largest over the harmonics; ``updated``: the identifier
        updated at this frame, ``adapt`` (R,) the rows it let adapt.

        A word at a rail the frame before says only that its gain is at or beyond the rail
        (the codec saturates, the identifier does not): the law then allows any word from the
        rail to the one it gives from the rail."""
        words = [np.asarray(x) for x in (intended, previous, voted)]
        if self.params is not None and all(x.dtype.kind in "iu" for x in words):
            r = words[0].shape[0]
            args = _phasor_arrays(r, words[0].shape[1], len(self._w), words[2], e, d, adapt)
            out = np.empty(r)
            i, p = (np.ascontiguousarray(x, dtype=np.int64) for x in words[:2])
            if p.shape != i.shape:
                raise DimensionError(f"previous: expected {i.shape}, got {p.shape}")
            v, ee, dd, mask = args
            if not identified_ratio(0, r, *self.params, i, p, v, ee, dd, bool(updated), mask, out):
                return out
        return self._ratio(intended, previous, voted, e, d, updated, adapt)

    def _ratio(
        self, intended: IntArray, previous: IntArray, voted: IntArray, e: Any, d: Any,
        updated: bool, adapt: BoolArray,
    ) -> FloatArray:  # fmt: skip
        """:meth:`ratio` in numpy (any codec; and what raises when a law's gain is not
        finite)."""
        ok = np.isfinite(e) & np.isfinite(d) & (np.abs(d) > self._min)
        q = np.where(ok, e, 0.0) / np.where(ok, d, 1.0)
        law = np.asarray(previous)
        if updated:
            allow = np.asarray(adapt, dtype=np.bool_)
            allow = allow[:, None] if allow.ndim == 1 else allow  # rows, or rows x harmonics
            active = np.repeat(ok & allow, 2, axis=1)
            if active.any():
                law = np.where(active, self._law(law, -self._mu * q / self._h), law)
        rail = (previous == 0) | (previous == self._top)
        lo, hi = np.minimum(previous, law), np.maximum(previous, law)
        expected = np.where(rail, np.clip(intended, lo, hi), law)
        band = self._rounding
        near = np.clip(intended, expected - band, expected + band)  # the law's, to rounding
        off = self.gains(intended) - self.gains(near)
        a = np.abs(q - self._h * self.gains(voted))
        ok &= a > 0.0
        r = np.where(ok, np.abs(self._h * off) / np.where(ok, a, 1.0), np.abs(off) / self._ref)
        return np.asarray(r.max(axis=1), dtype=np.float64)


def small_gain_bound(
    cfg: LoopConfig, design: FloatArray, decode: Any, actuator: ActuatorModel | None = None
) -> SmallGainBound:
    """The :class:`SmallGainBound` of the loop ``cfg`` with the design gains ``design`` (n, 2)
    and the servo model ``actuator`` (what the processor designs with), on
    :func:`small_gain_grid`; ``decode`` turns words into gains."""
    cc = cfg.controller
    w = small_gain_grid(cc.dt, np.asarray(cc.omegas))
    a0, b = numerator_parts(cfg, w, actuator)
    return SmallGainBound(a0, b, w, cfg.plant.m_eff, design, decode)


_NO_PLANT: PlantParameters = (
    np.zeros(0, dtype=np.complex128), np.zeros(0), 0.0, 0.0, 0.0, np.zeros(0), np.zeros(0),
    np.zeros(0), 0.0, 1.0, 0, 0, 0,
)  # fmt: skip
"""The plant parameters :func:`identified_step` takes without a plant (never read)."""
_NO_PHASORS = np.zeros((0, 0), dtype=np.complex128)
_NO_ADAPT = np.zeros((0, 0), dtype=np.bool_)


class GainOutputCheck:
    """The three checks of the module docstring for ``rows`` processors of ``n_words`` words.

    ``bits`` the word length; ``stuck_frames`` (0: off), ``stuck_lsb``; ``wrap_frames``
    (frames in a row a sent word must differ from the intended one, 0: off); ``bound`` and
    ``limit`` the plausibility check (``bound=None`` or ``limit=inf``: off; a processor whose
    intended words give a ratio above ``limit`` withholds).
    """

    def __init__(
        self,
        rows: int,
        n_words: int,
        *,
        bits: int,
        stuck_frames: int,
        stuck_lsb: int,
        wrap_frames: int,
        bound: SmallGainBound | None = None,
        limit: float = math.inf,
        plant: IdentifiedPlant | None = None,
        plant_limit: float = math.inf,
    ) -> None:
        self.rows, self.n_words, self.bits = rows, n_words, bits
        self.stuck_frames, self.stuck_lsb, self.wrap_frames = stuck_frames, stuck_lsb, wrap_frames
        self.bound = bound if math.isfinite(limit) else None
        self.limit = float(limit)
        self.plant = plant if math.isfinite(plant_limit) else None
        self.plant_limit = float(plant_limit)
        self.predicted = np.zeros(rows)
        self.previous = np.zeros((rows, n_words), dtype=np.int64)  # intended, frame before
        self.has_previous = np.zeros(rows, dtype=np.bool_)
        self.sent = np.full((rows, n_words), -1, dtype=np.int64)
        self.unchanged = np.zeros((rows, n_words), dtype=np.int64)
        self.intended_then = np.zeros((rows, n_words), dtype=np.int64)
        self.differs_for = np.zeros(rows, dtype=np.int64)
        self.checked = np.full((rows, n_words), -1, dtype=np.int64)  # words the ratio is of
        self.ratio = np.zeros(rows)
        self.stuck = np.zeros(rows, dtype=np.bool_)
        self.wrapped = np.zeros(rows, dtype=np.bool_)
        self.implausible = np.zeros(rows, dtype=np.bool_)
        if self.bound is not None and self.bound.codec is not None:  # load the kernel now
            plausible_step(
                0, 0, self.checked, self.ratio, self.implausible, self.bound._q,
                self.bound._design, *self.bound.codec, self.limit,
                np.zeros((0, n_words), dtype=np.int64),
            )  # fmt: skip
        self.plant_params = _NO_PLANT if self.plant is None else self.plant.params
        """:attr:`IdentifiedPlant.params` of ``plant`` (placeholders of the same types without a
        plant: :func:`identified_step` then only keeps the words); None for a plant with another
        codec (numpy)."""
        if self.plant_params is not None:  # load the kernel now
            self._step(0, np.zeros((0, n_words), dtype=np.int64), None, None, None, False, None)
        none = np.zeros((0, n_words), dtype=np.int64)
        read_back_rows(0, 0, none, none, self.stuck[:0], 1, 1, 1, 1, self.differs_for[:0], none,
                       none, none, self.wrapped[:0], self.stuck[:0])  # fmt: skip

    @property
    def withheld(self) -> BoolArray:
        """Rows whose processor withholds its frame (latched) (R,)."""
        return np.asarray(self.stuck | self.wrapped | self.implausible)

    def reset(self, rows: BoolArray) -> None:
        """Forget everything of the rows in ``rows`` (R,): a restarted processor."""
        self.sent[rows] = -1
        self.unchanged[rows] = 0
        self.intended_then[rows] = 0
        self.differs_for[rows] = 0
        self.checked[rows] = -1
        self.ratio[rows] = 0.0
        self.predicted[rows] = 0.0
        self.has_previous[rows] = False
        self.stuck[rows] = False
        self.wrapped[rows] = False
        self.implausible[rows] = False

    def plausible(self, intended: IntArray) -> BoolArray:
        """Check the words ``(R, n_words)`` a processor is about to send; latch ``implausible``
        for rows above ``limit``; return the rows that withhold. The ratio is recomputed only
        for rows whose words changed (the identifier moves them once per update)."""
        w = np.asarray(intended, dtype=np.int64)
        if w.shape != (self.rows, self.n_words):
            raise DimensionError(f"intended: expected {(self.rows, self.n_words)}, got {w.shape}")
        if self.bound is not None and self.bound.codec is not None:
            plausible_step(
                0, self.rows, self.checked, self.ratio, self.implausible, self.bound._q,
                self.bound._design, *self.bound.codec, self.limit, np.ascontiguousarray(w),
            )  # fmt: skip
        elif self.bound is not None:
            moved = (w != self.checked).any(axis=1)
            if moved.any():
                self.ratio[moved] = self.bound.ratio(w[moved])
                self.checked[moved] = w[moved]
            self.implausible |= self.ratio > self.limit
        return self.withheld

    def identified(
        self, intended: IntArray, voted: IntArray, e: Any, d: Any, updated: bool = False,
        adapt: BoolArray | None = None,
    ) -> BoolArray:  # fmt: skip
        """The change of the intended words ``(R, n_words)`` since the frame before at the
        identified plant (:class:`IdentifiedPlant`), with ``voted`` ``(R, n_words)`` the voted
        words the loop runs with and ``e``, ``d`` ``(R, n)`` the identifier's demodulated
        phasors of this frame, ``updated`` whether it updated its gains at this frame and
        ``adapt`` (R,) the rows it let adapt (``e`` None: the identifier has not run, no change
        is due); latch ``implausible`` above ``plant_limit``; return the rows that withhold.
        (The first frame, and a frame after :meth:`reset`, has nothing to compare with.)"""
        w = np.ascontiguousarray(intended, dtype=np.int64)
        if w.shape != (self.rows, self.n_words):
            raise DimensionError(f"intended: expected {(self.rows, self.n_words)}, got {w.shape}")
        if self.plant_params is not None:
            self._step(self.rows, w, voted, e, d, updated, adapt)
            return self.withheld
        assert self.plant is not None
        if e is not None:
            prev = np.where(self.has_previous[:, None], self.previous, w)
            mask = np.ones(self.rows, dtype=np.bool_) if adapt is None else adapt
            v = np.asarray(voted, dtype=np.int64)
            # between updates the law keeps the words: a row whose words did not change has
            # ratio 0 exactly, so only the rows that changed are computed
            rows = np.ones(self.rows, dtype=np.bool_) if updated else (w != prev).any(axis=1)
            self.predicted[:] = 0.0
            if rows.any():
                self.predicted[rows] = self.plant.ratio(
                    w[rows], prev[rows], v[rows], e[rows], d[rows], updated, mask[rows]
                )
            self.implausible |= self.predicted > self.plant_limit
        self.previous[...] = w
        self.has_previous[:] = True
        return self.withheld

    def _step(
        self, rows: int, w: IntArray, voted: Any, e: Any, d: Any, updated: bool, adapt: Any
    ) -> None:
        """:func:`identified_step` on rows ``0 .. rows - 1`` (``e`` None: no phasors)."""
        assert self.plant_params is not None
        n = self.plant_params[1].shape[0]
        has_phasors = self.plant is not None and e is not None
        if has_phasors:
            args = _phasor_arrays(rows, self.n_words, n, voted, e, d, adapt)
        else:
            args = (w[:0], _NO_PHASORS, _NO_PHASORS, _NO_ADAPT)
        v, ee, dd, mask = args
        bad = identified_step(
            0, rows, self.previous, self.has_previous, self.predicted, self.implausible,
            *self.plant_params, self.plant_limit, w, v, ee, dd, has_phasors, bool(updated), mask,
        )  # fmt: skip
        if bad:  # the codec refuses a gain that is not finite (the numpy path raised there)
            raise NonFiniteError("x: expected finite values, got NaN or infinity")

    def read_back(self, intended: IntArray, sent: IntArray, omitted: BoolArray) -> BoolArray:
        """The words ``(R, n_words)`` sent against those intended; ``omitted`` (R,): frames a
        controller ``omission`` kept off the bus (skipped). Latches ``wrapped`` and ``stuck``;
        returns the rows that withhold."""
        meant = np.ascontiguousarray(intended, dtype=np.int64)
        now = np.ascontiguousarray(sent, dtype=np.int64)
        if meant.shape != (self.rows, self.n_words) or now.shape != meant.shape:
            raise DimensionError(
                f"intended, sent: expected {(self.rows, self.n_words)}, got {meant.shape}, "
                f"{now.shape}"
            )
        skip = np.ascontiguousarray(np.asarray(omitted, dtype=np.bool_).reshape(self.rows))
        read_back_rows(
            0, self.rows, meant, now, skip, self.wrap_frames, self.stuck_frames, self.stuck_lsb,
            2**self.bits - 1, self.differs_for, self.unchanged, self.intended_then, self.sent,
            self.wrapped, self.stuck,
        )  # fmt: skip
        return self.withheld
