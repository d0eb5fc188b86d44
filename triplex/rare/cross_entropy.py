"""Choosing a tilt by the cross-entropy method (multilevel, on the largest statistic reached).

The best importance density for ``P_p(S(z) >= gamma)`` is ``p(z | S >= gamma)``; the
cross-entropy method (Rubinstein & Kroese, *The Cross-Entropy Method*, Springer 2004, ch. 2-3;
de Boer, Kroese, Mannor & Rubinstein, "A tutorial on the cross-entropy method", Ann. Oper. Res.
134, 2005) picks the member of a parametric family closest to it in Kullback-Leibler
divergence, estimated from samples. The event is too rare to be seen at first, so the level
rises in stages: at stage ``t`` runs are drawn under the current tilt ``v_{t-1}``, the level is
``gamma_t = min(gamma, the (1 - rho) quantile of the scores)``, and the new parameter is the
maximum-likelihood fit of the family to the runs with ``S >= gamma_t``, each weighted by its
``p / q_{t-1}``. It stops once ``gamma_t = gamma`` (after that stage's fit).

The family here: a constant mean shift ``v`` (d,) (and optionally a scale ``s`` (d,)) of the
noise on steps ``start .. stop - 1``, the standard normal elsewhere. For it the fit is closed
form (the Gaussian's maximum likelihood, weighted): ``v`` = the weighted mean over the elite runs
of each run's mean of ``z'`` over the interval, ``s^2`` the weighted mean of ``(z' - v)^2`` there.
Why this parametrisation for a GLR false alarm: the test alarms when a constant jump fits the
end of its window well, and the likeliest noise that makes it do so is a constant shift of the
last samples (:func:`triplex.rare.glr.jump_tilt` gives it in closed form for ``G = I``); one
amplitude per noise component over the window before the end is the family that contains that
point, with ``d`` parameters, which a few hundred elite runs fit well. A free mean per step
(``n d`` parameters) would need far more. For a missed detection the interval is the fault's
delay window and the fit finds the shift that cancels the fault.

A symmetric event (a GLR statistic is the same for ``z`` and ``-z``) has elites of both signs
whose mean is near zero: ``mirror`` draws from the two mirror images, half each, and folds each
elite's interval mean onto the side of the current shift (of the first component at the start).
An event symmetric under exchanging two noise components ``(i, j)`` (a sensor fault missed
because either of the sensor's two pairs stays quiet: the other two sensors play the same part)
has elites near two images, and their mean lies between them, where neither is: ``exchange``
draws from the shift and its exchanged image, half each, and folds each elite's interval mean
onto the side with component ``i`` at most component ``j``.

The tilt found is then used on **fresh** runs (other seeds): the estimate is unbiased whatever
the tilt, the stages only choose it. Subset simulation (Au & Beck 2001) was the alternative; it
needs a Markov chain per level in the whole run's noise (a system run cannot be restarted from a
state mid-chain cheaply), while a tilt is one shifted draw per run, which the system's noise
streams can apply as they draw (the integration proposal in ``docs/explanation/rare-events.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import FloatArray, check_int
from triplex.errors import ConfigError, DimensionError
from triplex.rare.sampling import Score
from triplex.rare.tilt import Tilt, run_seeds, tilted_normals

__all__ = ["CrossEntropy", "CrossEntropyResult", "cross_entropy"]


@dataclass(frozen=True)
class CrossEntropy:
    """Settings of :func:`cross_entropy`.

    ``runs`` per stage; ``rho`` the elite fraction; ``max_stages``; ``smoothing`` ``alpha`` in
    ``v_t = alpha v_hat + (1 - alpha) v_{t-1}`` (1: none); ``fit_scale`` also fits a scale;
    ``mirror`` draws from both mirror images (a sign-symmetric event); ``exchange`` ``(i, j)``
    from the shift and its image with noise components ``i`` and ``j`` exchanged (an event
    symmetric under the exchange; module docstring); ``chunk`` runs per
    batch; ``first_stage`` the seed stage of the first stage (stage ``t`` uses
    ``run_seeds(entropy, runs, first_stage + t)``; keep the estimate's stage outside).
    """

    runs: int = 2000
    rho: float = 0.1
    max_stages: int = 30
    smoothing: float = 1.0
    fit_scale: bool = False
    mirror: bool = False
    exchange: tuple[int, int] | None = None
    chunk: int = 4096
    first_stage: int = 1

    def __post_init__(self) -> None:
        check_int(self.runs, "runs", 2)
        check_int(self.max_stages, "max_stages", 1)
        check_int(self.chunk, "chunk", 1)
        check_int(self.first_stage, "first_stage", 0)
        if not 0.0 < self.rho < 1.0 or self.rho * self.runs < 1.0:
            raise ConfigError(
                f"rho: expected a fraction in (0, 1) with rho * runs >= 1, got {self.rho!r}"
            )
        if self.exchange is not None and (
            len(self.exchange) != 2 or self.exchange[0] == self.exchange[1]
            or min(self.exchange) < 0
        ):  # fmt: skip
            raise ConfigError(
                f"exchange: expected two distinct noise components (i, j), got {self.exchange!r}"
            )
        if not 0.0 < self.smoothing <= 1.0:
            raise ConfigError(f"smoothing: expected a number in (0, 1], got {self.smoothing!r}")


class CrossEntropyResult(NamedTuple):
    """What :func:`cross_entropy` found: ``tilt`` (mirrored if asked), its ``shift`` and
    ``scale`` (d,), the ``levels`` of the stages, the pilot ``runs`` spent, and whether the
    last level ``reached`` the target."""

    tilt: Tilt
    shift: FloatArray
    scale: FloatArray
    levels: tuple[float, ...]
    runs: int
    reached: bool


def _exchanged(x: FloatArray, pair: tuple[int, int]) -> FloatArray:
    """``x`` (..., d) with its last axis' components ``pair`` exchanged."""
    out = np.array(x, dtype=np.float64)
    i, j = pair
    out[..., [i, j]] = out[..., [j, i]]
    return out


def _tilt(start: int, stop: int, v: FloatArray, s: FloatArray, cfg: CrossEntropy) -> Tilt:
    sc = s if cfg.fit_scale else None
    t = Tilt.shift_over(start, stop, v, sc)
    if cfg.exchange is not None:
        image = Tilt.shift_over(start, stop, _exchanged(v, cfg.exchange),
                                None if sc is None else _exchanged(sc, cfg.exchange))  # fmt: skip
        t = Tilt.mixture([t, image])
    return t.mirrored() if cfg.mirror else t


def _stage_sums(
    score: Score, tilt: Tilt, steps: int, seeds: list[np.random.SeedSequence], lo: int,
    hi: int, chunk: int,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """Scores, log weights and each run's interval means of ``z'`` and ``z'^2``."""
    s_all, lw_all, m1_all, m2_all = [], [], [], []
    for c in range(0, len(seeds), chunk):
        d = tilted_normals(seeds[c : c + chunk], steps, tilt.width, tilt)
        s = np.asarray(score(d.z), dtype=np.float64)
        if s.shape != (d.z.shape[0],):
            raise DimensionError(f"score: expected one number per run, shape ({d.z.shape[0]},)")
        win = d.z[:, lo:hi]
        s_all.append(s)
        lw_all.append(d.log_weight)
        m1_all.append(win.mean(axis=1))
        m2_all.append((win * win).mean(axis=1))
    cat = np.concatenate
    return cat(s_all), cat(lw_all), cat(m1_all), cat(m2_all)


def cross_entropy(
    score: Score,
    level: float,
    steps: int,
    start: int,
    stop: int,
    *,
    width: int = 1,
    settings: CrossEntropy | None = None,
    entropy: int = 0,
    initial: ArrayLike | None = None,
) -> CrossEntropyResult:
    """Fit a tilt toward ``score >= level`` by multilevel cross-entropy (module docstring):
    a shift (and scale) of the ``width`` noise components on steps ``start .. stop - 1`` of
    runs of ``steps`` steps, starting from ``initial`` (default zero).

    >>> import numpy as np
    >>> res = cross_entropy(lambda z: z[:, :, 0].sum(axis=1) / 2.0, 3.0, 4, 0, 4,
    ...                     settings=CrossEntropy(runs=500), entropy=1)
    >>> res.reached, 1.5 < float(res.shift[0]) < 1.9  # E[z | mean of 4 >= 1.5] = 1.64
    (True, True)
    """
    cfg = CrossEntropy() if settings is None else settings
    n = check_int(steps, "steps", 1)
    if not 0 <= start < stop <= n:
        raise ConfigError(f"start, stop: expected 0 <= start < stop <= steps, got {start}, {stop}")
    if not math.isfinite(level):
        raise ConfigError(f"level: expected a finite number, got {level!r}")
    v = np.zeros(width) if initial is None else np.array(initial, dtype=np.float64).reshape(-1)
    if v.shape != (width,):
        raise DimensionError(f"initial: expected shape ({width},), got {v.shape}")
    if cfg.exchange is not None and max(cfg.exchange) >= width:
        raise ConfigError(
            f"exchange: expected noise components below the width {width}, got {cfg.exchange}"
        )
    s = np.ones(width)
    levels: list[float] = []
    spent = 0
    for t in range(cfg.max_stages):
        tilt = _tilt(start, stop, v, s, cfg)
        seeds = run_seeds(entropy, cfg.runs, cfg.first_stage + t)
        sc, lw, m1, m2 = _stage_sums(score, tilt, n, seeds, start, stop, cfg.chunk)
        spent += cfg.runs
        q = float(np.sort(sc)[math.ceil((1.0 - cfg.rho) * cfg.runs) - 1])
        gamma = min(q, level)
        levels.append(gamma)
        elite = sc >= gamma
        w = np.exp(lw[elite] - lw[elite].max())
        e1 = m1[elite]
        if cfg.mirror:
            ref = v if (v != 0.0).any() else np.ones(width)
            e1 = e1 * np.where(e1 @ ref < 0.0, -1.0, 1.0)[:, None]
        m2e = m2[elite]
        if cfg.exchange is not None:
            i, j = cfg.exchange
            flip = (e1[:, i] > e1[:, j])[:, None]
            e1 = np.where(flip, _exchanged(e1, cfg.exchange), e1)
            m2e = np.where(flip, _exchanged(m2e, cfg.exchange), m2e)
        v_hat = (w[:, None] * e1).sum(axis=0) / w.sum()
        if cfg.fit_scale:
            var = (w[:, None] * (m2e - 2.0 * v_hat * e1 + v_hat**2)).sum(axis=0) / w.sum()
            s = cfg.smoothing * np.sqrt(np.maximum(var, 1e-12)) + (1.0 - cfg.smoothing) * s
        v = cfg.smoothing * v_hat + (1.0 - cfg.smoothing) * v
        if gamma >= level:
            break
    return CrossEntropyResult(
        _tilt(start, stop, v, s, cfg), v, s, tuple(levels), spent, levels[-1] >= level
    )
