"""The benchmark suite runs (tiny sizes, once) and its comparisons hold: the same numbers as
filterpy, the same statistics as a recomputation, the same decisions as the reference system.
No speed is asserted here: speed is what ``python -m benchmarks`` measures."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from triplex.apps.cli import main

ROOT = Path(__file__).resolve().parent.parent


def _suite(tmp_path: Path, only: str) -> dict[str, object]:
    out = tmp_path / "bench.json"
    r = subprocess.run(
        [sys.executable, "-m", "benchmarks", "--quick", "--only", only, "--json", str(out)],
        cwd=ROOT, capture_output=True, text=True, check=False, timeout=600,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    data = json.loads(out.read_text())
    assert isinstance(data, dict)
    return data


@pytest.mark.slow
def test_the_suite_runs_and_its_baselines_agree(tmp_path: Path) -> None:
    data = _suite(tmp_path, "kalman,glr,system,campaign")
    kal, glr, system = data["kalman"], data["glr"], data["system"]
    assert isinstance(kal, list) and isinstance(glr, list) and isinstance(system, list)
    assert {(r["model"], r["batch"]) for r in kal} == {
        (m, b) for m in ("pair bias (n=1, m=1)", "constant velocity (n=2, m=1)") for b in (1, 10)
    }
    assert all(r["max_abs_diff"] < 1e-9 and r["speedup"] > 0 for r in kal)
    assert len(glr) == 8 and all(r["same_alarms"] and r["max_rel_diff"] < 1e-6 for r in glr)
    assert len(system) == 4
    assert all(r["reference"]["same_decisions"] and r["run_steps_per_s"] > 0 for r in system)
    camp = data["campaign"]
    assert camp["runs"] == 16 and camp["run_steps"] == 16 * 400
    assert camp["bare_s"]["median"] > 0 and camp["one_worker_s"]["median"] > 0


@pytest.mark.slow
def test_the_compile_benchmark_runs(tmp_path: Path) -> None:
    data = _suite(tmp_path, "compile")
    comp = data["compile"]
    assert isinstance(comp, dict)
    assert comp["compile (empty cache)"]["kernels_s"][0] > comp["load (cached)"]["kernels_s"][0]


def test_triplex_bench_passes_its_arguments_to_the_suite(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["bench", "--only", "nope"]) == 2
    assert "unknown benchmark 'nope'" in capsys.readouterr().err
    assert main(["bench", "--only", "system", "--duration", "-1"]) == 2
    assert "--duration must be a number of seconds > 0, got -1.0" in capsys.readouterr().err
    assert main(["bench", "--repeat", "0"]) == 2
    assert "--repeat must be >= 1" in capsys.readouterr().err


@pytest.mark.slow
def test_the_reference_system_makes_the_decisions_of_the_library_on_every_fault_kind() -> None:
    """The straightforward reference (filterpy filters, recomputing GLR tests, one run at a
    time) and the batched engine agree on every metric, one run per reference fault kind.
    Slow (the reference is plain Python: 42.8 s with ``--durations`` on 2 cores shared with a
    claims run); ``python -m benchmarks`` makes the same
    comparison on every run (its ``same_decisions``)."""
    import numpy as np

    from benchmarks.bench_system import fault_load
    from benchmarks.reference import simulate_reference
    from faults import REFERENCE_SIZES
    from triplex.system import reference_system, simulate

    runs, duration = len(REFERENCE_SIZES), 0.1
    faults = fault_load(runs, duration)
    ref = simulate_reference(reference_system(), faults, duration, list(range(runs)))
    bat = simulate(reference_system(), faults, duration=duration, seeds=range(runs))
    for k, v in bat.metrics.items():
        assert np.array_equal(np.array([r.metrics[k][0] for r in ref]), v, equal_nan=True), k
    isolated = sum(bat.metrics[f"{p}.{c}.isolated"] for p in ("sensor", "controller", "actuator")
                   for c in (1, 2, 3))  # fmt: skip
    assert isolated.sum() >= 12  # the faults were there to be caught


def test_the_glr_flop_counts_are_the_kernels_loops() -> None:
    """Per row-step: the mean GLR's 2 p m + p^2 + 2 p - 1 per candidate (``_seg5``: 10 + 34 at
    p = 5; ``_seg1``: 4 at p = 1), W compares, 2 p^2 for nu_hat; the variance GLR's
    10 + 3 W + 9 pos + 4 L."""
    from benchmarks.limit import mean_glr_flops, variance_glr_flops

    assert mean_glr_flops(100, 5) == 100 * 44 + 100 + 50
    assert mean_glr_flops(100, 1) == 100 * 4 + 100 + 2
    assert mean_glr_flops(10, 2, m=2) == 10 * (8 + 4 + 4 - 1) + 10 + 8
    assert variance_glr_flops(100, 40.0, 17.0) == 10 + 300 + 360 + 68


def test_the_limit_is_the_measured_rate_over_the_counted_flops() -> None:
    """The pruning counts come from an exact replica of the variance kernel's candidate loop
    (its statistic equal to the kernel's), and the limit is the rate over the count."""
    from benchmarks import limit as lim

    fake = {"threads": 2.0, "flops_per_s": 4.0e10, "logs_per_s": 2.0e9, "divisions_per_s": 1e9}
    lim._CACHE.clear()
    try:
        out = lim.limit(quick=True, measure=lambda seconds: fake)
    finally:
        lim._CACHE.clear()
    pr = out["pruning"]
    assert pr["replica"]["max_rel_diff"] < 1e-12
    for key in ("pairs", "analytical"):
        assert pr[key]["candidates"] == 100.0  # steady state: the whole window
    # the monitor's pairs scan every candidate against their floor (the variance threshold),
    # and fault-free no row of this run can reach it: no exact loop, no logarithm
    c = pr["pairs"]
    assert c["reach"] == 100.0 and c["pos"] == c["logs"] == 0.0
    # the analytical check's statistic is reported: exact, pruned against its running maximum
    c = pr["analytical"]
    assert c["reach"] == 0.0 and 0 < c["logs"] <= c["pos"] < c["candidates"]
    parts = out["parts"]
    assert parts["plane-1 mean GLR"] == 3 * 4550
    assert parts["analytical mean GLR"] == 3 * 502
    assert out["flops"] == sum(parts.values())
    assert out["limit"] == 4.0e10 / out["flops"]
    strict = 1 / (out["flops"] / 4e10 + out["logs"] / 2e9 + out["divisions"] / 1e9)
    assert out["limit_with_logs"] == strict


def test_the_threading_layer_benchmark_runs_each_layer_it_names(tmp_path: Path) -> None:
    """``--only layers``: each layer in its own interpreter, idle and beside a busy process,
    the layer numba reports the one asked for, and the same statistics on both (no timing is
    judged here: speed is the benchmark's to report)."""
    from importlib import metadata

    sys.path.insert(0, str(ROOT))
    try:
        from benchmarks.threading_layer import available_layers
    finally:
        sys.path.pop(0)
    layers = available_layers()
    try:
        metadata.distribution("tbb")
        assert "tbb" in layers  # the wheel is a dependency on Linux x86-64: it must load
    except metadata.PackageNotFoundError:
        assert "tbb" not in layers
    rows = _suite(tmp_path, "layers")["layers"]
    assert isinstance(rows, list)
    want = [(x, load) for x in layers for load in (False, True)]
    assert [(r["asked"], r["loaded"]) for r in rows] == want
    assert all(r["layer"] == r["asked"] and r["same_statistics"] for r in rows)
    assert all(len(r["ns"]) == 1 and r["ns"][0] > 0 for r in rows)
