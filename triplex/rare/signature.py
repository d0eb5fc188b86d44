"""The signature tilt: plane 1's false alarms by a mixture over every candidate's sphere of
dominating points (importance sampling of the whole system's sensor noise).

**The event.** Plane 1 flags sensor ``k`` when exactly the two pairs containing it alarm at
one step (eq. 11). A pair's mean GLR (eq. 10) alarms at step ``t`` when, for some candidate age
``a``, the pair's innovations ``e`` over steps ``theta = t - a .. t`` projected on the span of
the fault signature ``S_a`` (step and harmonics, :func:`~triplex.sensors.glrt.harmonic_signature`;
``(a + 1) x p``) reach ``|P_a e|^2 >= eps V``. With the reference monitor's filters (no bias
process noise) the innovations are the readings' differences, ``e = sigma (z_i - z_j)`` plus
the converters' rounding, so in the standard normal noise ``z`` (steps x 3 sensors) the
likeliest way to flag ``k`` through candidate ``(theta, a)`` is ``z = r c_k (x) q``: the sensor
pattern ``c_k = (2, -1, -1) / sqrt 6`` (sensor ``k`` up, the others down by half: both of
``k``'s pairs see ``3 / sqrt 6``, the third pair nothing, and the energy is two thirds of moving
``k`` alone), ``q`` any unit vector in the span of ``S_a``, and ``r^2 = eps V / (1.5 sigma^2)``.
The dominating points of one candidate are a whole sphere (``rank S_a`` dimensions), not a
point: given that it alarms, the direction of the projection is uniform on it.

**Why a sphere, not a shift.** A single shift (a window of sensor 1 pushed up,
:class:`~triplex.rare.tilt.Tilt`) covers one direction of a five-dimensional sphere of
dominating points. Runs that alarm through the others carry weights of ``exp(r^2 (1 - cos))``
with ``r^2`` = 64 for the reference monitor: ``python benchmarks/rare_system.py --tilt shift``
measured 2.1 effective event runs of 517 and an estimate nine orders of magnitude low. The
mixture here draws each run's direction uniformly on its candidate's sphere, so its density
is rotation invariant within the span and
``q_j / p (z) = exp(-r^2 / 2) Phi_rho(r |Q_j' y|)`` in closed form, with ``y = c . z``, ``Q_j``
an orthonormal basis of the span over the candidate's steps, and ``Phi_rho(x) = E exp(x u_1)``
over the unit sphere of ``R^rho`` (``cosh x``, ``sinh x / x``, ``3 (x cosh x - sinh x) / x^3``
for ``rho`` = 1, 3, 5). This is the dominating-point mixture of
:func:`~triplex.rare.glr.jump_tilt` (Sadowsky & Bucklew 1990) with each point replaced by its
sphere (the chi-square's own tilt: Bucklew 2004, section 5.3).

**The mixture.** One component per (pattern, end ``t >= first``, age ``a <= min(t, W - 1)``):
the pattern uniform over the three sensors, the end uniform over the run's steps from
``first``, the age uniform over the end's candidates, and with probability ``defensive`` the
untilted density, which bounds every weight by ``1 / defensive`` (Hesterberg 1995). The span's
basis per age keeps the directions of ``C(a) = S_a' S_a`` above ``rcond`` times its largest
eigenvalue, as the detector's pseudo-inverse does (its floor is 1e-9; here 1e-6, so that a
run's coordinates on its span are set to 1e-10: with 1e-9 the near-collinear harmonics of ages
8-18 left them 2e-6 off), with an even count cut to the odd one below (1, 3, 5: the closed
forms; a smaller sphere is still a valid tilt). Every weight is exact
whatever the choices, so the estimate is unbiased; the choices only decide its variance.

**What it leaves out.** The variance GLR's region (a burst of extra noise) is not tilted toward:
flagging a sensor through it costs about twice its threshold of energy (68.6 for the reference
monitor against 32.1 for the mean test), a factor ``e^-36`` in probability. Those runs are
still weighted exactly; they are only seldom drawn. The in-lane checks (20 identical words, 30
samples at the rail) are out of the noise's reach at the reference vibration.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import FloatArray, IntArray, check_int, check_positive
from triplex.errors import ConfigError, DimensionError
from triplex.rare._signature_kernels import signature_log_weight_rows, signature_runs
from triplex.rare.tilt import COMPONENT, RUN_CHUNK, Seed, _kids, _normals
from triplex.sensors.glrt import harmonic_signature
from triplex.sensors.monitor import PAIRS, SensorMonitor, SensorMonitorConfig

__all__ = ["SignatureDraws", "SignatureTilt", "sensor_patterns"]

_MAX_RANK = 5  # the closed forms of Phi: ranks 1, 3, 5
_ALL_AGES = 16  # every age below this is a candidate of the mixture; above, every age_step-th


def _threads() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)


def sensor_patterns() -> FloatArray:
    """The three sensors' pattern pairs (3, 2, 3): ``[k, 0]`` sensor ``k`` at ``2 / sqrt 6``,
    the two others at ``-1 / sqrt 6`` (the likeliest noise that makes both of ``k``'s pairs,
    and not the third, disagree by the same amount); ``[k, 1]`` the cross pattern, the two
    others' difference ``(e_j - e_l) / sqrt 2``, which moves ``k``'s two pairs apart. Each
    pair is orthonormal and orthogonal to the common mode."""
    out = np.zeros((3, 2, 3))
    for k in range(3):
        j, m = (k + 1) % 3, (k + 2) % 3
        out[k, 0] = (3.0 * np.eye(3)[k] - 1.0) / np.sqrt(6.0)
        out[k, 1, j], out[k, 1, m] = 1.0 / np.sqrt(2.0), -1.0 / np.sqrt(2.0)
    return out


class SignatureDraws(NamedTuple):
    """Each run's component under a :class:`SignatureTilt`: ``pattern`` (B,) its sensor
    pattern's index, its steps ``start .. stop - 1`` (B,), ``target`` (B, 5) the coordinates
    its draws take on the component's span (``r u + s xi``, the first ``rank`` used); pattern
    -1, ``start == stop`` and zeros for an untilted run."""

    pattern: IntArray
    start: IntArray
    stop: IntArray
    target: FloatArray


def _span(signature: FloatArray, rcond: float) -> tuple[FloatArray, IntArray]:
    """Per age ``a``: ``basis[a]`` (p, 5), whose first ``rank[a]`` columns ``M`` make
    ``S_a M`` orthonormal (``M = E Lambda^-1/2`` over the kept eigenvectors of
    ``C(a) = S_a' S_a``, largest first), and ``rank[a]`` (odd, at most 5)."""
    w, p = signature.shape
    info = np.cumsum(np.einsum("wp,wq->wpq", signature, signature), axis=0)
    basis = np.zeros((w, p, _MAX_RANK))
    rank = np.zeros(w, dtype=np.int64)
    for a in range(w):
        lam, vec = np.linalg.eigh(info[a])
        order = np.argsort(lam)[::-1]
        lam, vec = lam[order], vec[:, order]
        keep = int(np.sum(lam > rcond * lam[0])) if lam[0] > 0.0 else 0
        keep = min(keep, _MAX_RANK)
        keep -= 1 - keep % 2  # odd: 1, 3, 5
        if keep < 1:
            raise ConfigError(f"signature: age {a} has no direction above rcond {rcond}")
        basis[a, :, :keep] = vec[:, :keep] / np.sqrt(lam[:keep])
        rank[a] = keep
    return basis, rank


@dataclass(frozen=True)
class SignatureTilt:
    """The sphere mixture of the module docstring over runs of ``steps`` steps.

    ``signature`` (W, p) the mean test's signature by age (one sensor pair: a scalar
    innovation); ``radius`` ``r`` in units of the noise; ``patterns`` (P, 3) unit sensor
    patterns (default :func:`sensor_patterns`); ``first`` the first end step tilted toward;
    ``defensive`` the probability of an untilted run; ``rcond`` the eigenvalue floor of a
    span. Use :meth:`for_monitor` to build it from a sensor monitor's configuration.
    """

    signature: FloatArray
    radius: float
    steps: int
    patterns: FloatArray = field(default=None)  # type: ignore[arg-type]
    first: int = 0
    defensive: float = 0.1
    spread: float = 1.0
    cross: float = 1.0
    age_step: int = 2
    rcond: float = 1e-6
    _ages: IntArray = field(init=False, repr=False, compare=False)
    _basis: FloatArray = field(init=False, repr=False, compare=False)
    _rank: IntArray = field(init=False, repr=False, compare=False)
    _log_prob: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        sig = np.array(self.signature, dtype=np.float64)
        if sig.ndim != 2 or sig.shape[0] < 1 or sig.shape[1] < 1 or not np.isfinite(sig).all():
            raise DimensionError(f"signature: expected finite (W, p), got shape {sig.shape}")
        pat = sensor_patterns() if self.patterns is None else np.array(self.patterns, float)
        if pat.ndim != 3 or pat.shape[1:] != (2, 3) or pat.shape[0] < 1:
            raise DimensionError(f"patterns: expected (P, 2, 3), got {pat.shape}")
        gram = np.einsum("phi,pgi->phg", pat, pat)
        if not np.allclose(gram, np.eye(2), rtol=0.0, atol=1e-12):
            raise ConfigError("patterns: expected each pattern pair orthonormal")
        check_positive(self.radius, "radius")
        n = check_int(self.steps, "steps", 1)
        check_int(self.first, "first", 0, n - 1)
        if not 0.0 < self.defensive < 1.0:
            raise ConfigError(f"defensive: expected a probability in (0, 1), got {self.defensive}")
        check_positive(self.rcond, "rcond")
        check_positive(self.spread, "spread")
        check_positive(self.cross, "cross")
        step = check_int(self.age_step, "age_step", 1)
        w = sig.shape[0]
        ages = np.unique(np.r_[np.arange(min(_ALL_AGES, w)), np.arange(_ALL_AGES, w, step)])
        basis, rank = _span(sig, self.rcond)
        ends = np.arange(n)
        counts = np.searchsorted(ages, ends, side="right")  # the ages at most each end
        log_prob = np.full(n, -np.inf)
        tail = ends >= self.first
        log_prob[tail] = (
            np.log1p(-self.defensive) - np.log(pat.shape[0]) - np.log(n - self.first)
            - np.log(counts[tail])
        )  # fmt: skip
        for name, v in (("signature", sig), ("patterns", pat), ("_ages", ages), ("_basis", basis),
                        ("_rank", rank), ("_log_prob", log_prob)):  # fmt: skip
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    @classmethod
    def for_monitor(
        cls,
        config: SensorMonitorConfig,
        steps: int,
        *,
        first: int = 0,
        defensive: float = 0.1,
        margin: float = 1.0,
        spread: float = 1.0,
        cross: float = 1.0,
        age_step: int = 2,
    ) -> SignatureTilt:
        """The tilt toward ``config``'s mean-test alarms: its signature
        (:func:`~triplex.sensors.glrt.harmonic_signature` of its window, harmonics and
        ramp), ``r^2 = margin^2 eps V / (1.5 sigma^2)`` with its threshold ``eps``, innovation
        variance ``V`` and noise ``sigma`` (the radius at which both of a pattern's pairs
        reach the threshold)."""
        mon = SensorMonitor(config)
        sig = harmonic_signature(config.window, config.dt, config.harmonics, ramp=config.ramp)
        pat = sensor_patterns()
        gap = min(float((pat[0, 0, i] - pat[0, 0, j]) ** 2) for i, j in PAIRS if 0 in (i, j))
        r2 = mon.threshold * mon.innovation_var / (gap * config.noise_std**2)
        m = check_positive(margin, "margin")
        return cls(
            sig[:, 0, :],
            m * float(np.sqrt(r2)),
            steps,
            pat,
            first,
            defensive,
            spread,
            cross,
            age_step,
        )

    @property
    def width(self) -> int:
        """The noise components per step the tilt acts on (the three sensors)."""
        return int(self.patterns.shape[2])

    @property
    def window(self) -> int:
        return int(self.signature.shape[0])

    @property
    def components(self) -> int:
        """Number of sphere components (pattern, end, age), the defensive one not counted."""
        ends = np.arange(self.first, self.steps)
        return int(self.patterns.shape[0] * np.searchsorted(self._ages, ends, "right").sum())

    @property
    def max_weight(self) -> float:
        """Every run's weight is at most ``1 / defensive``."""
        return 1.0 / self.defensive

    def _use_age(self) -> np.ndarray:
        use = np.zeros(self.window, dtype=np.bool_)
        use[self._ages] = True
        return use

    def rank(self, age: int) -> int:
        """The dimension of age ``age``'s sphere."""
        return int(self._rank[check_int(age, "age", 0, self.window - 1)])

    def prepare(self, seeds: Sequence[Seed]) -> SignatureDraws:
        """Each run's component and target, from a generator on its component child
        (:data:`~triplex.rare.tilt.COMPONENT`): one uniform for the defensive choice, then
        the pattern, the end, the age, ``rank`` normals normalised to the direction ``u`` and
        ``rank`` more, ``xi``, for the target ``r u + s xi``."""
        b = len(seeds)
        pattern = np.full(b, -1, dtype=np.int64)
        start = np.zeros(b, dtype=np.int64)
        stop = np.zeros(b, dtype=np.int64)
        target = np.zeros((b, 2, _MAX_RANK))
        for i, s in enumerate(seeds):
            g = np.random.default_rng(_kids(s)[COMPONENT])
            if g.random() < self.defensive:
                continue
            c = int(g.integers(self.patterns.shape[0]))
            t = self.first + int(g.integers(self.steps - self.first))
            a = int(self._ages[g.integers(np.searchsorted(self._ages, t, "right"))])
            rho = int(self._rank[a])
            u = g.standard_normal(rho)
            u /= np.sqrt(u @ u)
            pattern[i], start[i], stop[i] = c, t - a, t + 1
            target[i, 0, :rho] = self.radius * u + self.spread * g.standard_normal(rho)
            target[i, 1, :rho] = self.cross * g.standard_normal(rho)
        return SignatureDraws(pattern, start, stop, target)

    whole_run = True
    """The tilt moves a component's whole interval at once: the physics draws each run's noise
    in one block (``(B, steps, 3)`` doubles; :class:`~triplex.rare.tilt.Tilt` streams)."""

    def apply_block(self, buf: np.ndarray, k: int, n: int, draws: SignatureDraws) -> None:
        """Every run's draws, ``buf`` (B, n, 3) holding steps ``k .. k + n - 1``, tilted in
        place: each tilted run's coordinates on its span replaced by its target. The block
        must hold whole runs (``k = 0``, ``n >= steps``)."""
        if k != 0 or n < self.steps:
            raise ConfigError(
                f"tilt: a SignatureTilt needs each run's {self.steps} steps in one block, got "
                f"steps {k} .. {k + n - 1}"
            )
        signature_runs(buf, draws.pattern, draws.start, draws.stop, draws.target,
                       self.patterns, self.signature, self._basis, self._rank,
                       self.cross != 1.0)  # fmt: skip

    def log_weights(self, z_tilted: ArrayLike, draws: SignatureDraws | None = None) -> FloatArray:
        """Each run's exact ``log p / q`` (B,) for tilted draws (B, steps, 3); with the runs'
        ``draws`` (:meth:`prepare`) the same numbers, sooner (each run's own component is
        evaluated first, so that the terms it dwarfs are skipped)."""
        z = np.ascontiguousarray(z_tilted, dtype=np.float64)
        if z.ndim != 3 or z.shape[1:] != (self.steps, self.width):
            raise DimensionError(
                f"z_tilted: expected shape (B, {self.steps}, {self.width}), got {z.shape}"
            )
        own = np.full((z.shape[0], 3), -1, dtype=np.int64)
        if draws is not None:
            if draws.pattern.shape != (z.shape[0],):
                raise DimensionError(f"draws: expected {z.shape[0]} runs")
            own[:, 0], own[:, 1], own[:, 2] = draws.pattern, draws.start, draws.stop
        out = np.empty(z.shape[0])
        log_def = float(np.log(self.defensive))
        use = self._use_age()
        gram = np.ascontiguousarray(np.einsum("wpq,wnq->wpn", self._basis, self._basis))

        def rows(lo: int, hi: int) -> None:
            signature_log_weight_rows(
                z[lo:hi], self.patterns, self.signature, gram, self._basis, self._rank, use,
                self.first, self.radius, self.spread, self.cross, log_def, self._log_prob,
                own[lo:hi], out[lo:hi],
            )  # fmt: skip

        # rows are independent (each its own bits): split over the cores, the kernel holds no GIL
        cuts = np.linspace(0, z.shape[0], min(_threads(), z.shape[0]) + 1).astype(int)
        with ThreadPoolExecutor(len(cuts) - 1) as pool:
            list(pool.map(rows, cuts[:-1], cuts[1:]))
        return out

    def tilted(self, seeds: Sequence[Seed]) -> tuple[FloatArray, SignatureDraws]:
        """Each run's tilted draws (B, steps, 3), drawn from its noise child as the physics
        draws them, and its component."""
        z = _normals([_kids(s) for s in seeds], self.steps, self.width)
        draws = self.prepare(seeds)
        self.apply_block(z, 0, self.steps, draws)
        return z, draws

    def run_log_weights(self, seeds: Sequence[Seed], steps: int) -> FloatArray:
        """Each run's ``log p / q`` (B,) of the draws a simulation of ``steps`` steps under
        this tilt used, a chunk of runs at a time (:func:`triplex.rare.run_log_weights`)."""
        if check_int(steps, "steps", 1) != self.steps:
            raise ConfigError(f"tilt: built for runs of {self.steps} steps, the run has {steps}")
        out = np.empty(len(seeds))
        for lo in range(0, len(seeds), RUN_CHUNK):
            chunk = seeds[lo : lo + RUN_CHUNK]
            out[lo : lo + len(chunk)] = self.log_weights(*self.tilted(chunk))
        return out
