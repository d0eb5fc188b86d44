"""The compiled kernels: one implementation, the same bits alone or in a batch, serial or on
every core, and the same numbers as a straightforward evaluation."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from triplex._arrays import row_matmul
from triplex._kernels import PARALLEL_WORK
from triplex.loop.config import OMEGA_B
from triplex.sensors import _glrt_kernels
from triplex.sensors.glrt import GLRDetector, VarianceGLRDetector, harmonic_signature
from triplex.sensors.kalman import KalmanFilter

BIG = _glrt_kernels.PARALLEL_ROWS + 72  # rows enough for the parallel driver


def _signatures(w: int) -> dict[str, tuple[object, object]]:
    """(innovation covariance, signature) of each code path of the mean GLR kernel."""
    two = np.stack([np.eye(2), np.eye(2) * 0.5], 0)[np.arange(w) % 2]  # (W, 2, 2), m = 2
    return {
        "p1": (1.0, None),
        "p5 (monitor)": (2.0, harmonic_signature(w, 5e-4, [OMEGA_B, 2 * OMEGA_B])),
        "p3 generic": (1.0, harmonic_signature(w, 5e-4, [OMEGA_B])),
        "m2 generic": (np.array([[1.0, 0.3], [0.3, 2.0]]), two),
    }


@pytest.mark.parametrize("case", ["p1", "p5 (monitor)", "p3 generic", "m2 generic"])
def test_mean_glr_batch_on_every_core_equals_each_run_alone(case: str) -> None:
    w = 24
    cov, sig = _signatures(w)[case]
    det = GLRDetector(w, 30.0, cov, sig)
    m = det.dim
    rng = np.random.default_rng(3)
    e = rng.standard_normal((70, BIG, m))
    e[40:, ::5] += 3.0  # jumps in every fifth run
    picks = [0, 1, 77, BIG - 1]
    alone = [GLRDetector(w, 30.0, cov, sig) for _ in picks]
    for t in range(70):
        if t == 30:  # a partial reset mid-way, in the batch and alone
            mask = np.zeros(BIG, dtype=bool)
            mask[77] = True
            det.reset(mask)
            alone[2].reset(np.array([True]))
        rb = det.update(e[t])
        for a, i in zip(alone, picks, strict=True):
            ra = a.update(e[t, i : i + 1])
            for f in rb._fields:
                assert np.array_equal(getattr(rb, f)[i], getattr(ra, f)[0]), (f, t, i)
    assert rb.alarm[::5].all() and not rb.alarm[1::5].any()


def test_variance_glr_batch_equals_runs_alone_and_the_full_evaluation() -> None:
    """The pruned kernel against every candidate evaluated (numpy, no pruning)."""
    w, steps = 30, 80
    det = VarianceGLRDetector(w, 25.0, 2.0)
    rng = np.random.default_rng(4)
    e = rng.standard_normal((steps, BIG, 1)) * np.sqrt(2.0)
    e[50:, ::4] *= 3.0
    alone = VarianceGLRDetector(w, 25.0, 2.0)
    hist = []
    for t in range(steps):
        rb = det.update(e[t])
        ra = alone.update(e[t, 5:6])
        for f in rb._fields:
            assert np.array_equal(getattr(rb, f)[5], getattr(ra, f)[0]), (f, t)
        hist.append(e[t, :, 0] ** 2 / 2.0)
        q = np.array(hist[-w:])[::-1]  # newest first: age 0, 1, ...
        n = np.arange(1, q.shape[0] + 1)[:, None]
        lam = np.cumsum(q, axis=0) / n
        full = np.where(lam > 1.0, n * (lam - 1.0 - np.log(np.maximum(lam, 1.0))), 0.0)
        np.testing.assert_allclose(rb.statistic, full.max(axis=0), rtol=1e-12, atol=0.0)
        # the maximiser where there is one (all-zero windows tie: any candidate is theirs),
        # before an alarm latches it
        pos = (full.max(axis=0) > 0.0) & ~rb.alarm
        assert np.array_equal(rb.jump_time[pos], (t - np.argmax(full, axis=0))[pos])
    assert rb.alarm[0] and rb.alarm[4]


def test_variance_glr_pruning_hint_changes_no_bit() -> None:
    """The kernel's hint (the slot that won the step before) only orders the pruning: a
    detector whose hints are overwritten with arbitrary slots (valid, stale, out of the window)
    before every step gives the same bits as one left alone, faults and resets included."""
    w, steps = 40, 120
    rng = np.random.default_rng(11)
    e = rng.standard_normal((steps, BIG, 1))
    e[60:, ::3] *= 2.5
    left, scrambled = VarianceGLRDetector(w, 25.0, 1.0), VarianceGLRDetector(w, 25.0, 1.0)
    for t in range(steps):
        if t == 90:
            mask = np.zeros(BIG, dtype=bool)
            mask[::7] = True
            left.reset(mask)
            scrambled.reset(mask)
        if t > 0:
            scrambled._hint[:] = rng.integers(-3, w + 3, BIG)
        ra, rb = left.update(e[t]), scrambled.update(e[t])
        for f in ra._fields:
            assert np.array_equal(getattr(ra, f), getattr(rb, f)), (f, t)
    assert ra.alarm[::3].all() and not ra.alarm[1::3].any()


_THREADS_SCRIPT = textwrap.dedent("""
    import hashlib, numba, numpy as np
    from triplex.sensors import _glrt_kernels as g
    from triplex.sensors.glrt import GLRDetector, VarianceGLRDetector, harmonic_signature
    rows, w = g.PARALLEL_ROWS * 3 + 5, 60
    rng = np.random.default_rng(9)
    e = rng.standard_normal((150, rows, 1))
    e[90:, ::3] *= 3.0
    e[100:, 1::3] += 2.0
    out = []
    for threads in (1, 3):
        numba.set_num_threads(threads)
        dets = (GLRDetector(w, 40.0, 1.0, harmonic_signature(w, 5e-4, [135.72, 271.44])),
                VarianceGLRDetector(w, 25.0, 1.0))
        h = hashlib.sha256()
        for t in range(150):
            for d in dets:
                for a in d.update(e[t]):
                    h.update(np.ascontiguousarray(a).tobytes())
        out.append(h.hexdigest())
    print(numba.get_num_threads(), out[0] == out[1])
""")


def test_the_parallel_kernels_give_the_same_bits_on_one_thread_and_on_three() -> None:
    """The suite runs numba on one thread per test process (``tests/conftest.py``); here the
    parallel drivers of both GLR kernels run in a fresh interpreter allowed three threads
    (more than the machine's cores is allowed), on one thread and on three: the same bits."""
    env = {**os.environ, "NUMBA_NUM_THREADS": "3"}
    env.pop("PYTEST_XDIST_WORKER", None)
    r = subprocess.run([sys.executable, "-c", _THREADS_SCRIPT], env=env, capture_output=True,
                       text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["3", "True"]


_LAYER_SCRIPT = textwrap.dedent("""
    import numba, numpy as np
    import triplex
    from triplex.sensors import _glrt_kernels as g
    from triplex import GLRDetector
    GLRDetector(20, 40.0, 1.0).update(np.zeros((g.PARALLEL_ROWS + 1, 1)))  # a parallel region
    print(numba.threading_layer(), triplex._threading.LOADED is not None)
""")


def test_importing_triplex_makes_the_tbb_wheel_numbas_threading_layer() -> None:
    """pip's ``tbb`` wheel (a dependency on Linux x86-64) is not on the loader's path; importing
    triplex loads it (``triplex/_threading.py``), so numba's default choice is TBB, in a fresh
    interpreter with no ``NUMBA_THREADING_LAYER`` or ``LD_LIBRARY_PATH``; where the wheel is
    absent numba chooses as it did."""
    from importlib import metadata

    try:
        metadata.distribution("tbb")
        expected = ["tbb", "True"]
    except metadata.PackageNotFoundError:
        expected = None
    drop = ("NUMBA_THREADING_LAYER", "LD_LIBRARY_PATH", "PYTEST_XDIST_WORKER")
    env = {k: v for k, v in os.environ.items() if k not in drop}
    r = subprocess.run([sys.executable, "-c", _LAYER_SCRIPT], env=env, capture_output=True,
                       text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = r.stdout.split()
    if expected is None:
        assert out[0] in ("omp", "workqueue") and out[1] == "False", out
        return
    assert out == expected
    # a layer the user chooses is the one used (Linux x86-64, where numba's wheel has OpenMP)
    omp = subprocess.run([sys.executable, "-c", _LAYER_SCRIPT], capture_output=True, text=True,
                         env={**env, "NUMBA_THREADING_LAYER": "omp"}, timeout=300)  # fmt: skip
    assert omp.returncode == 0, omp.stderr
    assert omp.stdout.split() == ["omp", "True"]


def test_kalman_batch_equals_each_filter_alone_bit_for_bit() -> None:
    rng = np.random.default_rng(5)
    b, n, m = 40, 3, 2
    f = np.eye(n) + 0.05 * rng.standard_normal((b, n, n))
    h = rng.standard_normal((m, n))
    q = np.eye(n) * 0.1
    r = np.array([[1.0, 0.2], [0.2, 0.5]])
    kf = KalmanFilter(f, h, q, r, batch=b)
    ones = [KalmanFilter(f[i], h, q, r) for i in (0, 17, 39)]
    z = rng.standard_normal((20, b, m))
    for t in range(20):
        kf.predict()
        out = kf.update(z[t])
        for one, i in zip(ones, (0, 17, 39), strict=True):
            one.predict()
            o = one.update(z[t, i : i + 1])
            for fld in out._fields:
                assert np.array_equal(getattr(out, fld)[i], getattr(o, fld)[0]), (fld, t)


def test_kalman_results_are_not_changed_by_later_steps_or_a_reset() -> None:
    kf = KalmanFilter([[1.0]], [[1.0]], [[0.1]], [[1.0]], batch=3)
    kf.predict()
    first = kf.update([[1.0], [2.0], [3.0]])
    kept = [a.copy() for a in first]
    kf.predict()
    kf.update([[5.0], [5.0], [5.0]])
    kf.reset(np.array([True, False, True]))
    for a, b in zip(first, kept, strict=True):
        assert np.array_equal(a, b)
    assert kf.x[:, 0].tolist()[0] == 0.0 and kf.x[1, 0] != 0.0


def test_kalman_rejects_a_covariance_that_is_not_positive_definite() -> None:
    kf = KalmanFilter([[1.0]], [[1.0]], [[0.0]], [[-2.0]], P0=[[1.0]])
    kf.predict()
    with pytest.raises(Exception, match="not positive definite"):
        kf.update([[1.0]])


@pytest.mark.parametrize("rows", [1, 7, PARALLEL_WORK // 49 + 1])
def test_row_matmul_sums_each_row_in_order_serial_or_parallel(rows: int) -> None:
    rng = np.random.default_rng(6)
    x = rng.standard_normal((rows, 7))
    m = rng.standard_normal((7, 7))
    out = row_matmul(x, m)
    np.testing.assert_allclose(out, x @ m.T, rtol=1e-12, atol=1e-12)
    for i in {0, rows // 2, rows - 1}:
        assert np.array_equal(out[i], row_matmul(x[i : i + 1], m)[0])
        acc = np.zeros(7)
        for j in range(7):  # the documented order: j = 0, 1, ..., n - 1
            acc = acc + x[i, j] * m[:, j]
        assert np.array_equal(out[i], acc)


def test_a_simulation_compiles_nothing_after_the_warm_up() -> None:
    """Every kernel specialisation the system calls is loaded by warm_up() or by its part's
    constructor when a channel or the physics is built: none is compiled in a frame (a channel
    process would miss its deadline), in the serial or the parallel drivers, with faults."""
    import importlib

    import numba

    from faults import REFERENCE_SIZES, Fault
    from triplex.system import Simulation, reference_system
    from triplex.system.warmup import KERNEL_MODULES, warm_up

    modules = [importlib.import_module(name) for name in KERNEL_MODULES]

    def signatures() -> dict[str, int]:
        return {
            f"{m.__name__}.{n}": len(f.signatures)
            for m in modules
            for n, f in vars(m).items()
            if isinstance(f, numba.core.registry.CPUDispatcher)
        }

    warm_up()
    faults = [Fault(p, 1 + i % 3, k, at=0.01, **REFERENCE_SIZES[(p, k)])
              for i, (p, k) in enumerate(REFERENCE_SIZES)]  # fmt: skip
    # past identify_after and a first identification update, so that every kernel runs
    for batch in (1, 200):
        with Simulation(reference_system(), faults, duration=0.45, seeds=range(batch)) as sim:
            before = signatures()  # the parts are built: their kernels are loaded
            sim.run()
            assert signatures() == before


def test_the_kernels_status_codes_are_the_enums() -> None:
    """The compiled kernels use plain integers for the planes' statuses: the same as the enums
    (a renumbered enum would otherwise silently change what a kernel means)."""
    import triplex.processors._voting_kernels as vk
    import triplex.sensors._monitor_kernels as mk
    import triplex.system._recorder_kernels as rk
    from triplex import SensorStatus, ServoStatus, VoterStatus

    assert (vk._NOMINAL, vk._CONFIRMING, vk._DEGRADED, vk._SIMPLEX, vk._HOLDING, vk._FAILED) == (
        tuple(VoterStatus)
    )
    assert (
        mk._ALL_GOOD, mk._DISAGREEMENT, mk._ONE_ISOLATED, mk._SIMPLEX, mk._FAILED
    ) == tuple(SensorStatus)  # fmt: skip
    assert rk._SENSOR_FAILED == SensorStatus.FAILED
    assert rk._VOTER_FAILED == VoterStatus.FAILED
    assert rk._SERVO_FAILED == ServoStatus.FAILED
