"""Batched linear Kalman filter: the residual generator of plane 1 (paper section 7.a, eq. 9).

Model, for every run of a batch of ``B`` runs::

    x(k+1) = F x(k) + Bu u(k) + w(k),   w ~ N(0, Q)
    z(k)   = H x(k) + v(k),             v ~ N(0, R)

:class:`KalmanFilter` follows filterpy's ``KalmanFilter`` (``predict`` then ``update``, the same
equations, Joseph-form covariance update) but keeps a whole batch at once: the state ``x`` has
shape ``(B, n)``, the covariance ``P`` ``(B, n, n)``. Model matrices are either shared (``(n, n)``)
or per run (``(B, n, n)``). After :meth:`KalmanFilter.update` the innovation ``y`` (eq. 9),
its covariance ``S`` and ``SI = S^-1`` are exposed as filterpy does; they are the GLR test's
inputs (:mod:`triplex.sensors.glrt`).

:func:`steady_state_filter` gives the constant gain and innovation covariance a filter converges
to; with them the failure signatures of :mod:`triplex.sensors.glrt` depend only on the age of a
jump.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from triplex._arrays import FloatArray, as_array, as_flags, as_input, check_int
from triplex.errors import ConfigError, DimensionError
from triplex.sensors._kalman_kernels import kalman_predict, kalman_update

__all__ = ["KalmanFilter", "KalmanPrediction", "KalmanUpdate", "SteadyState", "steady_state_filter"]


class KalmanPrediction(NamedTuple):
    """Result of :meth:`KalmanFilter.predict`: the prior ``x`` (B, n) and ``P`` (B, n, n)."""

    x: FloatArray
    P: FloatArray


class KalmanUpdate(NamedTuple):
    """Result of :meth:`KalmanFilter.update`.

    ``x`` (B, n) and ``P`` (B, n, n) are the posterior; ``y`` (B, m) the innovation
    ``z - H x_prior`` (eq. 9), ``S`` (B, m, m) its covariance, ``SI`` the inverse of ``S``, ``K``
    (B, n, m) the gain and ``log_likelihood`` (B,) the Gaussian log density of ``y``.
    """

    x: FloatArray
    P: FloatArray
    y: FloatArray
    S: FloatArray
    SI: FloatArray
    K: FloatArray
    log_likelihood: FloatArray


class SteadyState(NamedTuple):
    """Steady-state filter: gain ``K`` (n, m), prior and posterior covariances, innovation cov."""

    K: FloatArray
    P_prior: FloatArray
    P_post: FloatArray
    S: FloatArray


def _matrix(
    a: ArrayLike, name: str, rows: int, cols: int, batch: int, *, symmetric: bool = False
) -> FloatArray:
    """A model matrix of shape (rows, cols) shared by all runs, or (batch, rows, cols)."""
    m = as_array(a, name)
    if m.ndim == 0 and rows == cols == 1:
        m = m.reshape(1, 1)
    if m.ndim not in (2, 3) or m.shape[-2:] != (rows, cols):
        raise DimensionError(
            f"{name}: expected shape ({rows}, {cols}) or ({batch}, {rows}, {cols}), got {m.shape}"
        )
    if m.ndim == 3 and m.shape[0] != batch:
        raise DimensionError(
            f"{name}: a per-run matrix needs a leading axis of size batch={batch}, got {m.shape}"
        )
    if symmetric and not np.allclose(m, np.swapaxes(m, -1, -2), rtol=1e-10, atol=0.0):
        raise ConfigError(f"{name}: expected a symmetric matrix")
    return np.array(m, dtype=np.float64)


def _t(a: FloatArray) -> FloatArray:
    return np.swapaxes(a, -1, -2)


class KalmanFilter:
    """A batch of linear Kalman filters stepped together (filterpy's equations, vectorised).

    Parameters
    ----------
    F, H, Q, R:
        Transition (n, n), measurement (m, n), process noise (n, n) and measurement noise (m, m)
        matrices, each shared or per run (a leading axis of size ``batch``).
    x0, P0:
        Initial state (n,) or (batch, n) and covariance (n, n) or (batch, n, n); zeros and the
        identity by default, as in filterpy.
    batch:
        Number of runs ``B``.
    Bu:
        Optional control matrix (n, p) or (batch, n, p) for :meth:`predict`'s ``u``.

    >>> kf = KalmanFilter(F=[[1.0]], H=[[1.0]], Q=[[0.0]], R=[[1.0]], P0=[[1.0]], batch=2)
    >>> _ = kf.predict()
    >>> r = kf.update([[2.0], [4.0]])
    >>> r.x[:, 0].tolist(), r.y[:, 0].tolist(), float(r.S[0, 0, 0])
    ([1.0, 2.0], [2.0, 4.0], 2.0)
    """

    def __init__(
        self,
        F: ArrayLike,
        H: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        x0: ArrayLike | None = None,
        P0: ArrayLike | None = None,
        *,
        batch: int = 1,
        Bu: ArrayLike | None = None,
    ) -> None:
        self.batch = check_int(batch, "batch", 1)
        f = as_array(F, "F")
        h = as_array(H, "H")
        if f.ndim < 2 or f.shape[-1] != f.shape[-2]:
            raise DimensionError(f"F: expected a square matrix (n, n), got shape {f.shape}")
        if h.ndim < 2 or h.shape[-1] != f.shape[-1]:
            raise DimensionError(
                f"H: expected shape (m, {f.shape[-1]}) to match F, got shape {h.shape}"
            )
        n, m = f.shape[-1], h.shape[-2]
        self.dim_x, self.dim_z = n, m
        self.F = _matrix(f, "F", n, n, batch)
        self.H = _matrix(h, "H", m, n, batch)
        self.Q = _matrix(Q, "Q", n, n, batch, symmetric=True)
        self.R = _matrix(R, "R", m, m, batch, symmetric=True)
        self.Bu: FloatArray | None = None
        if Bu is not None:
            bu = as_array(Bu, "Bu")
            if bu.ndim not in (2, 3) or bu.shape[-2] != n:
                raise DimensionError(f"Bu: expected shape ({n}, p), got {bu.shape}")
            self.Bu = _matrix(bu, "Bu", n, bu.shape[-1], batch)
        x = np.zeros(n) if x0 is None else as_array(x0, "x0", last=n)
        p = np.eye(n) if P0 is None else _matrix(P0, "P0", n, n, batch, symmetric=True)
        if x.ndim not in (1, 2) or (x.ndim == 2 and x.shape[0] != batch):
            raise DimensionError(f"x0: expected shape ({n},) or ({batch}, {n}), got {x.shape}")
        self._x0 = np.broadcast_to(x, (batch, n)).copy()
        self._P0 = np.broadcast_to(p, (batch, n, n)).copy()
        self._eye = np.eye(n)
        self.reset()

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Return to the initial state (``x0``, ``P0``; innovations cleared to zero), for every
        run or only those where the boolean ``mask`` (B,) is true."""
        if mask is not None:
            rows = as_flags(mask, "mask", ndim=1)
            if rows.shape[0] != self.batch:
                raise DimensionError(f"mask: expected shape ({self.batch},), got {rows.shape}")
            # new arrays, not writes into old ones: a step's results stay as they were
            for name, start in (("x", self._x0), ("P", self._P0)):
                for attr in (name, f"{name}_prior", f"{name}_post"):
                    a = getattr(self, attr).copy()
                    a[rows] = start[rows]
                    setattr(self, attr, a)
            for attr in ("y", "S", "SI", "K", "log_likelihood"):
                a = getattr(self, attr).copy()
                a[rows] = 0.0
                setattr(self, attr, a)
            return
        b, n, m = self.batch, self.dim_x, self.dim_z
        self.x: FloatArray = self._x0.copy()
        self.P: FloatArray = self._P0.copy()
        self.x_prior: FloatArray = self.x.copy()
        self.P_prior: FloatArray = self.P.copy()
        self.x_post: FloatArray = self.x.copy()
        self.P_post: FloatArray = self.P.copy()
        self.y: FloatArray = np.zeros((b, m))
        self.S: FloatArray = np.zeros((b, m, m))
        self.SI: FloatArray = np.zeros((b, m, m))
        self.K: FloatArray = np.zeros((b, n, m))
        self.log_likelihood: FloatArray = np.zeros(b)

    def predict(self, u: ArrayLike | None = None) -> KalmanPrediction:
        """Propagate: ``x = F x + Bu u``, ``P = F P F' + Q``. ``u`` is (p,) or (B, p).

        ``u`` is checked as ``z`` in :meth:`update` (real, finite, ``|u| <= 1e100``)."""
        if u is not None:
            if self.Bu is None:
                raise ConfigError("u: the filter was built without a control matrix Bu")
            p = self.Bu.shape[-1]
            ua = as_input(u, "u", last=p, runs=False)
            if ua.shape not in ((p,), (self.batch, p)):
                raise DimensionError(
                    f"u: expected shape ({p},) or ({self.batch}, {p}), got {ua.shape}"
                )
            bu = _lead(self.Bu)
            uu = np.ascontiguousarray(ua.reshape(-1, ua.shape[-1]))
        else:
            bu = np.zeros((1, self.dim_x, 0))
            uu = np.zeros((1, 0))
        self.x, self.P = kalman_predict(
            _c(self.x), _c(self.P), _lead(self.F), _lead(self.Q), bu, uu
        )
        self.x_prior = self.x
        self.P_prior = self.P
        return KalmanPrediction(self.x, self.P)

    def update(self, z: ArrayLike) -> KalmanUpdate:
        """Correct with measurements ``z`` of shape (B, m) (or (B,) when m == 1).

        The arrays of the result are the filter's new ``x``, ``P``, ``y``, ... themselves (no
        copies): every step replaces them with new arrays and never writes into old ones.

        ``z`` holds real numbers (bool, complex, object or string arrays are a
        :class:`DimensionError`); NaN, infinity and ``|z| > 1e100``
        (:data:`triplex._arrays.MAX_MAGNITUDE`: the log-likelihood squares the innovation) are
        a :class:`NonFiniteError`, and a refused update leaves the filter as it was."""
        za = as_input(z, "z", runs=False)
        if za.ndim == 1 and self.dim_z == 1:
            za = za[:, None]
        if za.shape != (self.batch, self.dim_z):
            raise DimensionError(f"z: expected shape ({self.batch}, {self.dim_z}), got {za.shape}")
        try:
            out = kalman_update(_c(self.x), _c(self.P), _c(za), _lead(self.H), _lead(self.R))
        except ValueError as e:
            raise ConfigError(f"R, P: {e}") from None
        self.x, self.P, self.y, self.S, self.SI, self.K, self.log_likelihood = out
        self.x_post = self.x
        self.P_post = self.P
        return KalmanUpdate(*out)


def _c(a: FloatArray) -> FloatArray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _lead(a: FloatArray) -> FloatArray:
    """A model matrix with its leading axis: 1 (shared by every run) or B (per run)."""
    return _c(a if a.ndim == 3 else a[None])


def steady_state_filter(F: ArrayLike, H: ArrayLike, Q: ArrayLike, R: ArrayLike) -> SteadyState:
    """Steady-state gain and covariances of a time-invariant filter (discrete Riccati equation).

    ``K`` is the gain applied in :meth:`KalmanFilter.update` (x_post = x_prior + K y), ``S`` the
    innovation covariance ``H P_prior H' + R``. Raises :class:`ConfigError` when the Riccati
    equation has no stabilising solution (e.g. an undetectable unstable mode).

    >>> ss = steady_state_filter([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(ss.P_prior[0, 0]), 6)  # the golden ratio, (1 + 5**0.5) / 2
    1.618034
    """
    f = as_array(F, "F", ndim=2)
    if f.shape[0] != f.shape[1]:
        raise DimensionError(f"F: expected a square matrix (n, n), got shape {f.shape}")
    n = f.shape[0]
    h = as_array(H, "H", ndim=2, last=n)
    m = h.shape[0]
    q = _matrix(Q, "Q", n, n, 1, symmetric=True)
    r = _matrix(R, "R", m, m, 1, symmetric=True)
    try:
        p = scipy.linalg.solve_discrete_are(f.T, h.T, q, r)
    except (np.linalg.LinAlgError, ValueError) as e:
        raise ConfigError(
            f"F, H, Q, R: the Riccati equation has no stabilising solution ({e})"
        ) from e
    s = h @ p @ h.T + r
    k = p @ h.T @ np.linalg.inv(s)
    i_kh = np.eye(n) - k @ h
    p_post = i_kh @ p @ i_kh.T + k @ r @ k.T
    return SteadyState(np.asarray(k), np.asarray(p), np.asarray(p_post), np.asarray(s))
