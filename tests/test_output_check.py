"""Plane 2's fail-silent processor (triplex.processors.output_check): the wrap-around of the gain
words sent against those intended, the plausibility of the intended gains (the small-gain
ratio against the design loop), the ``compute`` controller fault they are for."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from faults import Fault, FaultError, FaultInjector
from triplex.errors import ConfigError, DimensionError
from triplex.loop.closed_loop import closed_loop_poles
from triplex.loop.config import reference_config
from triplex.loop.control import solve_hdc_gains
from triplex.processors.output_check import (
    GainOutputCheck,
    IdentifiedPlant,
    SmallGainBound,
    small_gain_bound,
)
from triplex.processors.voting import VoterStatus
from triplex.system import reference_system, simulate
from triplex.system.channel import Channel
from triplex.system.config import servo_response


def _check(**kw: object) -> GainOutputCheck:
    args: dict[str, object] = {"bits": 12, "stuck_frames": 0, "stuck_lsb": 1, "wrap_frames": 1}
    args.update(kw)
    return GainOutputCheck(3, 4, **args)  # type: ignore[arg-type]


# -- the wrap-around ------------------------------------------------------------------------
def test_a_word_sent_one_lsb_off_is_withheld_at_that_frame_and_from_then_on() -> None:
    """Row 0 sends what it intends; row 1 one word 1 LSB off at frame 3 only (latched from
    frame 3 on); row 2 the same difference at frame 3, but that frame was omitted (nothing
    sent, nothing read back): never."""
    chk = _check()
    out = []
    for k in range(6):
        meant = np.full((3, 4), 2000 + k, dtype=np.int64)
        sent = meant.copy()
        if k == 3:
            sent[1:, 2] += 1
        out.append(chk.read_back(meant, sent, np.array([False, False, k == 3])).tolist())
    assert [o[0] for o in out] == [False] * 6
    assert [o[1] for o in out] == [k >= 3 for k in range(6)]
    assert [o[2] for o in out] == [False] * 6


@pytest.mark.parametrize("run", [2, 3])
def test_wrap_frames_counts_differing_frames_in_a_row(run: int) -> None:
    """``wrap_frames = 3``: a word differing for ``run`` frames in a row (frames 1..run) trips
    at frame 3 exactly when run = 3, never when run = 2; an equal frame restarts the count
    (frames 5, 6 differ, 7 equal, 8, 9 differ: never) and an omitted frame leaves it as it was
    (frames 1, 2 differ, 3 omitted, 4 differs: trips at 4 in the run = 2 case)."""
    chk = _check(wrap_frames=3)
    tripped = []
    for k in range(12):
        meant = np.full((3, 4), 1000, dtype=np.int64)
        sent = meant.copy()
        if 1 <= k <= run:
            sent[0, 0] += 5
        if k in (5, 6, 8, 9):
            sent[1, 1] -= 7
        if k in (1, 2, 4):
            sent[2, 3] += 1
        omitted = np.array([False, False, k == 3])
        tripped.append(chk.read_back(meant, sent, omitted).tolist())
    t = np.array(tripped)
    assert t[:, 0].tolist() == [run == 3 and k >= 3 for k in range(12)]
    assert not t[:, 1].any()
    assert t[:, 2].tolist() == [k >= 4 for k in range(12)]


def test_reset_forgets_a_withheld_processor() -> None:
    chk = _check()
    meant = np.full((3, 4), 7, dtype=np.int64)
    chk.read_back(meant, meant + 1, np.zeros(3, dtype=np.bool_))
    assert chk.withheld.all()
    chk.reset(np.array([True, False, True]))
    assert chk.withheld.tolist() == [False, True, False]


class _ReadBackNumpy:
    """The read-back as numpy expressions (the implementation before the compiled kernel)."""

    def __init__(self, rows: int, n: int, wrap: int, stuck: int, lsb: int) -> None:
        self.wrap_frames, self.stuck_frames, self.stuck_lsb, self.top = wrap, stuck, lsb, 4095
        self.sent = np.full((rows, n), -1, dtype=np.int64)
        self.unchanged = np.zeros((rows, n), dtype=np.int64)
        self.intended_then = np.zeros((rows, n), dtype=np.int64)
        self.differs_for = np.zeros(rows, dtype=np.int64)
        self.stuck = np.zeros(rows, dtype=np.bool_)
        self.wrapped = np.zeros(rows, dtype=np.bool_)

    def step(self, meant: np.ndarray, now: np.ndarray, omitted: np.ndarray) -> np.ndarray:
        skip = omitted[:, None]
        if self.wrap_frames > 0:
            differs = (now != meant).any(axis=1)
            self.differs_for = np.where(
                skip[:, 0], self.differs_for, np.where(differs, self.differs_for + 1, 0)
            )
            self.wrapped |= self.differs_for >= self.wrap_frames
        changed = now != self.sent
        self.unchanged = np.where(skip, self.unchanged, np.where(changed, 0, self.unchanged + 1))
        self.intended_then = np.where(changed & ~skip, meant, self.intended_then)
        self.sent = np.where(skip, self.sent, now)
        if self.stuck_frames > 0:
            stuck = (
                (self.unchanged >= self.stuck_frames)
                & (np.abs(meant - self.intended_then) >= self.stuck_lsb)
                & (now > 0)
                & (now < self.top)
            )
            self.stuck |= (stuck & ~skip).any(axis=1)
        return self.stuck | self.wrapped


@pytest.mark.parametrize(("wrap", "stuck"), [(0, 0), (2, 0), (0, 3), (2, 3)])
def test_the_compiled_read_back_is_the_numpy_one(wrap: int, stuck: int) -> None:
    """Random streams of 600 processors over 60 frames (words that hold, step, wrap to the rails
    and differ from the intended ones; omitted frames): the same latches and state every frame."""
    rng = np.random.default_rng(11)
    rows, n = 600, 4
    chk = GainOutputCheck(rows, n, bits=12, stuck_frames=stuck, stuck_lsb=2, wrap_frames=wrap)
    ref = _ReadBackNumpy(rows, n, wrap, stuck, 2)
    meant = rng.integers(0, 4096, (rows, n))
    sent = meant.copy()
    counts = []
    for _ in range(60):
        meant = np.clip(meant + rng.integers(-2, 3, (rows, n)) * (rng.random((rows, n)) < 0.3),
                        0, 4095)  # fmt: skip
        fresh = rng.random((rows, n)) < 0.6
        sent = np.where(fresh, meant, sent)  # some words stick
        sent = np.where(rng.random((rows, n)) < 0.02, meant + 1, sent)  # some differ
        sent = np.where(rng.random((rows, n)) < 0.02, 0, sent)  # some at a rail
        omitted = rng.random(rows) < 0.05
        got = chk.read_back(meant, sent, omitted)
        want = ref.step(meant, sent, omitted)
        assert np.array_equal(got, want)
        for name in ("sent", "unchanged", "intended_then", "differs_for"):
            assert np.array_equal(getattr(chk, name), getattr(ref, name)), name
        counts.append(int(got.sum()))
    # the latches rise through the run (not all at once, not never), and never with both off
    if (wrap, stuck) == (0, 0):
        assert counts == [0] * 60
    else:
        assert counts == sorted(counts) and any(0 < c < rows // 2 for c in counts), counts


def test_read_back_refuses_words_of_another_shape() -> None:
    chk = _check()
    with pytest.raises(DimensionError, match=r"intended, sent: expected \(3, 4\), got \(3, 5\)"):
        chk.read_back(np.zeros((3, 5), np.int64), np.zeros((3, 5), np.int64), np.zeros(3, bool))


# -- the small-gain ratio -------------------------------------------------------------------
@pytest.fixture(scope="module")
def loop_bound() -> tuple[SmallGainBound, np.ndarray]:
    """The ratio on the loop's own model (actuator ``1/(tau s + 1)``, the one
    :func:`triplex.loop.closed_loop.closed_loop_poles` integrates), gains passed as gains."""
    cfg = reference_config()
    design = solve_hdc_gains(cfg).gains
    return small_gain_bound(cfg, design, lambda g: np.asarray(g, dtype=np.float64)), design


def test_the_design_gains_have_ratio_zero(loop_bound: tuple[SmallGainBound, np.ndarray]) -> None:
    bound, design = loop_bound
    assert bound.ratio(design.reshape(1, 4)).tolist() == [0.0]


@pytest.mark.parametrize("direction", [(1, 0, 0, 0), (0, 1, 0, 0), (1, 1, 1, 1), (-1, 1, -1, 1)])
def test_gains_at_a_ratio_below_one_give_a_stable_loop(
    loop_bound: tuple[SmallGainBound, np.ndarray], direction: tuple[int, ...]
) -> None:
    """The small-gain theorem on this loop: along a direction of relative gain errors (either
    sign), the gains whose ratio is 0.25, 0.5, 0.75 and 0.99 all give a stable loop
    (``closed_loop_poles``, the exact discrete closed loop)."""
    bound, design = loop_bound
    cfg = reference_config()
    x = np.asarray(direction, dtype=np.float64).reshape(2, 2) * np.abs(design)
    unit = float(bound.ratio((design + x).reshape(1, 4))[0])
    for sign in (1.0, -1.0):
        for r in (0.25, 0.5, 0.75, 0.99):
            g = design + sign * x * (r / unit)
            assert float(bound.ratio(g.reshape(1, 4))[0]) == pytest.approx(r, rel=1e-12)
            assert closed_loop_poles(cfg, g).stable, (sign, r)


def test_the_ratio_is_not_vacuous_the_loop_goes_unstable_beyond_one(
    loop_bound: tuple[SmallGainBound, np.ndarray],
) -> None:
    """Along ``K_op,1`` raised (less negative), the loop goes unstable: the first unstable
    gains on a scan in steps of 0.05 of the ratio lie at a ratio of 2.65."""
    bound, design = loop_bound
    cfg = reference_config()
    x = np.zeros((2, 2))
    x[0, 0] = abs(design[0, 0])
    unit = float(bound.ratio((design + x).reshape(1, 4))[0])
    first = next(
        r for r in np.arange(0.05, 5.0, 0.05)
        if not closed_loop_poles(cfg, design + x * (r / unit)).stable
    )  # fmt: skip
    assert first == pytest.approx(2.65, abs=1e-9)


def test_the_plausibility_limit_is_a_strict_bound() -> None:
    """A processor withholds when the ratio of its intended words is above ``limit``: at the
    ratio itself it sends, one ulp below it withholds (latched), one ulp above it sends."""
    s = reference_system()
    cfg = s.loop
    design = solve_hdc_gains(cfg, servo_response(s.servo))
    ch = Channel(s, 1, FaultInjector([], 1), ids=(0,))
    bound = small_gain_bound(cfg, design.gains, ch.codec.decode, servo_response(s.servo))
    words = np.array([[2048 - 300, 2048 + 180, 0, 0]], dtype=np.int64)
    r = float(bound.ratio(words)[0])
    assert 0.1 < r < 0.2
    results = []
    for limit in (np.nextafter(r, 0.0), r, np.nextafter(r, 1.0)):
        chk = GainOutputCheck(
            1, 4, bits=12, stuck_frames=0, stuck_lsb=1, wrap_frames=1, bound=bound, limit=limit
        )
        first = bool(chk.plausible(words)[0])
        later = bool(chk.plausible(np.full((1, 4), 2048, dtype=np.int64))[0])
        results.append((first, later))
    assert results == [(True, True), (False, False), (False, False)]


def test_an_infinite_limit_turns_the_plausibility_check_off() -> None:
    """``plausibility_limit = inf``: no bound is built, and words of any ratio are sent (``K_op``
    at the bottom rail, ``C_op`` at the top, both harmonics: a ratio of 0.504, the largest of
    the 16 corners of the words' span, just above the default limit 0.5, which withholds
    them)."""
    rails = np.tile(np.array([0, 4095, 0, 4095], dtype=np.int64), (3, 1))
    on = Channel(reference_system(), 1, FaultInjector([], 1))
    assert on._check.bound is not None and on._check.plausible(rails).all()
    off = dataclasses.replace(reference_system(), plausibility_limit=math.inf)
    ch = Channel(off, 1, FaultInjector([], 1))
    assert ch._check.bound is None and not ch._check.plausible(rails).any()


def test_the_limit_lowering_k_op_1_alone_is_tight(
    loop_bound: tuple[SmallGainBound, np.ndarray],
) -> None:
    """Along ``K_op,1`` lowered (more negative) the first unstable gains on a scan in steps of
    0.05 of the ratio are at a ratio of 1.05: the small-gain bound is nearly tight there."""
    bound, design = loop_bound
    cfg = reference_config()
    x = np.zeros((2, 2))
    x[0, 0] = -abs(design[0, 0])
    unit = float(bound.ratio((design + x).reshape(1, 4))[0])
    first = next(
        r for r in np.arange(0.05, 5.0, 0.05)
        if not closed_loop_poles(cfg, design + x * (r / unit)).stable
    )  # fmt: skip
    assert first == pytest.approx(1.05, abs=1e-9)


# -- the identified plant -------------------------------------------------------------------
H = np.array([0.8 * np.exp(-0.6j), 0.5 * np.exp(-1.1j)])
W = np.array([135.72, 271.44])
DESIGN = np.array([[-1.0e5, -800.0], [-5.0e4, -900.0]])


def _plant(mu: float = 0.5) -> IdentifiedPlant:
    """Gains passed as gains (``encode`` and ``decode`` the identity on ``(R, n, 2)``), no
    rounding dead band (the real codec's is tested on a channel's own check)."""
    same = lambda g: np.asarray(g, dtype=np.float64)  # noqa: E731
    return IdentifiedPlant(H, W, 2e-5, mu, 0.0, DESIGN, same, same, rounding=0)


def _words(g: np.ndarray) -> np.ndarray:
    """Complex gains ``(R, 2)`` as the ``(R, 4)`` "words" of the identity codec."""
    return np.stack([g.real, g.imag / W], axis=-1).reshape(len(g), 4)


GV = np.array([[-1.0e5 - 1.0e5j, -5.0e4 - 2.4e5j]])
Q = np.array([[300.0 + 400.0j, -20.0 + 10.0j]])
D = np.array([[1.8e-3, 1e-4]])
YES, NO = np.array([True]), np.array([False])


def test_the_identifiers_step_at_an_update_is_plausible_and_nothing_else_is() -> None:
    """From any gains (the voted ones, or 1234 off them: a healthy processor after a
    corruption entered the vote), the identifier's step ``-mu q / H`` at an update is what the
    law gives: ratio 0 (to rounding). The same step where none is due (between updates, or
    with adaptation held) moves the numerator by ``mu |q|``: that share of ``|A|``."""
    step = -0.5 * Q / H
    for prev in (GV, GV + 1234.0):
        r = _plant().ratio(_words(prev + step), _words(prev), _words(GV), Q * D, D, True, YES)
        assert abs(float(r[0])) < 1e-12
    a = np.abs(Q[0] - H * GV[0])
    expected = (0.5 * np.abs(Q[0]) / a).max()
    for updated, adapt in ((False, YES), (True, NO)):
        r = _plant().ratio(_words(GV + step), _words(GV), _words(GV), Q * D, D, updated, adapt)
        assert float(r[0]) == pytest.approx(expected, rel=1e-12)


def test_a_jump_is_the_share_of_the_plant_it_moves() -> None:
    """A jump ``c`` between updates: ratio ``|H c| / |A|`` at an excited harmonic, ``A = q -
    H g_v``; at an unexcited one (``|D|`` at ``min_excitation`` exactly, not above it) the jump
    relative to the design gain, ``|c| / |g_design|``."""
    d = np.array([[1.8e-3, 2e-5]])
    c = np.array([[150.0 - 80.0j, 0.0]])
    r = float(_plant().ratio(_words(GV + c), _words(GV), _words(GV), Q * d, d, False, YES)[0])
    assert r == pytest.approx(abs(H[0] * c[0, 0]) / abs(Q[0, 0] - H[0] * GV[0, 0]), rel=1e-12)
    c2 = np.array([[0.0, 90.0 + 300.0j]])
    r2 = float(_plant().ratio(_words(GV + c2), _words(GV), _words(GV), Q * d, d, False, YES)[0])
    ref = abs(DESIGN[1, 0] + 1j * W[1] * DESIGN[1, 1])
    assert r2 == pytest.approx(abs(c2[0, 1]) / ref, rel=1e-12)


def test_the_identified_limit_is_a_strict_bound_and_the_first_frame_has_no_change() -> None:
    """The jump's ratio ``r`` (integer "words": ``K_op`` 3000 up, ``C_op`` 12 down at the first
    harmonic, between updates): a limit at ``r`` sends, one ulp below withholds; the first
    frame (no frame before) sends whatever it intends."""
    gv = np.array([[-100000, -700, -50000, -900]], dtype=np.int64)
    jump = gv + np.array([[3000, -12, 0, 0]], dtype=np.int64)
    d = np.array([[1.8e-3, 0.0]])
    r = float(_plant().ratio(jump, gv, gv, Q * d, d, False, YES)[0])
    assert 0.01 < r < 0.05
    out = []
    for limit in (np.nextafter(r, 0.0), r):
        chk = GainOutputCheck(1, 4, bits=12, stuck_frames=0, stuck_lsb=1, wrap_frames=0,
                              plant=_plant(), plant_limit=limit)  # fmt: skip
        first = bool(chk.identified(gv, gv, Q * d, d)[0])
        second = bool(chk.identified(jump, gv, Q * d, d)[0])
        out.append((first, second))
    assert out == [(False, True), (False, False)]


def test_a_word_at_a_rail_may_stay_there_or_move_as_far_as_the_law_from_the_rail() -> None:
    """The codec saturates, the identifier does not: ``K_op,1``'s word at the bottom rail (0)
    the frame before, an update stepping ``K_op,1`` up by 200 N/m (8 LSB from the rail): the
    intended word may stay at 0 or go to any word up to the law's (ratio 0); one LSB beyond it
    is the rounding (ratio 0), two are judged (ratio > 0)."""
    s = reference_system()
    ch = Channel(s, 1, FaultInjector([], 1), ids=(0,))
    plant = ch._check.plant
    assert plant is not None
    prev = np.array([[0, 2048, 2048, 2048]], dtype=np.int64)
    ident = ch._ident
    assert ident is not None
    h = np.asarray(ident.config.secondary_path)
    q = np.array([[-200.0 * h[0] / ident.config.mu, 0.0]])
    d = np.array([[1.8e-3, 0.0]])
    law = plant._law(prev, np.array([[200.0 + 0j, 0.0]]))
    assert law[0].tolist()[1:] == [2048, 2048, 2048] and 5 <= law[0, 0] <= 10
    ratios = []
    for k1 in (0, int(law[0, 0]) // 2, int(law[0, 0]), int(law[0, 0]) + 1, int(law[0, 0]) + 2):
        w = prev.copy()
        w[0, 0] = k1
        ratios.append(float(plant.ratio(w, prev, prev, q * d, d, True, YES)[0]))
    assert ratios[:4] == [0.0, 0.0, 0.0, 0.0] and ratios[4] > 0.0


def test_a_word_within_one_lsb_of_the_law_is_its_rounding_two_are_judged() -> None:
    """The channel's own check (the real codec): between updates the law keeps every word;
    an intended word 1 LSB off it (either way, any word) has ratio 0 exactly, 2 LSB off the
    ratio of 1 LSB (the dead band is 1 LSB, not more)."""
    s = reference_system()
    ch = Channel(s, 1, FaultInjector([], 1), ids=(0,))
    plant = ch._check.plant
    assert plant is not None
    prev = np.array([[1500, 2100, 1800, 2300]], dtype=np.int64)
    q = np.array([[300.0 + 400.0j, -20.0 + 10.0j]])
    d = np.array([[1.8e-3, 1e-4]])
    for j in range(4):
        for sign in (1, -1):
            ratios = []
            for lsb in (1, 2):
                w = prev.copy()
                w[0, j] += sign * lsb
                ratios.append(float(plant.ratio(w, prev, prev, q * d, d, False, YES)[0]))
            one = prev.copy()
            one[0, j] += sign
            assert ratios[0] == 0.0 and ratios[1] > 0.0
            # 2 LSB off is judged as 1 LSB off would be without the band
            bare = IdentifiedPlant(
                plant._h, plant._w, plant._min, plant._mu, plant._leak, ch._design.gains,
                plant._encode, plant._decode, rounding=0,
            )  # fmt: skip
            ref = float(bare.ratio(one, prev, prev, q * d, d, False, YES)[0])
            assert ratios[1] == pytest.approx(ref, rel=1e-12)


@pytest.mark.slow
def test_a_compute_fault_with_two_processors_left_is_withheld_or_masked() -> None:
    """Processor 1 omitted from 0.5 s; processor 2's identification corrupted at 1.2 s (the
    gains converged). 1.5e-3 design gains and more (6 LSB): its own check withholds it at the
    onset frame, the node isolates it by omission 1.5 ms later and processor 3 runs alone
    (SIMPLEX); 5e-4 and 1e-3 (2 and 4 LSB, far below the voter's 24 LSB): not withheld,
    masked (DEGRADED, the two words' mean). Processor 3 is never isolated; isolation stays
    above 80 dB."""
    sizes = np.array([5e-4, -1e-3, 1.5e-3, -5e-3, 0.02, -0.1, 0.4])
    f = [Fault("controller", 2, "compute", at=1.2, size=sizes),
         Fault("controller", 1, "omission", at=0.5)]  # fmt: skip
    m = simulate(reference_system(), f, duration=1.7, seeds=range(len(sizes))).metrics
    caught = np.abs(sizes) >= 1.5e-3
    assert (m["controller.2.isolated"] == caught).all()
    np.testing.assert_array_equal(m["controller.2.isolated_at"][caught], 1.2015)
    assert not m["controller.3.isolated"].any()
    status = [VoterStatus(int(v)) for v in m["controller.status"]]
    assert status == [VoterStatus.SIMPLEX if c else VoterStatus.DEGRADED for c in caught]
    assert m["isolation_db"].min() > 80.0


# -- the compute fault ----------------------------------------------------------------------
def test_compute_adds_size_design_gains_to_every_gain_of_its_channel_while_active() -> None:
    design = np.array([[-1.0e5, -800.0], [-5.0e4, -900.0]])
    gains = np.broadcast_to(design[None, :, :, None], (2, 2, 2, 3)).copy()
    inj = FaultInjector([Fault("controller", 2, "compute", at=[0.1, 1.0], size=-0.25)], 2)
    out = inj.compute(0.5, gains, design)
    np.testing.assert_array_equal(out[0, :, :, 1], design - 0.25 * np.abs(design))
    np.testing.assert_array_equal(out[0, :, :, [0, 2]], gains[0, :, :, [0, 2]])
    np.testing.assert_array_equal(out[1], gains[1])
    # the process engine's one-channel layout: channel 2 is column 0
    one = inj.compute(0.5, gains[..., 1:2], design, channels=(1,))
    np.testing.assert_array_equal(one[0, :, :, 0], out[0, :, :, 1])


@pytest.mark.parametrize("size", [0.0, 0.5000001, -0.6])
def test_compute_size_out_of_range_is_refused(size: float) -> None:
    with pytest.raises(FaultError, match="size"):
        Fault("controller", 1, "compute", at=0.0, size=size)


def test_a_compute_fault_moves_the_intended_words_and_the_wrap_around_cannot_see_it() -> None:
    """0.05 design gains on channel 1 from frame 0: every intended word of processor 1 is 0.05
    / span = 10 % of the full scale (204.8 LSB) above the design word, rounded to 205; its sent
    words equal them (the read-back sees nothing), processors 2 and 3 send the design words."""
    s = dataclasses.replace(reference_system(), identify=False)
    inj = FaultInjector([Fault("controller", 1, "compute", at=0.0, size=0.05)], 1)
    ch = Channel(s, 1, inj)
    intended = ch._intended(0.0)
    assert intended[0, :, 0].tolist() == [2048 + 205] * 4
    assert intended[0, :, 1:].tolist() == [[2048, 2048]] * 4
    words = inj.controller(0.0, intended)
    ch._check_gain_output(intended, words, np.zeros((1, 3), dtype=np.bool_))
    assert not ch._withheld.any()


# -- configuration --------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("wrap_frames", -1, "wrap_frames"),
        ("wrap_frames", 1.5, "wrap_frames"),
        ("plausibility_limit", 0.0, "plausibility_limit: expected a ratio > 0"),
        ("plausibility_limit", -1.0, "plausibility_limit"),
        ("plausibility_limit", math.nan, "plausibility_limit"),
        ("plausibility_limit", "x", "plausibility_limit"),
    ],
)
def test_bad_plane_2_fields_name_themselves(field: str, value: Any, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        dataclasses.replace(reference_system(), **{field: value})
