"""Tilted Gaussian noise streams and each run's exact likelihood ratio (importance sampling).

A run's noise is ``z`` (n, d), standard normal (``p``), drawn from its own
:class:`numpy.random.SeedSequence` child exactly as :class:`triplex.system.physics` draws the
sensors' noise (``SeedSequence(seed).spawn(3)[0]``, one ``standard_normal((n, d))`` call; child 1
is the fault noise's, child 2 picks the run's mixture component here). Importance sampling
(Siegmund 1976, "Importance sampling in the Monte Carlo study of sequential tests", Ann. Stat.
4(4); Bucklew, *Introduction to Rare Event Simulation*, 2004, ch. 4-5) draws from another
density ``q`` and weights each run by ``w = p(z') / q(z')``, so that ``E_q[w 1{A}] = P_p(A)``
for any event ``A`` of the run, exactly, whatever ``q`` (where ``p > 0`` implies ``q > 0``).

Here ``q`` is a **mixture** ``sum_j prob_j q_j`` of components (:class:`Tilt`); component ``j`` is
a constant mean shift ``shift_j`` (d,) and, optionally, a scale ``scale_j`` (d,) over the steps
``start_j .. stop_j - 1`` and leaves the other steps standard normal: ``z' = shift + scale z`` on
the interval. Per element on the interval ``log q_j / p (x) = x^2 / 2 - (x - v)^2 / (2 s^2) - log
s``, for ``s = 1`` ``v x - v^2 / 2``, so a single mean-shift component gives the brief's
``log p / q = sum_k (-theta_k . z'_k + |theta_k|^2 / 2)``. A mixture's ``log p / q`` is a
log-sum-exp over the components (:func:`log_weights`), which never overflows: weights are kept as
logarithms throughout and normalised by their largest value only where they are summed.

Why mixtures: a rare event that is a union of several nearly equally likely regions (the GLR's
window: every candidate jump time, both signs) is poorly served by one shift toward one of them;
the others are then reached with huge weights that the sample seldom shows, so the variance is
underestimated (Glasserman & Wang 1997, "Counterexamples in importance sampling for large
deviations probabilities", Ann. Appl. Probab. 7(3)). One component per dominating point
(Sadowsky & Bucklew 1990, "On large deviations theory and asymptotically efficient Monte Carlo
estimation", IEEE Trans. IT 36(3)) bounds the weight on the whole event
(:meth:`Tilt.halfspace_weight_bound`), and a defensive component (the untilted ``p``, with
probability ``lambda``; Hesterberg 1995, "Weighted average importance sampling and defensive
mixture distributions", Technometrics 37(2)) bounds it everywhere by ``1 / lambda``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import FloatArray, IntArray, check_int
from triplex.errors import ConfigError, DimensionError
from triplex.rare._kernels import apply_rows, log_weight_rows, tilt_block

__all__ = [
    "Seed",
    "Tilt",
    "TiltedDraws",
    "apply_tilt",
    "choose_components",
    "log_weights",
    "run_children",
    "run_log_weights",
    "run_seeds",
    "standard_normals",
    "tilted_normals",
]

Seed = int | np.random.SeedSequence
"""A run's seed: an integer, or its own :class:`numpy.random.SeedSequence`."""

NOISE, FAULT_NOISE, COMPONENT = 0, 1, 2
"""The children of a run's seed: the sensors' noise and the fault noise as
:mod:`triplex.system.physics` uses them, and the tilt's choice of component."""


def run_children(
    seed: Seed, which: Sequence[int] = (NOISE, FAULT_NOISE, COMPONENT)
) -> list[np.random.SeedSequence]:
    """A run's child seed sequences (default all three: noise, fault noise, component).

    Child ``i`` is ``SeedSequence(seed).spawn(3)[i]``, and the first two are the ones
    :mod:`triplex.system.physics` spawns (its ``spawn(2)``: a child is fixed by its index);
    they are built directly (``spawn_key + (i,)``, as ``spawn`` builds them), so the caller's
    object is never changed and only the children asked for are hashed.

    >>> a = run_children(5)[2].generate_state(1)
    >>> bool((a == np.random.SeedSequence(5).spawn(3)[2].generate_state(1)).all())
    True
    """
    if isinstance(seed, np.random.SeedSequence):
        entropy, key, pool = seed.entropy, tuple(seed.spawn_key), seed.pool_size
    elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
        entropy, key, pool = int(seed), (), 4
    else:
        raise ConfigError(f"seed: expected an integer or a SeedSequence, got {seed!r}")
    return [np.random.SeedSequence(entropy, spawn_key=(*key, i), pool_size=pool) for i in which]


def run_seeds(entropy: int, runs: int, stage: int = 0) -> list[np.random.SeedSequence]:
    """``runs`` seeds ``SeedSequence(entropy, spawn_key=(stage, i))``: a stage (a cross-entropy
    iteration, the estimate, a brute-force run) never shares a run's draws with another.

    >>> [s.spawn_key for s in run_seeds(7, 2, stage=3)]
    [(3, 0), (3, 1)]
    """
    n = check_int(runs, "runs", 0)
    st = check_int(stage, "stage", 0)
    return [np.random.SeedSequence(entropy, spawn_key=(st, i)) for i in range(n)]


def _kids(seed: Seed) -> list[np.random.SeedSequence]:
    """The noise and component children, at indices :data:`NOISE` and :data:`COMPONENT`."""
    k = run_children(seed, (NOISE, COMPONENT))
    return [k[0], k[0], k[1]]


def _normals(
    kids: Sequence[Sequence[np.random.SeedSequence]], steps: int, width: int
) -> FloatArray:
    n = check_int(steps, "steps", 1)
    d = check_int(width, "width", 1)
    out = np.empty((len(kids), n, d))
    for b, k in enumerate(kids):
        np.random.default_rng(k[NOISE]).standard_normal((n, d), out=out[b])
    return out


def standard_normals(seeds: Sequence[Seed], steps: int, width: int) -> FloatArray:
    """Each run's standard normal draws (B, steps, width), one ``standard_normal((steps,
    width))`` call on its noise child: a run's draws do not depend on the batch.

    >>> z = standard_normals([1, 2], 4, 3)
    >>> z.shape, bool((z[1] == standard_normals([2], 4, 3)[0]).all())
    ((2, 4, 3), True)
    """
    return _normals([_kids(s) for s in seeds], steps, width)


def _vector_rows(a: ArrayLike, name: str, k: int, d: int) -> FloatArray:
    x = np.asarray(a, dtype=np.float64)
    if x.ndim == 1 and d == 1 and x.shape[0] == k:
        x = x[:, None]
    if x.shape != (k, d):
        raise DimensionError(f"{name}: expected shape ({k}, {d}), got {x.shape}")
    if not np.isfinite(x).all():
        raise ConfigError(f"{name}: expected finite numbers")
    return x


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.ascontiguousarray(a).copy()
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Tilt:
    """A mixture of Gaussian tilts of a run's noise, one component per row.

    ``start``, ``stop`` (K,): component ``j`` acts on steps ``start_j .. stop_j - 1`` (an empty
    interval, ``start == stop``, is the untilted density: a defensive component); ``shift``
    (K, d): its mean per noise component; ``scale`` (K, d), default ones: its standard
    deviation; ``prob`` (K,), default uniform: the mixture probabilities (positive; normalised
    to sum to one). The arrays are kept as read-only copies.

    >>> t = Tilt.shift_over(8, 10, [2.0])
    >>> t.components, t.width, t.shift.tolist()
    (1, 1, [[2.0]])
    """

    start: IntArray
    stop: IntArray
    shift: FloatArray
    scale: FloatArray = field(default=None)  # type: ignore[arg-type]
    prob: FloatArray = field(default=None)  # type: ignore[arg-type]

    def __post_init__(self) -> None:
        start = np.atleast_1d(np.asarray(self.start))
        stop = np.atleast_1d(np.asarray(self.stop))
        if start.ndim != 1 or stop.shape != start.shape or start.shape[0] < 1:
            raise DimensionError(
                f"start, stop: expected two integer arrays of one shape (K,), K >= 1, got "
                f"{start.shape} and {stop.shape}"
            )
        if not (np.issubdtype(start.dtype, np.integer) and np.issubdtype(stop.dtype, np.integer)):
            raise ConfigError("start, stop: expected integer step indices")
        if (start < 0).any() or (stop < start).any():
            raise ConfigError("start, stop: expected 0 <= start <= stop for every component")
        k = start.shape[0]
        shift = np.asarray(self.shift, dtype=np.float64)
        if shift.ndim == 1 and k == 1:
            shift = shift[None, :]
        d = shift.shape[1] if shift.ndim == 2 else 0
        shift = _vector_rows(shift, "shift", k, max(d, 1))
        d = shift.shape[1]
        scale = np.ones((k, d)) if self.scale is None else self.scale
        scale = _vector_rows(np.asarray(scale, dtype=np.float64).reshape(-1, d), "scale", k, d)
        if (scale <= 0.0).any():
            raise ConfigError("scale: expected positive standard deviations")
        prob = np.full(k, 1.0 / k) if self.prob is None else np.asarray(self.prob, np.float64)
        if prob.shape != (k,) or not np.isfinite(prob).all() or (prob <= 0.0).any():
            raise ConfigError(f"prob: expected {k} positive finite mixture probabilities")
        prob = prob / prob.sum()
        for name, v in (
            ("start", start.astype(np.int64)), ("stop", stop.astype(np.int64)),
            ("shift", shift), ("scale", scale), ("prob", prob),
        ):  # fmt: skip
            object.__setattr__(self, name, _frozen(v))

    @classmethod
    def shift_over(
        cls, start: int, stop: int, shift: ArrayLike, scale: ArrayLike | None = None
    ) -> Tilt:
        """One component: ``shift`` (d,) and ``scale`` (d,) on steps ``start .. stop - 1``."""
        v = np.atleast_1d(np.asarray(shift, dtype=np.float64))
        s = None if scale is None else np.atleast_1d(np.asarray(scale, np.float64))[None, :]
        return cls(np.array([start]), np.array([stop]), v[None, :], s)  # type: ignore[arg-type]

    @classmethod
    def mixture(cls, tilts: Sequence[Tilt], prob: ArrayLike | None = None) -> Tilt:
        """The mixture of ``tilts`` (each a mixture itself) with probabilities ``prob`` (one per
        tilt, default uniform): component ``j`` of tilt ``i`` gets ``prob_i prob_ij``."""
        if not tilts:
            raise ConfigError("tilts: expected at least one tilt")
        widths = {t.width for t in tilts}
        if len(widths) != 1:
            raise DimensionError(f"tilts: expected one noise width, got {sorted(widths)}")
        p = np.full(len(tilts), 1.0 / len(tilts)) if prob is None else np.asarray(prob, float)
        if p.shape != (len(tilts),) or not np.isfinite(p).all() or (p <= 0.0).any():
            raise ConfigError(f"prob: expected {len(tilts)} positive finite probabilities")
        p = p / p.sum()
        return cls(
            np.concatenate([t.start for t in tilts]),
            np.concatenate([t.stop for t in tilts]),
            np.concatenate([t.shift for t in tilts]),
            np.concatenate([t.scale for t in tilts]),
            np.concatenate([pi * t.prob for pi, t in zip(p, tilts, strict=True)]),
        )

    def mirrored(self) -> Tilt:
        """This tilt and its mirror image (every shift negated), half each: for an event
        symmetric in the sign of the noise (a GLR statistic is)."""
        neg = Tilt(self.start, self.stop, -self.shift, self.scale, self.prob)
        return Tilt.mixture([self, neg])

    def defensive(self, weight: float) -> Tilt:
        """This tilt with the untilted density added with probability ``weight`` in (0, 1):
        every run's weight is then at most ``1 / weight`` (Hesterberg 1995)."""
        if not 0.0 < weight < 1.0:
            raise ConfigError(f"weight: expected a probability in (0, 1), got {weight!r}")
        none = Tilt(np.array([0]), np.array([0]), np.zeros((1, self.width)))
        return Tilt.mixture([self, none], [1.0 - weight, weight])

    @property
    def components(self) -> int:
        """Number ``K`` of mixture components."""
        return int(self.start.shape[0])

    @property
    def width(self) -> int:
        """Number ``d`` of noise components per step."""
        return int(self.shift.shape[1])

    @property
    def steps(self) -> int:
        """The shortest run the tilt fits: the largest ``stop``."""
        return int(self.stop.max())

    whole_run = False
    """A tilt of steps one at a time: the physics streams it block by block
    (:attr:`triplex.rare.SignatureTilt.whole_run` is True)."""

    def prepare(self, seeds: Sequence[Seed]) -> IntArray:
        """Each run's component (:func:`choose_components`): the state :meth:`apply_block`
        takes (the interface :class:`~triplex.rare.signature.SignatureTilt` shares)."""
        return choose_components(seeds, self)

    def apply_block(self, buf: np.ndarray, k: int, n: int, component: IntArray) -> None:
        """Steps ``k .. k + n - 1`` of every run's draws (``buf[b, 0 .. n - 1]``) tilted in
        place by its component (the physics' streams, block after block)."""
        tilt_block(buf, k, n, component, self.start, self.stop, self.shift, self.scale)

    def run_log_weights(self, seeds: Sequence[Seed], steps: int) -> FloatArray:
        """:func:`run_log_weights` of this tilt."""
        return run_log_weights(seeds, steps, self)

    def _identity(self) -> np.ndarray:
        empty = self.start == self.stop
        plain = (self.shift == 0.0).all(axis=1) & (self.scale == 1.0).all(axis=1)
        return np.asarray(empty | plain)

    @property
    def max_weight(self) -> float:
        """A bound on every run's weight ``p / q``: ``1 / lambda`` with ``lambda`` the
        probability of the untilted components, ``inf`` without one."""
        lam = float(self.prob[self._identity()].sum())
        return 1.0 / lam if lam > 0.0 else float("inf")

    def halfspace_weight_bound(self) -> float:
        """``max_j exp(-|theta_j|^2 / 2) / prob_j`` over the mean-shift components (``theta_j``
        the whole shift of component ``j``, ``|theta_j|^2 = (stop_j - start_j) |shift_j|^2``):
        a bound on the weight of every run in the union of the half-spaces ``{z : theta_j .
        (z - theta_j) >= 0}``, since there ``p / q <= p / (prob_j q_j) = exp(-theta_j . z +
        |theta_j|^2 / 2) / prob_j <= exp(-|theta_j|^2 / 2) / prob_j``. It bounds the weight on
        an event only when the event lies in that union: the caller's argument (true for
        :func:`triplex.rare.glr.jump_tilt` and the GLR with ``G = I``: its alarm region at a
        step is exactly such a union). Components with a scale are not allowed."""
        if (self.scale != 1.0).any():
            raise ConfigError("halfspace_weight_bound: expected mean-shift components only")
        tilted = ~self._identity()
        if not tilted.any():
            return 1.0
        energy = (self.stop - self.start)[tilted] * (self.shift[tilted] ** 2).sum(axis=1)
        return float(np.max(np.exp(-0.5 * energy) / self.prob[tilted]))


class TiltedDraws(NamedTuple):
    """Runs drawn under a :class:`Tilt`: ``z`` (B, n, d) the tilted draws, ``component`` (B,)
    the component each run was drawn from, ``log_weight`` (B,) each run's ``log p / q``."""

    z: FloatArray
    component: IntArray
    log_weight: FloatArray


def _check_fits(tilt: Tilt, z: np.ndarray, name: str) -> np.ndarray:
    a = np.ascontiguousarray(z, dtype=np.float64)
    if a.ndim != 3 or a.shape[2] != tilt.width:
        raise DimensionError(f"{name}: expected shape (B, n, {tilt.width}), got {a.shape}")
    if tilt.steps > a.shape[1]:
        raise ConfigError(
            f"tilt: a component ends at step {tilt.steps}, after the run's {a.shape[1]} steps"
        )
    return a


def _uniform(child: np.random.SeedSequence) -> float:
    """A uniform number in [0, 1) from a seed sequence's own output (53 bits of its first
    64-bit word; no generator needs building: a tenth of the cost)."""
    return float(int(child.generate_state(1, np.uint64)[0]) >> 11) * 2.0**-53


def _components(kids: Sequence[Sequence[np.random.SeedSequence]], tilt: Tilt) -> IntArray:
    u = np.array([_uniform(k[COMPONENT]) for k in kids])
    cum = np.cumsum(tilt.prob)
    return np.minimum(np.searchsorted(cum, u, side="right"), tilt.components - 1).astype(np.int64)


def choose_components(seeds: Sequence[Seed], tilt: Tilt) -> IntArray:
    """Each run's mixture component (B,), from one uniform number of its component child
    (the inverse of the mixture's cumulative probabilities)."""
    return _components([_kids(s) for s in seeds], tilt)


def apply_tilt(z: ArrayLike, component: ArrayLike, tilt: Tilt) -> FloatArray:
    """The tilted draws (B, n, d): ``shift_c + scale_c z`` on component ``c``'s interval, ``z``
    elsewhere, ``c = component[b]`` for run ``b``."""
    a = _check_fits(tilt, np.asarray(z), "z")
    c = np.ascontiguousarray(component, dtype=np.int64)
    if c.shape != (a.shape[0],) or (c < 0).any() or (c >= tilt.components).any():
        raise DimensionError(
            f"component: expected ({a.shape[0]},) indices below {tilt.components}, got {c.shape}"
        )
    out = np.empty_like(a)
    apply_rows(a, c, tilt.start, tilt.stop, tilt.shift, tilt.scale, out)
    return out


def log_weights(z_tilted: ArrayLike, tilt: Tilt) -> FloatArray:
    """Each run's ``log p(z') - log q(z')`` (B,) for tilted draws ``z'`` (B, n, d): exact for
    the mixture (log-sum-exp over its components), whichever component drew the run.

    >>> t = Tilt.shift_over(0, 2, [1.0])
    >>> float(log_weights(np.array([[[1.0], [2.0]]]), t)[0])  # -(1 + 2) + 2 * 1 / 2
    -2.0
    """
    a = _check_fits(tilt, np.asarray(z_tilted), "z_tilted")
    out = np.empty(a.shape[0])
    log_prob = np.log(tilt.prob)
    log_weight_rows(a, tilt.start, tilt.stop, tilt.shift, tilt.scale, log_prob, out)
    return out


def tilted_normals(seeds: Sequence[Seed], steps: int, width: int, tilt: Tilt) -> TiltedDraws:
    """Runs drawn under ``tilt``: each run's standard normals (:func:`standard_normals`), its
    component (:func:`choose_components`), the tilted draws and their log weights. Every
    run's row is the same bits alone or in any batch."""
    kids = [_kids(s) for s in seeds]
    z = _normals(kids, steps, width)
    c = _components(kids, tilt)
    zt = apply_tilt(z, c, tilt)
    return TiltedDraws(zt, c, log_weights(zt, tilt))


RUN_CHUNK = 256
"""Runs whose draws :func:`run_log_weights` regenerates at once (a chunk's draws, ``(256, n,
3)``, are 36 MB for 3 s runs)."""


def run_log_weights(seeds: Sequence[Seed], steps: int, tilt: Tilt) -> FloatArray:
    """Each run's ``log p / q`` (B,) of the sensor draws a simulation under ``tilt`` used
    (:func:`triplex.simulate`'s ``tilt``): its standard normals drawn again from its noise
    child, tilted by its component, weighed (:func:`tilted_normals`), a chunk of runs at a
    time. The physics tilts its noise block by block with the same expression
    (:func:`~triplex.rare._kernels.tilt_block`), so these are the draws the run used, bit for
    bit (``tests/test_rare_system.py``)."""
    out = np.empty(len(seeds))
    for lo in range(0, len(seeds), RUN_CHUNK):
        chunk = seeds[lo : lo + RUN_CHUNK]
        out[lo : lo + len(chunk)] = tilted_normals(chunk, steps, tilt.width, tilt).log_weight
    return out
