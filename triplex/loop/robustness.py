"""Stability robustness criteria for the isolation loop (paper section 6, eq. 5-8).

Conventions
-----------
``G`` is always the **open-loop gain** (the loop transfer matrix, controller included) of a
**unity negative feedback** loop: the nominal closed loop is stable iff ``det(I + G(s))`` has no
zeros in the closed right half plane (continuous) and the loop has no hidden unstable modes. A
frequency response has the frequency axis just before the matrix axes, shape
``(..., n_omega, p, m)``; any further leading axes are batch axes (Monte Carlo runs, gain
sweeps). A SISO response may be passed as a 0-d or 1-d complex array ``(n_omega,)`` and is
treated as ``(n_omega, 1, 1)``; a *batch* of SISO responses must be passed as
``G[..., None, None]`` (a 2-d array is always read as one matrix).

Which bound covers which perturbation
-------------------------------------
All bounds are the small-gain (spectral-norm) bounds at one frequency; for an unstructured
stable complex perturbation ``Delta`` with ``sigma_max(Delta(j w)) < bound(w)`` **for all w**,
and a stable nominal loop, the perturbed loop stays stable; the bounds are tight (some
``Delta`` of size ``bound(w)`` makes the return difference singular at ``w``).

* Ordinary multiplicative, ``(I + Delta) G`` or ``G (I + Delta)``: ``Delta`` sees
  ``T = G (I + G)^-1``; bound ``1 / sigma_max(T)``, :func:`multiplicative_bound`.
* Inverse multiplicative, ``(I + Delta)^-1 G`` or ``G (I + Delta)^-1``: ``Delta`` sees
  ``S = (I + G)^-1``; bound ``1 / sigma_max(S) = sigma_min(I + G)``,
  :func:`inverse_sensitivity`.
* Additive on the loop gain, ``G + Delta``: ``Delta`` sees ``S``; bound ``sigma_min(I + G)``,
  :func:`additive_bound` ``(G)``.
* Additive on the plant, ``(P + Delta) K`` with loop gain ``G = P K``: ``Delta`` sees
  ``K S_o = K (I + P K)^-1``; bound ``1 / sigma_max(K S_o)``, :func:`additive_bound` ``(P, K)``.

With unity feedback on ``G`` the loop has one breaking point, so input and output
perturbations see the same matrices (``G (I + G)^-1 = (I + G)^-1 G``).

Where the paper is wrong or ambiguous
-------------------------------------
* Eq. 5 (multiplicative) and eq. 6 (additive) are printed identically, ``1/||[I + G]^-1||``.
  That is right for an additive perturbation of the loop gain (and for an inverse
  multiplicative one), but for an ordinary multiplicative perturbation the bound is
  ``1/||T|| = 1/||G (I + G)^-1||``, which for SISO is ``|1 + G| / |G|``. Where ``|G| > 1``
  the printed eq. 5 overstates the tolerable perturbation by the factor ``|G|``. Eq. 7
  repeats the misprint at ``n w_b``; eq. 8 (additive) is right.
* The paper's later figures are consistent with the *correct* eq. 5: its ``a_m`` are the
  principal gains of ``[I + G^-1]^-1 = G (I + G)^-1 = T``, so ``1/sup a_m`` (4.57e-5 at
  ``w_b``, 1.58e-4 at ``2 w_b``) is :func:`multiplicative_bound`. (``1/21837 = 4.579e-5`` and
  ``1/6307 = 1.586e-4``: the paper truncates rather than rounds.)
* Checking the bounds only at ``n w_b`` (eq. 7-8) is necessary, not sufficient: the small-gain
  theorem needs the bound at every frequency, and a loop can lose stability between the
  harmonics while the bounds at the harmonics are unchanged. Use :func:`robustness_bounds` on a
  dense grid and :func:`closed_loop_poles` / :func:`is_stable` for the nominal loop.
* The paper defines ``mu^-1`` as the smallest ``sigma_max(Delta)`` making ``I + Delta G``
  singular; for a complex perturbation set the sign is immaterial. Here
  ``mu(M) = 1 / min{sigma_max(Delta) : det(I - M Delta) = 0, Delta in the structure}``, where
  ``M`` is the matrix the perturbation sees (``T`` for per-channel multiplicative
  perturbations, ``S`` for per-channel inverse multiplicative ones).

>>> import numpy as np
>>> G = np.array([3.0 + 0.0j])          # SISO loop gain at one frequency
>>> float(inverse_sensitivity(G)[0])     # |1 + G|
4.0
>>> float(multiplicative_bound(G)[0])    # |1 + G| / |G|
1.3333333333333333
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from triplex._arrays import BoolArray, FloatArray, as_array, check_positive
from triplex.errors import ConfigError, DimensionError, NonFiniteError

__all__ = [
    "HarmonicBound",
    "MuBound",
    "RobustnessBounds",
    "StabilityMargins",
    "additive_bound",
    "closed_loop_poles",
    "complementary_sensitivity",
    "feedback_poles",
    "frequency_response",
    "harmonic_bounds",
    "inverse_sensitivity",
    "is_stable",
    "mu_upper_bound",
    "multiplicative_bound",
    "principal_gains",
    "robustness_bounds",
    "sensitivity",
    "spectral_radius",
    "stability_margins",
    "tf_margins",
    "tf_response",
]

ComplexArray = NDArray[np.complex128]


# --------------------------------------------------------------------------------------------
# input helpers
# --------------------------------------------------------------------------------------------
def _as_complex(x: ArrayLike, name: str) -> ComplexArray:
    a = as_array(x, name, dtype=np.complex128, finite=False)
    if not np.all(np.isfinite(a)):
        raise NonFiniteError(f"{name}: expected finite values, got NaN or infinity")
    return a


def _as_matrix(x: ArrayLike, name: str, *, square: bool = False) -> ComplexArray:
    """Complex array ``(..., p, m)``; 0-d/1-d input is a SISO response, made ``(..., 1, 1)``."""
    a = _as_complex(x, name)
    if a.ndim <= 1:
        a = a[..., None, None]
    if square and a.shape[-1] != a.shape[-2]:
        raise DimensionError(
            f"{name}: expected square matrices on the last two axes (..., p, p), "
            f"got shape {a.shape}"
        )
    return a


def _as_omega(omega: ArrayLike, name: str = "omega") -> FloatArray:
    w = as_array(omega, name, ndim=1)
    if w.size == 0:
        raise DimensionError(f"{name}: expected at least one frequency, got an empty array")
    if np.any(w < 0.0):
        raise ConfigError(f"{name}: expected frequencies >= 0 (rad/s), got min {w.min()!r}")
    return w


def _svals(m: NDArray[Any]) -> FloatArray:
    return np.asarray(np.linalg.svd(m, compute_uv=False), dtype=np.float64)


def _recip(x: FloatArray) -> FloatArray:
    """``1/x`` with ``1/0 = inf`` and no warning."""
    out = np.full(x.shape, np.inf)
    np.divide(1.0, x, out=out, where=x > 0.0)
    return out


# --------------------------------------------------------------------------------------------
# frequency responses
# --------------------------------------------------------------------------------------------
def frequency_response(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    D: ArrayLike | None,
    omega: ArrayLike,
    dt: float | None = None,
) -> ComplexArray:
    """Frequency response of a state-space model, shape ``(..., n_omega, p, m)``.

    Continuous (``dt=None``): ``G(j w) = C (j w I - A)^-1 B + D``. Discrete (sample time ``dt``
    in seconds): ``G(z) = C (z I - A)^-1 B + D`` with ``z = exp(j w dt)``. ``A (..., n, n)``,
    ``B (..., n, m)``, ``C (..., p, n)``, ``D (..., p, m)`` or ``None`` (zero); leading axes
    broadcast. Computed with linear solves, not inverses. Unlike python-control's ``freqresp``
    (``(p, m, n_omega)``) the frequency axis comes first so that the result feeds directly into
    the bound functions of this module.

    >>> G = frequency_response([[-1.0]], [[1.0]], [[1.0]], None, [0.0, 1.0])
    >>> [(float(round(g.real, 12)) + 0.0, float(round(g.imag, 12)) + 0.0) for g in G[:, 0, 0]]
    [(1.0, 0.0), (0.5, -0.5)]
    """
    a = as_array(A, "A", min_ndim=2)
    b = as_array(B, "B", min_ndim=2)
    c = as_array(C, "C", min_ndim=2)
    n = a.shape[-1]
    if a.shape[-2] != n:
        raise DimensionError(f"A: expected square matrices (..., n, n), got shape {a.shape}")
    if b.shape[-2] != n:
        raise DimensionError(f"B: expected shape (..., {n}, m) to match A, got {b.shape}")
    if c.shape[-1] != n:
        raise DimensionError(f"C: expected shape (..., p, {n}) to match A, got {c.shape}")
    p, m = c.shape[-2], b.shape[-1]
    if D is None:
        d = np.zeros((p, m))
    else:
        d = as_array(D, "D", min_ndim=2)
        if d.shape[-2:] != (p, m):
            raise DimensionError(f"D: expected shape (..., {p}, {m}), got {d.shape}")
    w = _as_omega(omega)
    if dt is None:
        s = 1j * w
    else:
        s = np.exp(1j * w * check_positive(dt, "dt"))
    eye = np.eye(n)
    # (..., n_omega, n, n)
    lhs = s[:, None, None] * eye - a[..., None, :, :]
    try:
        x = np.linalg.solve(lhs, np.broadcast_to(b[..., None, :, :], (*lhs.shape[:-1], m)))
    except np.linalg.LinAlgError as e:
        raise ConfigError(
            "omega: a frequency of the grid is a pole of the system (s I - A is singular there)"
        ) from e
    return np.asarray(c[..., None, :, :] @ x + d[..., None, :, :], dtype=np.complex128)


def tf_response(
    num: ArrayLike, den: ArrayLike, omega: ArrayLike, dt: float | None = None
) -> ComplexArray:
    """SISO transfer function ``num(s)/den(s)`` at ``s = j w`` (or ``z = exp(j w dt)``).

    ``num`` and ``den`` are polynomial coefficients, highest power first (numpy ``polyval``
    order, as in scipy.signal and python-control). Returns shape ``(n_omega,)``.

    >>> np.round(tf_response([1.0], [1.0, 1.0], [1.0]), 12).tolist()
    [(0.5-0.5j)]
    """
    nu = as_array(num, "num", ndim=1)
    de = as_array(den, "den", ndim=1)
    if de.size == 0 or not np.any(de != 0.0):
        raise ConfigError("den: expected a nonzero polynomial")
    if nu.size == 0:
        raise DimensionError("num: expected at least one coefficient")
    w = _as_omega(omega)
    s = 1j * w if dt is None else np.exp(1j * w * check_positive(dt, "dt"))
    return np.asarray(np.polyval(nu, s) / np.polyval(de, s), dtype=np.complex128)


# --------------------------------------------------------------------------------------------
# principal gains and the unstructured bounds (eq. 5-8)
# --------------------------------------------------------------------------------------------
def principal_gains(M: ArrayLike) -> FloatArray:
    """Principal gains (singular values) of ``M (..., p, m)``, descending, ``(..., min(p, m))``.

    >>> principal_gains(np.diag([1.0, -3.0])).tolist()
    [3.0, 1.0]
    """
    return _svals(_as_matrix(M, "M"))


def sensitivity(G: ArrayLike) -> ComplexArray:
    """Sensitivity ``S = (I + G)^-1``, shape ``(..., p, p)`` (raises if ``I + G`` is singular)."""
    g = _as_matrix(G, "G", square=True)
    eye = np.eye(g.shape[-1])
    try:
        return np.asarray(np.linalg.solve(eye + g, np.broadcast_to(eye, g.shape)))
    except np.linalg.LinAlgError as e:
        raise ConfigError("G: I + G is singular (closed loop on the stability boundary)") from e


def complementary_sensitivity(G: ArrayLike) -> ComplexArray:
    """Complementary sensitivity ``T = G (I + G)^-1 = (I + G)^-1 G = [I + G^-1]^-1``.

    The last form is the paper's (its ``a_m`` are the principal gains of ``T``).
    """
    g = _as_matrix(G, "G", square=True)
    eye = np.eye(g.shape[-1])
    try:
        return np.asarray(np.linalg.solve(eye + g, g))
    except np.linalg.LinAlgError as e:
        raise ConfigError("G: I + G is singular (closed loop on the stability boundary)") from e


def inverse_sensitivity(G: ArrayLike) -> FloatArray:
    """``sigma_min(I + G) = 1 / ||(I + G)^-1||``: eq. 6 (and eq. 5 as the paper prints it).

    The tight bound on ``sigma_max(Delta)`` for an additive perturbation of the loop gain
    ``G + Delta`` and for an inverse multiplicative one ``(I + Delta)^-1 G``; for SISO,
    ``|1 + G|``, the distance of the Nyquist plot from -1. Shape ``(...)``.
    """
    g = _as_matrix(G, "G", square=True)
    return _svals(np.eye(g.shape[-1]) + g)[..., -1]


def multiplicative_bound(G: ArrayLike) -> FloatArray:
    """``1 / sigma_max(T)``, ``T = G (I + G)^-1``: the correct eq. 5 (and eq. 7).

    The tight bound on ``sigma_max(Delta)`` for an ordinary multiplicative perturbation
    ``(I + Delta) G`` or ``G (I + Delta)``; for SISO ``|1 + G| / |G|``. It is ``inf`` where
    ``G = 0`` and ``0`` where ``I + G`` is singular. Shape ``(...)``.
    """
    g = _as_matrix(G, "G", square=True)
    eye = np.eye(g.shape[-1])
    rd = eye + g
    sv = _svals(rd)
    singular = sv[..., -1] <= np.finfo(float).eps * np.maximum(sv[..., 0], 1.0)
    rd = np.where(singular[..., None, None], eye, rd)
    t = np.linalg.solve(rd, g)
    out = _recip(_svals(t)[..., 0])
    return np.where(singular, 0.0, out)


def additive_bound(G: ArrayLike, K: ArrayLike | None = None) -> FloatArray:
    """Tight bound on ``sigma_max(Delta)`` for an additive perturbation, shape ``(...)``.

    ``K=None``: ``G`` is the loop gain and ``Delta`` adds to it, ``G + Delta``; the bound is
    ``sigma_min(I + G)`` (eq. 6, identical to :func:`inverse_sensitivity`).

    With ``K (..., m, p)``: ``G (..., p, m)`` is the *plant* ``P``, the loop gain is ``P K``,
    and ``Delta (p x m)`` adds to the plant, ``(P + Delta) K``; ``Delta`` then sees
    ``K S_o = K (I + P K)^-1`` and the bound is ``1 / sigma_max(K (I + P K)^-1)``.
    """
    if K is None:
        return inverse_sensitivity(G)
    p_ = _as_matrix(G, "G")
    k = _as_matrix(K, "K")
    p, m = p_.shape[-2:]
    if k.shape[-2:] != (m, p):
        raise DimensionError(
            f"K: expected shape (..., {m}, {p}) for a plant of shape (..., {p}, {m}), got {k.shape}"
        )
    eye = np.eye(p)
    rd = eye + p_ @ k
    sv = _svals(rd)
    singular = sv[..., -1] <= np.finfo(float).eps * np.maximum(sv[..., 0], 1.0)
    rd = np.where(singular[..., None, None], eye, rd)
    # K S_o = K (I + P K)^-1; transpose to solve: (K S_o)^T = (I + P K)^-T K^T
    ks = np.swapaxes(np.linalg.solve(np.swapaxes(rd, -1, -2), np.swapaxes(k, -1, -2)), -1, -2)
    out = _recip(_svals(ks)[..., 0])
    return np.where(singular, 0.0, out)


@dataclass(frozen=True)
class RobustnessBounds:
    """Unstructured robustness bounds of a loop gain over frequency (arrays of shape ``(...)``).

    ``inverse_sensitivity`` = ``sigma_min(I + G)`` (additive / inverse multiplicative, eq. 6),
    ``multiplicative_bound`` = ``1 / sigma_max(T)`` (ordinary multiplicative, correct eq. 5),
    ``loop_gains`` the principal gains of ``G`` and ``complementary_gains`` those of ``T`` (the
    paper's ``a``), both ``(..., p)`` descending.
    """

    inverse_sensitivity: FloatArray
    multiplicative_bound: FloatArray
    loop_gains: FloatArray
    complementary_gains: FloatArray


def robustness_bounds(G: ArrayLike) -> RobustnessBounds:
    """All unstructured bounds of ``G (..., p, p)`` at once (see :class:`RobustnessBounds`)."""
    g = _as_matrix(G, "G", square=True)
    eye = np.eye(g.shape[-1])
    rd = eye + g
    sv_rd = _svals(rd)
    singular = sv_rd[..., -1] <= np.finfo(float).eps * np.maximum(sv_rd[..., 0], 1.0)
    t = np.linalg.solve(np.where(singular[..., None, None], eye, rd), g)
    sv_t = np.where(singular[..., None], np.inf, _svals(t))
    mult = np.where(singular, 0.0, _recip(sv_t[..., 0]))
    return RobustnessBounds(
        inverse_sensitivity=sv_rd[..., -1],
        multiplicative_bound=mult,
        loop_gains=_svals(g),
        complementary_gains=sv_t,
    )


@dataclass(frozen=True)
class HarmonicBound:
    """Bounds of eq. 5-8 at one harmonic ``n w_b`` (fields of batch shape ``(...)``)."""

    harmonic: int
    omega: float
    inverse_sensitivity: FloatArray
    multiplicative_bound: FloatArray
    loop_gains: FloatArray
    complementary_gains: FloatArray

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (``paper.json``'s ``robustness`` entries use these keys)."""
        return {
            "harmonic": self.harmonic,
            "omega": self.omega,
            "inverse_sensitivity": np.asarray(self.inverse_sensitivity).tolist(),
            "multiplicative_bound": np.asarray(self.multiplicative_bound).tolist(),
            "loop_gains": np.asarray(self.loop_gains).tolist(),
            "complementary_gains": np.asarray(self.complementary_gains).tolist(),
        }


def harmonic_bounds(
    G_at_harmonics: ArrayLike, harmonics: Sequence[int], omega_b: float
) -> list[HarmonicBound]:
    """Eq. 7 (corrected) and eq. 8 at the harmonics ``n w_b``: one record per harmonic.

    ``G_at_harmonics`` has shape ``(..., n_h, p, p)`` (or ``(n_h,)`` SISO), axis ``-3`` running
    over ``harmonics`` (e.g. ``[1, 2]``); ``omega_b`` is the blade passing frequency (rad/s).
    Meeting these bounds at the harmonics alone does not prove robust stability (see the module
    docstring).

    >>> rec = harmonic_bounds(np.array([3.0 + 0j, -0.5 + 0j]), [1, 2], 135.72)
    >>> [(r.harmonic, r.omega, float(r.inverse_sensitivity), float(r.multiplicative_bound))
    ...  for r in rec]
    [(1, 135.72, 4.0, 1.3333333333333333), (2, 271.44, 0.5, 1.0)]
    """
    g = _as_matrix(G_at_harmonics, "G_at_harmonics", square=True)
    if g.ndim < 3:
        raise DimensionError(
            f"G_at_harmonics: expected shape (..., n_h, p, p), got {np.shape(G_at_harmonics)}"
        )
    hs = [int(h) for h in harmonics]
    if len(hs) != g.shape[-3] or any(h < 1 for h in hs):
        raise ConfigError(
            f"harmonics: expected {g.shape[-3]} integers >= 1 (one per G_at_harmonics[..., i, "
            f":, :]), got {list(harmonics)!r}"
        )
    wb = check_positive(omega_b, "omega_b")
    rb = robustness_bounds(g)
    return [
        HarmonicBound(
            harmonic=h,
            omega=h * wb,
            inverse_sensitivity=rb.inverse_sensitivity[..., i],
            multiplicative_bound=rb.multiplicative_bound[..., i],
            loop_gains=rb.loop_gains[..., i, :],
            complementary_gains=rb.complementary_gains[..., i, :],
        )
        for i, h in enumerate(hs)
    ]


# --------------------------------------------------------------------------------------------
# structured singular value
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MuBound:
    """Bounds on the structured singular value, ``lower <= mu <= upper`` (shape ``(...)``).

    ``scaling`` ``(..., n)`` is the optimal ``D = diag(scaling)`` (the last block scaled to 1),
    so that ``upper = sigma_max(D M D^-1)``; entries may be very large or small when the
    infimum is approached only as ``D`` goes to infinity (triangular ``M``).
    """

    upper: FloatArray
    lower: FloatArray
    scaling: FloatArray


def spectral_radius(M: ArrayLike) -> FloatArray:
    """``rho(M) = max |eig(M)|`` of ``M (..., n, n)``, shape ``(...)``."""
    m = _as_matrix(M, "M", square=True)
    return np.asarray(np.abs(np.linalg.eigvals(m)).max(axis=-1), dtype=np.float64)


def _top_pair(a: ComplexArray) -> tuple[FloatArray, ComplexArray, ComplexArray]:
    u, s, vh = np.linalg.svd(a)
    return s[..., 0], u[..., :, 0], np.conj(vh[..., 0, :])


def mu_upper_bound(
    M: ArrayLike,
    blocks: Sequence[int] | None = None,
    *,
    tol: float = 1e-10,
    radius: float = 30.0,
) -> MuBound:
    """D-scaled upper bound ``inf_D sigma_max(D M D^-1)`` on ``mu(M)``, with lower bounds.

    Perturbation structure: ``Delta = diag(Delta_1, ..., Delta_k)`` with full complex blocks of
    sizes ``blocks`` (default: ``n`` scalar complex blocks, one per channel);
    ``D = diag(d_1 I, ..., d_k I)``, ``d_i > 0``. ``sigma_max(e^X M e^-X)`` is convex in the
    diagonal ``X = log D`` (Sezginer & Overton, 1990); it is minimised over ``log d`` (within
    ``radius`` of the start) by bisection (two blocks) or the ellipsoid method (more blocks),
    vectorised over the batch, until the certified relative gap of the minimisation is below
    ``tol``. For up to three blocks the bound equals ``mu`` (Doyle, 1982).

    ``lower`` is ``max(rho(M), rho(M Q))`` with ``Q`` the diagonal unitary built from the phases
    of the optimal singular vectors (scalar blocks), a valid lower bound; for up to three scalar
    blocks the tests find ``(upper - lower) / upper < 1e-7`` on random complex 2x2 and 3x3 ``M``.
    Always ``rho(M) <= lower <= mu <= upper <= sigma_max(M)``.

    >>> M = np.array([[1.0, 10.0], [0.1, 1.0]])
    >>> b = mu_upper_bound(M)
    >>> round(float(b.upper), 9), round(float(b.lower), 9)   # rank-2, balanced by d = 10
    (2.0, 2.0)
    """
    m = _as_matrix(M, "M", square=True)
    n = m.shape[-1]
    bl = [1] * n if blocks is None else [int(b) for b in blocks]
    if any(b < 1 for b in bl) or sum(bl) != n:
        raise ConfigError(
            f"blocks: expected positive block sizes summing to {n} (the size of M), got {blocks!r}"
        )
    tol = check_positive(tol, "tol")
    radius = check_positive(radius, "radius")
    batch = m.shape[:-2]
    k = len(bl) - 1  # free log-scalings (last block fixed at d = 1)
    owner = np.repeat(np.arange(len(bl)), bl)  # block index of each scalar index
    indicator = (owner[:, None] == np.arange(k)[None, :]).astype(float)  # (n, k)
    rho = spectral_radius(m)

    def scaled(x: FloatArray) -> ComplexArray:
        lx = x @ indicator.T if k > 0 else np.zeros((*batch, n))
        return np.asarray(m * np.exp(lx[..., :, None] - lx[..., None, :]))

    def evaluate(x: FloatArray) -> tuple[FloatArray, FloatArray, ComplexArray, ComplexArray]:
        s, u, v = _top_pair(scaled(x))
        g = (np.abs(u) ** 2 - np.abs(v) ** 2) @ indicator  # d log(sigma) / dx, (..., k)
        return s, g, u, v

    x = np.zeros((*batch, k))
    if k > 0:
        # start from a few damped Osborne (Frobenius-balancing) sweeps
        absm2 = np.abs(m) ** 2 * (1.0 - np.eye(n))
        for _ in range(20):
            lx = x @ indicator.T
            e = np.exp(2.0 * (lx[..., :, None] - lx[..., None, :])) * absm2
            rows = e.sum(axis=-1) @ indicator
            cols = e.sum(axis=-2) @ indicator
            ok = (rows > 0) & (cols > 0)
            step = np.zeros_like(x)
            np.divide(np.log(np.where(ok, cols, 1.0) / np.where(ok, rows, 1.0)), 4.0, out=step)
            x = np.clip(x + 0.5 * step, -radius, radius)
    s, g, u, v = evaluate(x)
    best_s, best_x, best_u, best_v = s, x, u, v
    if k == 1:
        lo = x[..., 0] - radius
        hi = x[..., 0] + radius
        n_iter = int(np.ceil(np.log2(2.0 * radius / tol))) + 1
        for _ in range(n_iter):
            c = 0.5 * (lo + hi)
            s, g, u, v = evaluate(c[..., None])
            better = s < best_s
            best_s = np.where(better, s, best_s)
            best_x = np.where(better[..., None], c[..., None], best_x)
            best_u = np.where(better[..., None], u, best_u)
            best_v = np.where(better[..., None], v, best_v)
            hi = np.where(g[..., 0] > 0, c, hi)
            lo = np.where(g[..., 0] > 0, lo, c)
            if np.all(hi - lo < tol):
                break
    elif k >= 2:
        p_mat = np.broadcast_to(np.eye(k) * (radius**2 * k), (*batch, k, k)).copy()
        c = x.copy()
        max_iter = 80 * k * (k + 1) + 100
        gap = np.full(batch, np.inf)
        for _ in range(max_iter):
            s, g, u, v = evaluate(c)
            better = s < best_s
            best_s = np.where(better, s, best_s)
            best_x = np.where(better[..., None], c, best_x)
            best_u = np.where(better[..., None], u, best_u)
            best_v = np.where(better[..., None], v, best_v)
            pg = (p_mat @ g[..., None])[..., 0]
            gpg = np.einsum("...i,...i->...", g, pg)
            # certified: sigma(c) - sigma* <= sigma(c) sqrt(g' P g) (convexity, x* in ellipsoid)
            gap = np.minimum(gap, np.sqrt(np.maximum(gpg, 0.0)))
            if np.all(gap < tol):
                break
            live = gpg > 1e-300
            gt = pg / np.sqrt(np.where(live, gpg, 1.0))[..., None]
            c = np.where(live[..., None], c - gt / (k + 1), c)
            upd = (k * k / (k * k - 1.0)) * (
                p_mat - (2.0 / (k + 1)) * gt[..., :, None] * gt[..., None, :]
            )
            upd = 0.5 * (upd + np.swapaxes(upd, -1, -2))  # else round-off grows by k²/(k²-1)
            p_mat = np.where(live[..., None, None], upd, p_mat)
    scaling = np.exp(best_x @ indicator.T) if k > 0 else np.ones((*batch, n))
    lower = rho
    if all(b == 1 for b in bl) and n > 1:
        ph = np.angle(best_u) - np.angle(best_v)
        q = np.exp(-1j * ph)
        lower = np.maximum(rho, spectral_radius(m * q[..., None, :]))
    lower = np.minimum(lower, best_s)  # guard against round-off above the upper bound
    return MuBound(upper=best_s, lower=lower, scaling=scaling)


# --------------------------------------------------------------------------------------------
# classical margins (SISO)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class StabilityMargins:
    """Classical margins of a SISO loop (arrays of batch shape ``(...)``).

    ``gain_margin`` is ``1/|L|`` at the phase crossover (``inf`` if the phase never crosses
    -180 deg); ``gain_margin_db = 20 log10(gain_margin)``; ``phase_margin`` (deg) is
    ``180 + arg L`` at the gain crossover wrapped to (-180, 180] (``inf`` if ``|L|`` never
    crosses 1). With several crossings, the margin closest to instability is reported (smallest
    ``|log gain_margin|``, smallest ``|phase_margin|``), as python-control does.
    ``stability_margin`` is ``min |1 + L|`` (the SISO :func:`inverse_sensitivity`) and
    ``stability_margin_frequency`` where it occurs. Frequencies are ``nan`` where undefined.
    """

    gain_margin: FloatArray
    gain_margin_db: FloatArray
    phase_margin: FloatArray
    phase_crossover: FloatArray
    gain_crossover: FloatArray
    stability_margin: FloatArray
    stability_margin_frequency: FloatArray


def _interp_w(w: FloatArray, t: FloatArray) -> FloatArray:
    """Frequency at fraction ``t`` of each grid interval: log-linear, linear from 0."""
    w0, w1 = w[:-1], w[1:]
    pos = w0 > 0
    lw0 = np.log(np.where(pos, w0, 1.0))
    lw1 = np.log(np.where(pos, w1, 1.0))
    return np.asarray(np.where(pos, np.exp(lw0 + t * (lw1 - lw0)), w0 + t * (w1 - w0)))


def _wrap_pm(pm: FloatArray) -> FloatArray:
    return np.asarray(180.0 - np.mod(180.0 - pm, 360.0))


def stability_margins(L: ArrayLike, omega: ArrayLike) -> StabilityMargins:
    """Gain, phase and stability margins from SISO loop frequency data ``L (..., n_omega)``.

    ``omega`` (rad/s) must be strictly increasing. Crossings are interpolated between grid
    points: the unwrapped phase (deg) and ``log|L|`` linearly in ``log omega``, so the error is
    second order in the grid spacing; a crossing outside the grid is not found. For a
    transfer function use :func:`tf_margins` (exact, from polynomial roots).

    >>> w = np.logspace(-2, 2, 4001)
    >>> L = tf_response([2.0], [1.0, 3.0, 2.0, 0.0], w)       # 2 / (s (s+1) (s+2))
    >>> r = stability_margins(L, w)
    >>> round(float(r.gain_margin), 4), round(float(r.phase_crossover), 4)   # 6/2, sqrt(2)
    (3.0, 1.4142)
    """
    w = _as_omega(omega)
    lo = _as_complex(L, "L")
    if lo.ndim < 1 or lo.shape[-1] != w.size:
        raise DimensionError(
            f"L: expected shape (..., {w.size}) matching omega, got shape {lo.shape}"
        )
    if w.size < 2 or np.any(np.diff(w) <= 0):
        raise ConfigError("omega: expected at least 2 strictly increasing frequencies")
    if np.any(lo == 0):
        raise ConfigError("L: the loop response is exactly zero somewhere; phase is undefined")
    phase = np.rad2deg(np.unwrap(np.angle(lo), axis=-1))
    lmag = np.log(np.abs(lo))
    p0, p1 = phase[..., :-1], phase[..., 1:]
    m0, m1 = lmag[..., :-1], lmag[..., 1:]
    # phase crossover: unwrapped phase crosses -180 + 360 q
    f0 = np.floor((p0 + 180.0) / 360.0)
    f1 = np.floor((p1 + 180.0) / 360.0)
    cross_p = f0 != f1
    level = 360.0 * np.maximum(f0, f1) - 180.0
    dp = np.where(cross_p, p1 - p0, 1.0)
    tp = np.clip((level - p0) / dp, 0.0, 1.0)
    gm_all = np.exp(-(m0 + tp * (m1 - m0)))
    key_p = np.where(cross_p, np.abs(np.log(gm_all)), np.inf)
    ip = np.argmin(key_p, axis=-1)[..., None]
    has_p = np.take_along_axis(cross_p, ip, axis=-1)[..., 0]
    gm = np.where(has_p, np.take_along_axis(gm_all, ip, axis=-1)[..., 0], np.inf)
    wpc = np.where(has_p, np.take_along_axis(_interp_w(w, tp), ip, axis=-1)[..., 0], np.nan)
    # gain crossover: log|L| crosses 0
    cross_g = (m0 >= 0.0) != (m1 >= 0.0)
    dm = np.where(cross_g, m1 - m0, 1.0)
    tg = np.clip(-m0 / dm, 0.0, 1.0)
    pm_all = _wrap_pm(180.0 + p0 + tg * (p1 - p0))
    key_g = np.where(cross_g, np.abs(pm_all), np.inf)
    ig = np.argmin(key_g, axis=-1)[..., None]
    has_g = np.take_along_axis(cross_g, ig, axis=-1)[..., 0]
    pm = np.where(has_g, np.take_along_axis(pm_all, ig, axis=-1)[..., 0], np.inf)
    wgc = np.where(has_g, np.take_along_axis(_interp_w(w, tg), ig, axis=-1)[..., 0], np.nan)
    dist = np.abs(1.0 + lo)
    ism = np.argmin(dist, axis=-1)
    gm_db = np.full(gm.shape, np.inf)
    fin = np.isfinite(gm)
    gm_db[fin] = 20.0 * np.log10(gm[fin])
    return StabilityMargins(
        gain_margin=np.asarray(gm),
        gain_margin_db=gm_db,
        phase_margin=np.asarray(pm),
        phase_crossover=np.asarray(wpc),
        gain_crossover=np.asarray(wgc),
        stability_margin=dist.min(axis=-1),
        stability_margin_frequency=w[ism],
    )


def tf_margins(num: ArrayLike, den: ArrayLike) -> StabilityMargins:
    """Exact margins of a continuous SISO loop ``num(s)/den(s)`` (coefficients highest first).

    The phase crossovers are the positive real roots of ``Im[N(j w) conj(D(j w))] = 0`` with a
    negative real part, the gain crossovers those of ``|N(j w)|^2 - |D(j w)|^2 = 0``; the
    stability margin is ``min |1 + L|`` over ``w = 0``, the roots of its derivative and the limit
    ``w -> inf`` (reported at frequency ``inf``). Fields are
    0-d arrays. Crossings at ``w = 0`` (static gain) are ignored, as in python-control.

    >>> r = tf_margins([1.0], [1.0, 3.0, 3.0, 1.0])     # 1 / (s + 1)^3
    >>> round(float(r.gain_margin), 12), round(float(r.phase_crossover) ** 2, 12)
    (8.0, 3.0)
    """
    nu = as_array(num, "num", ndim=1)
    de = as_array(den, "den", ndim=1)
    if de.size == 0 or not np.any(de != 0.0):
        raise ConfigError("den: expected a nonzero polynomial")
    if nu.size == 0 or not np.any(nu != 0.0):
        raise ConfigError("num: expected a nonzero polynomial")

    def in_omega(c: FloatArray) -> ComplexArray:
        # coefficients of c(j w) as a polynomial in w (highest first)
        deg = np.arange(c.size - 1, -1, -1)
        return np.asarray(c * (1j) ** deg, dtype=np.complex128)

    nw, dw = in_omega(nu), in_omega(de)

    def pos_real_roots(poly: ComplexArray) -> FloatArray:
        pr = np.real_if_close(np.trim_zeros(poly, "f"), tol=1e6)
        pr = np.real(pr)
        if pr.size < 2:
            return np.zeros(0)
        r = np.roots(pr)
        keep = (np.abs(r.imag) <= 1e-7 * np.maximum(1.0, np.abs(r))) & (r.real > 1e-10)
        return np.unique(r.real[keep])

    def lval(wv: FloatArray) -> ComplexArray:
        return np.asarray(np.polyval(nu, 1j * wv) / np.polyval(de, 1j * wv))

    ndc = np.polymul(nw, np.conj(dw))
    wp = pos_real_roots(np.imag(ndc).astype(complex))
    lp = lval(wp)
    wp, lp = wp[lp.real < 0], lp[lp.real < 0]
    if wp.size:
        gms = 1.0 / np.abs(lp)
        i = int(np.argmin(np.abs(np.log(gms))))
        gm, wpc = float(gms[i]), float(wp[i])
    else:
        gm, wpc = np.inf, np.nan
    mag_c: FloatArray = np.polysub(
        np.real(np.polymul(nw, np.conj(nw))), np.real(np.polymul(dw, np.conj(dw)))
    )
    wg = pos_real_roots(mag_c.astype(complex))
    if wg.size:
        pms = _wrap_pm(180.0 + np.rad2deg(np.angle(lval(wg))))
        i = int(np.argmin(np.abs(pms)))
        pm, wgc = float(pms[i]), float(wg[i])
    else:
        pm, wgc = np.inf, np.nan
    # |1 + L|^2 = |D + N|^2 / |D|^2: stationary points are roots of a polynomial in w
    sw = np.polyadd(nw, dw)
    a_poly = np.real(np.polymul(sw, np.conj(sw)))
    b_poly = np.real(np.polymul(dw, np.conj(dw)))
    deriv = np.polysub(
        np.polymul(np.polyder(a_poly), b_poly), np.polymul(a_poly, np.polyder(b_poly))
    )
    cand = np.concatenate([[0.0], pos_real_roots(deriv.astype(complex))])
    cand = cand[np.polyval(de, 1j * cand) != 0]
    if cand.size == 0:
        cand = np.array([1.0])
    dvals = np.abs(1.0 + lval(cand))
    # the limit w -> inf (a strictly proper loop has |1 + L| -> 1 there)
    nt, dtr = np.trim_zeros(nu, "f"), np.trim_zeros(de, "f")
    if nt.size <= dtr.size:
        lim = 1.0 + (nt[0] / dtr[0] if nt.size == dtr.size else 0.0)
        cand = np.append(cand, np.inf)
        dvals = np.append(dvals, abs(lim))
    j = int(np.argmin(dvals))
    gm_db = 20.0 * np.log10(gm) if np.isfinite(gm) else np.inf
    return StabilityMargins(
        gain_margin=np.asarray(gm),
        gain_margin_db=np.asarray(gm_db),
        phase_margin=np.asarray(pm),
        phase_crossover=np.asarray(wpc),
        gain_crossover=np.asarray(wgc),
        stability_margin=np.asarray(float(dvals[j])),
        stability_margin_frequency=np.asarray(float(cand[j])),
    )


# --------------------------------------------------------------------------------------------
# closed-loop poles
# --------------------------------------------------------------------------------------------
def closed_loop_poles(A_cl: ArrayLike) -> ComplexArray:
    """Eigenvalues of the closed-loop state matrix ``A_cl (..., n, n)``, shape ``(..., n)``."""
    a = as_array(A_cl, "A_cl", min_ndim=2)
    if a.shape[-1] != a.shape[-2]:
        raise DimensionError(f"A_cl: expected square matrices (..., n, n), got shape {a.shape}")
    return np.asarray(np.linalg.eigvals(a), dtype=np.complex128)


def feedback_poles(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike | None = None, K: ArrayLike | None = None
) -> ComplexArray:
    """Poles of the loop ``(A, B, C, D)`` closed by ``u = -K y`` (``K=None``: unity, ``K = I``).

    ``A_cl = A - B K (I + D K)^-1 C`` (continuous or discrete alike). ``K (..., m, p)``.
    """
    a = as_array(A, "A", min_ndim=2)
    b = as_array(B, "B", min_ndim=2)
    c = as_array(C, "C", min_ndim=2)
    n = a.shape[-1]
    if a.shape[-2] != n or b.shape[-2] != n or c.shape[-1] != n:
        raise DimensionError(
            f"A, B, C: expected (..., n, n), (..., n, m), (..., p, n); got {a.shape}, "
            f"{b.shape}, {c.shape}"
        )
    p, m = c.shape[-2], b.shape[-1]
    d = np.zeros((p, m)) if D is None else as_array(D, "D", min_ndim=2)
    if d.shape[-2:] != (p, m):
        raise DimensionError(f"D: expected shape (..., {p}, {m}), got {d.shape}")
    if K is None:
        if p != m:
            raise DimensionError(f"K: unity feedback needs a square loop, got p={p}, m={m}")
        k = np.eye(p)
    else:
        k = as_array(K, "K", min_ndim=2)
        if k.shape[-2:] != (m, p):
            raise DimensionError(f"K: expected shape (..., {m}, {p}), got {k.shape}")
    eye = np.eye(p)
    try:
        y_of_x = np.linalg.solve(eye + d @ k, c)
    except np.linalg.LinAlgError as e:
        raise ConfigError("D, K: I + D K is singular (the loop is not well posed)") from e
    return closed_loop_poles(a - b @ k @ y_of_x)


def is_stable(poles: ArrayLike, dt: float | None = None) -> BoolArray:
    """Whether every pole on the last axis is stable: ``Re < 0`` (continuous) or ``|z| < 1``.

    >>> is_stable([[-1.0 + 2j, -0.1], [-1.0, 0.0]]).tolist()
    [True, False]
    """
    p = _as_complex(poles, "poles")
    if p.ndim < 1:
        p = p[None]
    if dt is None:
        return np.asarray(np.all(p.real < 0.0, axis=-1))
    check_positive(dt, "dt")
    return np.asarray(np.all(np.abs(p) < 1.0, axis=-1))
