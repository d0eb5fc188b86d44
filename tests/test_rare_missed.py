"""The cross-entropy tilt of a sensor fault's missed detection (:mod:`triplex.rare.missed`) and
the exchange symmetry it needs (``CrossEntropy.exchange``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats

from triplex.errors import ConfigError
from triplex.rare import CrossEntropy, cross_entropy, estimate_event
from triplex.rare.missed import MISSED_LEVEL, SensorMiss, miss_score, missed_detection_tilt
from triplex.sensors.monitor import SensorMonitorConfig


def _miss(**kw: object) -> SensorMiss:
    args: dict[str, object] = dict(channel=1, kind="bias", amount=1e-5, at=0.1, until=None,
                                   delay=0.05, rate_hz=2000.0, frames=400)  # fmt: skip
    args.update(kw)
    return SensorMiss(**args)  # type: ignore[arg-type]


def test_the_window_runs_from_the_onset_to_the_last_frame_within_the_delay() -> None:
    """Frame k is at k / rate: at 0.1 s, 2 kHz, the onset is frame 200 and a detection at
    0.15 s (frame 300, exactly the delay) is in time, so the window ends after it."""
    m = _miss()
    assert (m.onset, m.stop) == (200, 301)
    assert _miss(at=0.10025).onset == 201  # half a frame late: the next frame
    assert _miss(at=0.1005).onset == 201  # on a frame: that frame
    assert _miss(delay=0.0495).stop == 300  # just short of frame 300
    assert _miss(delay=0.2).stop == 400  # no later than the run's end


def test_a_fault_that_ends_in_the_window_is_shifted_against_while_it_lasts() -> None:
    """``until`` 0.12 s: present on frames 200 .. 239, so the shift ends at 240 (a shift past the
    fault's end would be a jump of its own), while a detection still counts to frame 300."""
    m = _miss(until=0.12)
    assert (m.onset, m.shift_stop, m.stop) == (200, 240, 301)
    assert _miss(until=0.12025).shift_stop == 241  # half a frame later: one frame more
    assert _miss(until=0.5).shift_stop == 301  # past the window: the window
    assert _miss().shift_stop == 301


def test_the_offsets_are_the_fault_on_its_frames() -> None:
    b = _miss().offsets()
    assert b.shape == (301,) and (b[:200] == 0.0).all() and (b[200:] == 1e-5).all()
    u = _miss(until=0.12).offsets()  # present on frames 200 .. 239
    assert (u[200:240] == 1e-5).all() and (u[240:] == 0.0).all() and (u[:200] == 0.0).all()
    d = _miss(kind="drift", amount=0.02).offsets()  # 0.02 m/s from zero at the onset
    assert d[200] == 0.0 and math.isclose(d[300], 0.02 * 0.05, rel_tol=1e-12)
    assert (d[:201] == 0.0).all() and (np.diff(d[200:]) > 0).all()


@pytest.mark.parametrize(
    ("kw", "field"),
    [({"channel": 4}, "channel"), ({"kind": "stuck"}, "kind"), ({"amount": 0.0}, "amount"),
     ({"delay": 0.0}, "delay"), ({"at": 0.2}, "at"), ({"at": 0.19951}, "at"),
     ({"until": 0.1}, "until")],
)  # fmt: skip
def test_a_bad_miss_is_refused(kw: dict[str, object], field: str) -> None:
    with pytest.raises(ConfigError, match=f"^{field}: expected"):
        _miss(**kw)


def _config() -> SensorMonitorConfig:
    return SensorMonitorConfig(window=50, harmonics=(), variance_test=False, lsb=0.0,
                               analytical=False)  # fmt: skip


def test_the_score_is_the_smaller_pair_of_the_sensor_at_its_worst_frame() -> None:
    """No noise: a 2-sigma bias on sensor 2 makes pairs (1, 2) and (2, 3) equal and (3, 1)
    zero; the score is minus their largest value over the window, and sensor 1's score (its
    pairs (1, 2) and (3, 1)) is zero at every frame, so -0."""
    cfg = _config()
    m = _miss(channel=2, frames=310)
    s = miss_score(cfg, m)(np.zeros((1, 310, 3)))
    from triplex.rare.glr import monitor_trace

    z = np.zeros((1, 301, 3))
    z[0, :, 1] += m.offsets() / cfg.noise_std
    stat = monitor_trace(cfg, z).pair_statistic[0]
    assert s[0] == -stat[200:301, 0].max() and stat[200:301, 0].max() == stat[200:301, 1].max()
    assert s[0] < -1.0  # noiseless, it is detected
    assert miss_score(cfg, _miss(channel=2, amount=1e-12))(np.zeros((1, 301, 3)))[0] > -1e-6


def test_the_fit_quiets_one_pair_and_its_image_the_other() -> None:
    """A 2-sigma bias on sensor 1 for 50 ms on a monitor of window 50: the fit moves sensor 1
    against its fault and sensor 3 with it, the mixture holds the image with sensors 2 and 3
    exchanged, and the estimate under it (1.09e-12) rests on 22.6 effective event runs of 399
    in 2000 runs. (The fit without the exchange takes the other image, sensor 2 with the fault,
    and its estimate from the same runs is 6.5e-13 with 9.2 effective event runs: the half of
    the misses it does not aim at left to the defensive runs.) Cached: the second call is the
    same object."""
    cfg = _config()
    m = _miss()
    fit = missed_detection_tilt(cfg, m, runs=1000, entropy=3)
    assert fit is missed_detection_tilt(cfg, m, runs=1000, entropy=3)
    v = fit.shift
    assert fit.reached and v[0] < -0.2 and v[1] < v[2] and v[2] > 0.2, v
    assert fit.tilt.components == 2 and np.array_equal(fit.tilt.shift[1], v[[0, 2, 1]])
    e = estimate_event(miss_score(cfg, m), MISSED_LEVEL, fit.tilt.defensive(0.1), m.stop, 2000,
                       entropy=4)  # fmt: skip
    assert e.ess_events > 20 and 1e-13 < e.p < 1e-11, e


def test_exchange_fits_one_image_of_a_two_mode_event() -> None:
    """Event: the larger of two components' means over 10 samples >= 1.2, the union of two
    half-spaces, P = 1 - (1 - Q)^2 with Q the one-mean tail. Folded onto component 0 at most
    component 1, the fit is (0, inverse Mills ratio) within 0.05 and 3 %; the mixture with its
    image gives an interval that covers the exact P, to a relative error under 10 %. Without
    the exchange the fit takes one image (1.27, 0.01) and the estimate from the same runs is
    half the exact P (0.505 of it), with an interval of +/- 5 % that excludes it: confidently
    wrong, the failure the exchange removes."""
    n, c = 10, 1.2
    r = c * math.sqrt(n)
    best = scipy.stats.norm.pdf(r) / scipy.stats.norm.sf(r) / math.sqrt(n)
    q = float(scipy.stats.norm.sf(r))
    exact = 1.0 - (1.0 - q) ** 2

    def score(z: np.ndarray) -> np.ndarray:
        out: np.ndarray = z.mean(axis=1).max(axis=1)
        return out

    res = cross_entropy(score, c, n, 0, n, width=2,
                        settings=CrossEntropy(exchange=(0, 1)), entropy=3)  # fmt: skip
    assert res.reached and res.tilt.components == 2
    assert abs(float(res.shift[0])) < 0.05 and abs(float(res.shift[1]) - best) < 0.03 * best
    e = estimate_event(score, c, res.tilt, n, 2000, entropy=4)
    assert e.interval[0] <= exact <= e.interval[1] and e.rel_error < 0.10, (e, exact)
    plain = cross_entropy(score, c, n, 0, n, width=2, entropy=3)
    assert abs(float(plain.shift[0]) - best) < 0.03 * best and abs(float(plain.shift[1])) < 0.05
    f = estimate_event(score, c, plain.tilt, n, 2000, entropy=4)
    assert f.interval[1] < 0.6 * exact and f.interval[0] > 0.4 * exact, (f, exact)


@pytest.mark.parametrize("pair", [(0, 0), (0, -1), (1,)])
def test_a_bad_exchange_is_refused(pair: tuple[int, ...]) -> None:
    with pytest.raises(ConfigError, match="exchange: expected two distinct"):
        CrossEntropy(exchange=pair)  # type: ignore[arg-type]


def test_an_exchange_beyond_the_width_is_refused() -> None:
    with pytest.raises(ConfigError, match="exchange: expected noise components below the width 2"):
        cross_entropy(lambda z: z[:, 0, 0], 1.0, 5, 0, 5, width=2,
                      settings=CrossEntropy(exchange=(0, 2)))  # fmt: skip
