"""KalmanFilter against filterpy, steady state, argument checks."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter as FPKalmanFilter

from triplex.errors import ConfigError, DimensionError
from triplex.sensors.kalman import KalmanFilter, steady_state_filter


def _random_model(rng: np.random.Generator, n: int, m: int) -> dict[str, np.ndarray]:
    a = rng.standard_normal((n, n))
    f = 0.9 * a / np.max(np.abs(np.linalg.eigvals(a)))
    h = rng.standard_normal((m, n))
    lq = rng.standard_normal((n, n))
    lr = rng.standard_normal((m, m))
    return {
        "F": f,
        "H": h,
        "Q": lq @ lq.T + 0.1 * np.eye(n),
        "R": lr @ lr.T + 0.1 * np.eye(m),
        "x0": rng.standard_normal(n),
        "P0": np.eye(n) * rng.uniform(0.5, 2.0),
        "Bu": rng.standard_normal((n, 1)),
    }


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_matches_filterpy_per_run_models(seed: int) -> None:
    rng = np.random.default_rng(seed)
    b, n, m, steps = 4, 3, 2, 25
    models = [_random_model(rng, n, m) for _ in range(b)]
    stack = {k: np.stack([md[k] for md in models]) for k in models[0]}
    kf = KalmanFilter(
        stack["F"], stack["H"], stack["Q"], stack["R"], stack["x0"], stack["P0"],
        batch=b, Bu=stack["Bu"],
    )  # fmt: skip
    refs = []
    for md in models:
        r = FPKalmanFilter(dim_x=n, dim_z=m, dim_u=1)
        r.F, r.H, r.Q, r.R, r.B = md["F"], md["H"], md["Q"], md["R"], md["Bu"]
        r.x, r.P = md["x0"].reshape(n, 1).copy(), md["P0"].copy()
        refs.append(r)
    z = rng.standard_normal((steps, b, m))
    u = rng.standard_normal((steps, b, 1))
    for t in range(steps):
        pred = kf.predict(u[t])
        out = kf.update(z[t])
        for i, r in enumerate(refs):
            r.predict(u=u[t, i].reshape(1, 1))
            np.testing.assert_allclose(pred.x[i], r.x[:, 0], rtol=1e-9, atol=1e-9)
            r.update(z[t, i].reshape(m, 1))
            np.testing.assert_allclose(out.x[i], r.x[:, 0], rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(out.P[i], r.P, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(out.y[i], r.y[:, 0], rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(kf.S[i], r.S, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(kf.SI[i], r.SI, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(kf.K[i], r.K, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(out.log_likelihood[i], r.log_likelihood, rtol=1e-9)


def test_shared_model_batch_equals_single_runs(rng: np.random.Generator) -> None:
    md = _random_model(rng, 2, 1)
    z = rng.standard_normal((30, 6, 1))
    kf = KalmanFilter(md["F"], md["H"], md["Q"], md["R"], batch=6)
    singles = [KalmanFilter(md["F"], md["H"], md["Q"], md["R"]) for _ in range(6)]
    for t in range(30):
        kf.predict()
        out = kf.update(z[t])
        for i, s in enumerate(singles):
            s.predict()
            o = s.update(z[t, i : i + 1])
            np.testing.assert_allclose(out.x[i], o.x[0], rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(out.y[i], o.y[0], rtol=1e-12, atol=1e-15)


def test_steady_state_is_the_limit_of_the_recursion(rng: np.random.Generator) -> None:
    md = _random_model(rng, 3, 2)
    ss = steady_state_filter(md["F"], md["H"], md["Q"], md["R"])
    kf = KalmanFilter(md["F"], md["H"], md["Q"], md["R"])
    for _ in range(400):
        kf.predict()
        kf.update(np.zeros((1, 2)))
    np.testing.assert_allclose(kf.K[0], ss.K, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(kf.S[0], ss.S, rtol=1e-8)
    np.testing.assert_allclose(kf.P[0], ss.P_post, rtol=1e-8, atol=1e-12)


def test_reset_equals_fresh(rng: np.random.Generator) -> None:
    md = _random_model(rng, 2, 2)
    z = rng.standard_normal((5, 3, 2))
    kf = KalmanFilter(md["F"], md["H"], md["Q"], md["R"], md["x0"], md["P0"], batch=3)
    first = []
    for t in range(5):
        kf.predict()
        first.append(kf.update(z[t]).x)
    kf.reset()
    for t in range(5):
        kf.predict()
        np.testing.assert_array_equal(kf.update(z[t]).x, first[t])


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"F": np.ones((2, 3))}, DimensionError, "F: expected a square"),
        ({"H": np.ones((1, 3))}, DimensionError, "H: expected shape"),
        ({"Q": np.array([[1.0, 0.5], [0.0, 1.0]])}, ConfigError, "Q: expected a symmetric"),
        ({"R": np.eye(2)}, DimensionError, "R: expected shape"),
        ({"x0": np.zeros(3)}, DimensionError, "x0"),
        ({"F": np.ones((3, 2, 2))}, DimensionError, "F: a per-run matrix"),
        ({"batch": 0}, ConfigError, "batch"),
    ],
)
def test_invalid_arguments(kwargs: dict[str, object], error: type[Exception], match: str) -> None:
    args: dict[str, object] = {"F": np.eye(2), "H": np.ones((1, 2)), "Q": np.eye(2), "R": [[1.0]]}
    args.update(kwargs)
    with pytest.raises(error, match=match):
        KalmanFilter(**args)  # type: ignore[arg-type]


def test_update_checks_measurement_shape() -> None:
    kf = KalmanFilter(np.eye(2), np.ones((1, 2)), np.eye(2), [[1.0]], batch=2)
    with pytest.raises(DimensionError, match="z: expected shape"):
        kf.update(np.zeros((3, 1)))
    with pytest.raises(ConfigError, match="u: the filter was built without"):
        kf.predict(np.zeros(1))


def test_reset_with_a_mask_restarts_only_those_runs() -> None:
    rng = np.random.default_rng(3)
    z = rng.standard_normal((20, 2, 1))
    kf = KalmanFilter([[1.0]], [[1.0]], [[0.01]], [[1.0]], batch=2)
    for k in range(10):
        kf.predict()
        kf.update(z[k])
    kept = kf.x[1].copy()
    kf.reset([True, False])
    assert kf.x[0].tolist() == [0.0] and kf.P[0].tolist() == [[1.0]]
    assert kf.x[1].tolist() == kept.tolist()
    fresh = KalmanFilter([[1.0]], [[1.0]], [[0.01]], [[1.0]], batch=1)
    for k in range(10, 20):
        kf.predict()
        kf.update(z[k])
        fresh.predict()
        fresh.update(z[k][:1])
        assert kf.x[0].tolist() == fresh.x[0].tolist()
    with pytest.raises(DimensionError, match="mask"):
        kf.reset([True, False, True])
