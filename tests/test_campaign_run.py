"""Running campaigns: the same bits with 1 and N workers and any batch size, resumable after
SIGKILL and Ctrl-C with no run lost or counted twice, replayable run by run, refusing to mix
campaigns; and the summary's statistics and the expectations, pinned at their boundaries."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from scipy import stats

import triplex
from triplex.apps.cli import main
from triplex.campaign.expect import judge
from triplex.campaign.plan import load_plan, run_inputs
from triplex.campaign.results import RUNS, done_runs, read_runs
from triplex.campaign.schema import Expect
from triplex.campaign.summary import clopper_pearson, garwood, summarize, worst_runs

CAMPAIGN = """\
# a small campaign for the tests
name: small
duration: 0.4
faults:
  - {plane: sensor, channel: 2, kind: bias, at: 0.2, size: 5.0e-5}
  - {plane: actuator, channel: 1, kind: hardover, at: 0.3, polarity: 1}
sweep:
  seeds: 6
  grid: {faults.0.size: [5.0e-5, 1.0e-4]}
  random: {faults.1.at: {uniform: [0.25, 0.35]}}
expect:
  isolated: [sensor.2, actuator.1]
  max_detection_delay: 0.05
"""

LONG = CAMPAIGN.replace("seeds: 6", "seeds: 24").replace("name: small", "name: long")


def _write(tmp_path: Path, text: str, name: str = "c.yaml") -> Path:
    f = tmp_path / name
    f.write_text(text)
    return f


def assert_same_runs(a: pa.Table, b: pa.Table) -> None:
    """Bit for bit: every column, floats compared as their 64-bit patterns (NaN included)."""
    assert a.column_names == b.column_names
    assert a.num_rows == b.num_rows
    for name in a.column_names:
        x = a.column(name).to_numpy(zero_copy_only=False)
        y = b.column(name).to_numpy(zero_copy_only=False)
        if x.dtype == np.float64:
            assert np.array_equal(x.view(np.int64), y.view(np.int64)), name
        else:
            assert a.column(name).equals(b.column(name)), name


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The small campaign run in this process (one worker), batches of 5."""
    tmp = tmp_path_factory.mktemp("ref")
    f = _write(tmp, CAMPAIGN)
    out = tmp / "out"
    assert main(["run", str(f), "--out", str(out), "--workers", "1", "--batch-size", "5"]) == 0
    return out


def test_a_campaign_writes_runs_summary_and_report(reference: Path) -> None:
    table = read_runs(reference)
    assert table.column("run_id").to_pylist() == list(range(12))
    for col in (
        "case",
        "run",
        "entropy",
        "spawn_key",
        "campaign_hash",
        "triplex_version",
        "faults.0.size",
        "faults.1.at",
        "sensor.2.detected_at",
        "sensor.2.isolated",
        "actuator.1.false_alarms",
        "isolation_db",
        "peak_force_n",
        "sensor.2.bias.detection_delay",
        "passed",
        "reason",
    ):
        assert col in table.column_names, col
    assert table.column("spawn_key").to_pylist()[7] == [1, 1]
    assert set(table.column("faults.0.size").to_pylist()) == {5e-5, 1e-4}
    # one part file per batch; the two cases differ only in a fault size, so their 12 runs
    # share batches of 5: 5, 5 (runs 5 of case 0 and 0-3 of case 1), 2
    assert sorted(p.name for p in (reference / RUNS).iterdir()) == [
        "part-000000000-000005.parquet",
        "part-000000005-000005.parquet",
        "part-000000010-000002.parquet",
    ]
    summary = json.loads((reference / "summary.json").read_text())
    assert summary["passed"] is True and summary["runs"] == 12
    case = summary["cases"][0]
    assert case["faults"][0]["fault"] == "sensor.2.bias"
    assert case["faults"][0]["detected"] == 6 and case["faults"][0]["happened"] == 6
    assert case["faults"][0]["detection_ci95"] == pytest.approx(list(clopper_pearson(6, 6)))
    assert case["false_alarms"]["probability_ci95"][1] == pytest.approx(1 - 0.025 ** (1 / 6))
    html = (reference / "report.html").read_text()
    figures = sorted(p.name for p in (reference / "figures").iterdir())
    assert "worst-case-0.png" in figures and "isolation-db.png" in figures
    assert "delay-sensor.2.bias.png" in figures
    for name in figures:
        assert f"figures/{name}" in html
    timing = json.loads((reference / "timing.json").read_text())
    assert timing["runs"] == 12 and timing["run_steps"] == 12 * 800


def test_a_run_is_what_the_public_api_gives_for_its_seed(reference: Path, tmp_path: Path) -> None:
    """Run 4 of case 1 is triplex.simulate with SeedSequence(entropy, spawn_key=(1, 4))."""
    plan = load_plan(_write(tmp_path, CAMPAIGN))
    at = read_runs(reference).column("faults.1.at").to_pylist()[plan.run_id(1, 4)]
    faults = [
        triplex.Fault("sensor", 2, "bias", at=0.2, size=1e-4),
        triplex.Fault("actuator", 1, "hardover", at=at, polarity=1),
    ]
    seed = np.random.SeedSequence(plan.entropy, spawn_key=(1, 4))
    res = triplex.simulate(triplex.reference_system(), faults, duration=0.4, seeds=[seed])
    row = read_runs(reference).slice(plan.run_id(1, 4), 1)
    for k, v in res.metrics.items():
        stored = row.column(k).to_numpy()[0]
        assert np.array_equal(np.float64(v[0]).view(np.int64), stored.view(np.int64)), k
    _, _, drawn = run_inputs(plan, [plan.run_id(1, 4)])
    assert drawn["faults.1.at"][0] == at


def test_results_are_the_same_with_two_workers_and_other_batches(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = _write(tmp_path, CAMPAIGN)
    out = tmp_path / "two"
    rc = main(["run", str(f), "--out", str(out), "--workers", "2", "--batch-size", "4"])
    assert rc == 0
    assert "on local, 2 processes" in capsys.readouterr().out
    assert_same_runs(read_runs(reference), read_runs(out))
    assert (out / "summary.json").read_bytes() == (reference / "summary.json").read_bytes()


def test_a_second_run_skips_what_is_done_and_another_campaign_is_refused(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = _write(tmp_path, CAMPAIGN)
    assert main(["run", str(f), "--out", str(reference), "--workers", "1", "--no-report"]) == 0
    assert "all 12 runs were already done" in capsys.readouterr().out
    other = _write(tmp_path, CAMPAIGN.replace("seeds: 6", "seeds: 7"), "other.yaml")
    parts = sorted((reference / RUNS).iterdir())
    assert main(["run", str(other), "--out", str(reference), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "holds the results of another campaign ('small'" in err and "use another --out" in err
    assert sorted((reference / RUNS).iterdir()) == parts
    # a comment or a reordered key is the same campaign
    same = _write(tmp_path, "# reworded\n" + CAMPAIGN, "same.yaml")
    assert main(["run", str(same), "--out", str(reference), "--quiet", "--no-report"]) == 0


def test_a_folder_in_use_by_another_run_is_refused(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import fcntl

    f = _write(tmp_path, CAMPAIGN)
    stale = reference / RUNS / ".part-000000000-000005.parquet.x.tmp"  # a killed run's leftover
    stale.write_bytes(b"half")
    with open(reference / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        assert main(["run", str(f), "--out", str(reference), "--quiet"]) == 2
        assert "another triplex run is writing into this folder" in capsys.readouterr().err
        assert stale.exists()
    assert main(["run", str(f), "--out", str(reference), "--quiet", "--no-report"]) == 0
    assert not stale.exists()


def test_replay_reruns_one_run_alone_bit_for_bit(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", str(reference), "7", "--traces", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "run 7: case 1" in out and "spawn_key=(1, 1)" in out
    assert "identical to the stored run, bit for bit" in out
    traces = np.load(tmp_path / "run-7.npz")
    assert traces["f_t"].shape == (1, 800) and (tmp_path / "run-7.png").stat().st_size > 0
    assert main(["replay", str(reference), "12"]) == 2
    assert "run id: expected 0..11 (2 cases x 6 seeds), got 12" in capsys.readouterr().err
    assert main(["replay", str(tmp_path), "1"]) == 2
    assert "not a campaign results folder" in capsys.readouterr().err


def test_a_replay_that_differs_says_so(reference: Path, tmp_path: Path) -> None:
    import shutil

    import pyarrow.parquet as pq

    copy = tmp_path / "copy"
    shutil.copytree(reference, copy)
    part = copy / RUNS / "part-000000000-000005.parquet"
    t = pq.read_table(part)
    i = t.column_names.index("isolation_db")
    changed = t.column(i).to_numpy().copy()
    changed[2] = np.nextafter(changed[2], np.inf)  # one ulp
    pq.write_table(t.set_column(i, "isolation_db", pa.array(changed)), part)
    assert main(["replay", str(copy), "2"]) == 1
    assert main(["replay", str(copy), "3"]) == 0


def _cli(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "triplex.apps.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _wait_for_parts(out: Path, n: int, proc: subprocess.Popen[str], timeout: float) -> int:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        k = len(list((out / RUNS).glob("part-*.parquet"))) if (out / RUNS).is_dir() else 0
        if k >= n:
            return k
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError(f"no {n} parts in {timeout} s")


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory: pytest.TempPathFactory) -> pa.Table:
    tmp = tmp_path_factory.mktemp("long")
    f = _write(tmp, LONG)
    rc = main(["run", str(f), "--out", str(tmp / "o"), "--workers", "1", "--no-report"])
    assert rc == 0
    return read_runs(tmp / "o")


@pytest.mark.parametrize(
    "how",
    ["SIGKILL", pytest.param("SIGINT", marks=pytest.mark.slow)],  # SIGINT: about 20 s
)
def test_a_killed_campaign_resumes_with_no_run_lost_or_counted_twice(
    tmp_path: Path, long_reference: pa.Table, how: str
) -> None:
    f = _write(tmp_path, LONG)
    out = tmp_path / "o"
    proc = _cli("run", str(f), "--out", str(out), "--workers", "1", "--batch-size", "2", "--quiet")
    have = _wait_for_parts(out, 3, proc, timeout=120)
    os.killpg(proc.pid, getattr(signal, how))
    _, err = proc.communicate(timeout=60)
    parts = sorted((out / RUNS).glob("part-*.parquet"))
    done = len(done_runs(out))
    assert have <= len(parts) < 24
    assert done == 2 * len(parts)
    if how == "SIGINT":  # Ctrl-C: a clean stop that says what is kept
        assert proc.returncode == 130
        assert f"interrupted: {done} of 48 runs are done and kept" in err
        assert "Traceback" not in err
    else:
        assert proc.returncode == -signal.SIGKILL
    assert not (out / "summary.json").exists()
    # resume: every run exactly once, the same bits as the campaign run in one go
    assert main(["run", str(f), "--out", str(out), "--workers", "2", "--no-report"]) == 0
    timing = json.loads((out / "timing.json").read_text())
    assert timing["skipped_runs"] == done and timing["runs"] == 48 - done
    table = read_runs(out)
    assert table.column("run_id").to_pylist() == list(range(48))
    assert_same_runs(long_reference, table)


def test_clopper_pearson_is_the_exact_binomial_interval() -> None:
    for k, n in [(0, 1), (0, 1000), (3, 1000), (50, 100), (99, 100), (100, 100)]:
        ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
        assert clopper_pearson(k, n) == pytest.approx((ci.low, ci.high), rel=1e-9, abs=1e-15)
    assert clopper_pearson(0, 1000)[1] == pytest.approx(1 - 0.025 ** (1 / 1000), rel=1e-12)
    lo, hi = garwood(0, 2.0)
    assert lo == 0.0 and hi == pytest.approx(-np.log(0.025) / 2.0, rel=1e-12)
    lo, hi = garwood(5, 1.0)
    assert (lo, hi) == pytest.approx((1.6235, 11.6683), abs=1e-4)  # the published table


def _metrics(**kw: list[float]) -> dict[str, np.ndarray]:
    base = {
        f"{p}.{c}.false_alarms": [0.0, 0.0, 0.0]
        for p in triplex.system.recorders.PLANES
        for c in (1, 2, 3)
    }
    base.update(kw)
    return {k: np.asarray(v, dtype=np.float64) for k, v in base.items()}


def test_expectations_at_just_below_and_just_above_their_limits() -> None:
    lim = 0.05
    m = _metrics(**{"sensor.1.bias.detection_delay": [lim, np.nextafter(lim, 1), np.nan]})
    ok, why = judge(Expect(max_detection_delay=lim), m, [("sensor.1.bias", 0.5)], duration=1.0)
    assert ok.tolist() == [True, False, False]
    assert "detected after" in why[1] and why[2] == "sensor.1.bias not detected"
    # a fault whose onset is at or after the end does not happen: nothing to detect
    ok, _ = judge(Expect(max_detection_delay=lim), m, [("sensor.1.bias", 1.0)], duration=1.0)
    assert ok.tolist() == [True, True, True]
    m = _metrics(isolation_db=[40.0, np.nextafter(40.0, 0), np.nan])
    ok, _ = judge(Expect(min_isolation_db=40.0), m, [], duration=1.0)
    assert ok.tolist() == [True, False, False]
    m = _metrics(**{"sensor.2.false_alarms": [2.0, 3.0, 0.0]})
    ok, _ = judge(Expect(max_false_alarms=2), m, [], duration=1.0)
    assert ok.tolist() == [True, False, True]
    m = _metrics(**{"system.failsafe_at": [np.nan, 0.7, 0.0]})
    ok, why = judge(Expect(no_failsafe=True), m, [], duration=1.0)
    assert ok.tolist() == [True, False, False] and "fail-passive at 0.7 s" in why[1]
    m = _metrics(isolation_db_recovered=[40.0, np.nextafter(40.0, 0), np.nan])
    ok, why = judge(Expect(min_recovered_db=40.0), m, [], duration=1.0)
    assert ok.tolist() == [True, False, True] and "isolation_db_recovered 40.0 < 40.0" in why[1]
    m = _metrics(**{"actuator.3.isolated": [1.0, 0.0, 1.0]})
    ok, _ = judge(Expect(isolated=["actuator.3"]), m, [], duration=1.0)
    assert ok.tolist() == [True, False, True]
    ok, _ = judge(Expect(not_isolated=["actuator.3"]), m, [], duration=1.0)
    assert ok.tolist() == [False, True, False]


def test_the_worst_run_is_a_failed_one_then_the_lowest_isolation(reference: Path) -> None:
    plan = load_plan(reference / "campaign.yaml")
    table = read_runs(reference)
    db = table.column("isolation_db").to_numpy()
    worst = worst_runs(plan, table)
    assert worst[0] == (0, int(np.argmin(db[:6])))
    passed = table.column("passed").to_numpy(zero_copy_only=False).copy()
    passed[9] = False
    t2 = table.set_column(table.column_names.index("passed"), "passed", pa.array(passed))
    assert worst_runs(plan, t2)[1] == (1, 3)
    s = summarize(plan, t2)
    assert s["passed"] is False and s["cases"][1]["passed_runs"] == 5


def test_a_ctrl_c_inside_pyarrow_is_an_interruption_too(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """pyarrow turns a SIGINT that lands in its I/O into ArrowCancelled, not KeyboardInterrupt:
    the campaign still stops cleanly (this was the one SIGINT in six that exited 1)."""
    import triplex.campaign.runner as runner
    from triplex.campaign.runner import CampaignInterrupted, run_campaign

    plan = load_plan(_write(tmp_path, CAMPAIGN))
    calls = []

    def write_part(out: Path, table: pa.Table) -> Path:
        if calls:
            raise pa.lib.ArrowCancelled("Operation cancelled. Detail: received signal 2")
        calls.append(1)
        return real(out, table)

    real = runner.write_part
    monkeypatch.setattr(runner, "write_part", write_part)
    with pytest.raises(CampaignInterrupted, match="interrupted: 5 of 12 runs are done and kept"):
        run_campaign(plan, tmp_path / "o", workers=1, batch_size=5)


def test_the_worst_runs_are_rerun_one_batch_per_group_with_the_bits_of_each_alone(
    tmp_path: Path,
) -> None:
    """The report's worst runs of the cases of one group (a size sweep) go in one traced batch,
    and each run split off it has the columns and traces it has when rerun alone."""
    from triplex.campaign.runner import Batch, _worst_batches, run_batch, split_result

    plan = load_plan(_write(tmp_path, CAMPAIGN))
    assert plan.groups == ((0, 1),)
    wanted = [(0, 4), (1, 2)]
    batches = _worst_batches(plan, wanted)
    assert [b.run_ids for b in batches] == [(4, 8)] and batches[0].traces
    together = split_result(run_batch(plan, batches[0]))
    assert [r.batch.run_ids for r in together] == [(4,), (8,)]
    for one in together:
        alone = run_batch(plan, Batch(one.batch.run_ids, traces=True))
        assert one.columns.keys() == alone.columns.keys()
        for k, v in alone.columns.items():
            a, b = np.asarray(v), np.asarray(one.columns[k])
            assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), k
        assert one.traces.keys() == alone.traces.keys()
        for k, v in alone.traces.items():
            assert np.array_equal(v, one.traces[k], equal_nan=True), k
