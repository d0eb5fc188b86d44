"""The command line's edges: each gives its one-line message and its documented exit status
(0 all met, 1 an expectation failed, 2 bad input, 3 a runtime, engine or cluster error, 130
interrupted), never a traceback, and writes nothing where nothing may be written; ``--dry-run``,
``--version``, the bounds on ``--workers`` and ``--batch-size``, ``timing.json`` on every exit,
the progress hook (the same bits with it), the compile line, statuses by name in ``replay``.

Tiny campaigns (0.05 s, 3 runs) keep this file at about 30 s (see the final report)."""

from __future__ import annotations

import itertools
import json
import os
import re
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import triplex
import triplex.apps.campaigns as campaigns
import triplex.campaign.dask_executor as dask_executor
import triplex.campaign.executors as executors
import triplex.campaign.runner as runner
from triplex._version import __version__
from triplex.apps.cli import EXIT_CODES, main
from triplex.campaign.estimate import estimate, format_estimate
from triplex.campaign.plan import load_plan
from triplex.campaign.results import read_runs
from triplex.campaign.runner import Batch, run_batch
from triplex.system.simulation import PROGRESS_EVERY

TINY = """\
name: tiny
duration: 0.05
faults:
  - {plane: sensor, channel: 2, kind: bias, at: 0.02, size: 1.0e-4}
sweep:
  seeds: 3
"""


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    f = tmp_path / "tiny.yaml"
    f.write_text(TINY)
    return f


def _one_line_error(err: str, code_text: str) -> None:
    """Exactly one line, ``triplex: error: ...`` holding ``code_text``, and no traceback."""
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("triplex: error: ") and code_text in lines[0], err
    assert "Traceback" not in err


# --- --version, help, bounds ------------------------------------------------------------------


def test_version_prints_the_package_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out == f"triplex {__version__}\n"


@pytest.mark.parametrize(
    "command", [None, "run", "validate", "schema", "replay", "demo", "claims", "paper"]
)
def test_every_help_lists_the_exit_codes_and_examples(
    command: str | None, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as e:
        main([command, "--help"] if command else ["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert [c for c, _ in EXIT_CODES] == [0, 1, 2, 3, 130]
    for code, what in EXIT_CODES:
        assert re.search(rf"^  {code} +{re.escape(what)}$", out, re.M), (code, out)
    examples = out.split("examples:\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert 2 <= len(examples) <= 3 and all(x.startswith("  triplex ") for x in examples)
    if command not in (None, "run", "replay"):
        assert all(x.startswith(f"  triplex {command}") for x in examples), examples


def _arg_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    return capsys.readouterr().err


def test_workers_and_batch_size_are_bounded_at_exactly_their_limits(
    tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    top = 4 * (os.cpu_count() or 1)
    assert runner.max_workers() == top
    out = tmp_path / "o"
    for n in (0, top + 1, 100000):
        err = _arg_error(["run", str(tiny), "--out", str(out), "--workers", str(n)], capsys)
        assert "--workers: expected a whole number" in err and f"got '{n}'" in err
    for n in (0, runner.MAX_BATCH + 1):
        err = _arg_error(["run", str(tiny), "--out", str(out), "--batch-size", str(n)], capsys)
        assert "--batch-size: expected a whole number" in err
    assert "1..65,536" in _arg_error(["run", str(tiny), "--batch-size", "65537"], capsys)
    # the limits themselves are accepted (a dry run: nothing is started or written)
    argv = ["run", str(tiny), "--out", str(out), "--dry-run"]
    assert main([*argv, "--workers", str(top), "--batch-size", str(runner.MAX_BATCH)]) == 0
    assert main([*argv, "--workers", "1", "--batch-size", "1"]) == 0
    assert not out.exists()
    # the API refuses the same as the command line
    plan = load_plan(tiny)
    with pytest.raises(triplex.errors.ScenarioError, match=rf"--workers: expected 1\.\.{top}"):
        runner.run_campaign(plan, out, workers=top + 1)
    with pytest.raises(triplex.errors.ScenarioError, match=r"--batch-size: expected 1\.\.65,536"):
        runner.run_campaign(plan, out, batch_size=runner.MAX_BATCH + 1)
    assert not out.exists()


# --- --dry-run and validate -------------------------------------------------------------------


def test_dry_run_prints_the_estimate_and_writes_nothing(
    tiny: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    before = sorted(tmp_path.iterdir())
    assert main(["run", str(tiny), "--dry-run", "--workers", "2", "--batch-size", "2"]) == 0
    out = capsys.readouterr().out
    e = estimate(load_plan(tiny), workers=2, batch_size=2)
    assert (e.cases, e.runs, e.run_steps, e.batches) == (1, 3, 300, 2)
    assert "campaign tiny: 1 case(s) x 3 seeds = 3 runs, 300 run-steps\n" in out
    assert format_estimate(e) in out
    assert "dry run: nothing was run or written" in out
    assert sorted(tmp_path.iterdir()) == before  # no triplex-out/, nothing


def test_validate_prints_the_estimate_line(tiny: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(tiny)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"{tiny}: ok: campaign tiny, 1 case(s) x 3 seeds = 3 runs of 0.05 s"
    assert out[1].startswith("  estimate: 300 run-steps, about ") and "peak per worker" in out[1]


# --- schedulers that cannot be used: exit 3, one line, nothing written -------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def silent_server() -> Iterator[str]:
    """A TCP server that accepts connections and never says anything."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held: list[socket.socket] = []

    def accept() -> None:
        while True:
            try:
                held.append(srv.accept()[0])
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    srv.close()
    for c in held:
        c.close()


def test_a_closed_port_is_refused_at_once_and_nothing_is_written(
    tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    address = f"tcp://127.0.0.1:{_free_port()}"
    out = tmp_path / "o"
    assert main(["run", str(tiny), "--out", str(out), "--scheduler", address]) == 3
    _one_line_error(capsys.readouterr().err, f"--scheduler {address}: connection refused")
    assert not out.exists()


def test_a_server_that_is_not_a_dask_scheduler_times_out_with_a_clear_message(
    tiny: Path,
    tmp_path: Path,
    silent_server: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import time

    monkeypatch.setattr(dask_executor, "CONNECT_TIMEOUT", 1.0)
    out = tmp_path / "o"
    t0 = time.monotonic()
    assert main(["run", str(tiny), "--out", str(out), "--scheduler", silent_server]) == 3
    took = time.monotonic() - t0
    _one_line_error(
        capsys.readouterr().err,
        f"--scheduler {silent_server}: something accepts connections there but no Dask "
        "scheduler answered within 1 s",
    )
    assert took < 10  # the handshake's 1 s (and the connect's), not a hang
    assert not out.exists()


def test_a_scheduler_with_no_workers_is_a_clear_error_and_nothing_is_written(
    tiny: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from distributed import LocalCluster

    monkeypatch.setattr(dask_executor, "WORKER_WAIT", 0.5)
    out = tmp_path / "o"
    with LocalCluster(
        n_workers=0, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        assert main(["run", str(tiny), "--out", str(out), "--scheduler", address]) == 3
    _one_line_error(
        capsys.readouterr().err,
        f"--scheduler {address}: the scheduler has no workers (waited 0.5 s); start some with "
        f"`dask worker {address} --nthreads 1`",
    )
    assert not out.exists()


def test_a_malformed_scheduler_address_is_bad_input(
    tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", str(tiny), "--out", str(tmp_path / "o"), "--scheduler", "bogus"]) == 2
    _one_line_error(capsys.readouterr().err, "--scheduler bogus: expected a Dask scheduler")
    assert not (tmp_path / "o").exists()


# --- unexpected errors and interruptions: a log, one line, timing.json on every exit ----------


def test_an_unexpected_error_in_a_run_leaves_its_traceback_in_error_log(
    tiny: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def boom(plan: Any, table: Any) -> Any:
        raise RuntimeError("boom in summarize")

    monkeypatch.setattr(campaigns, "summarize", boom)
    out = tmp_path / "o"
    assert main(["run", str(tiny), "--out", str(out), "--quiet", "--no-report"]) == 3
    log = out / "error.log"
    _one_line_error(
        capsys.readouterr().err,
        f"RuntimeError: boom in summarize (traceback in {log})",
    )
    text = log.read_text()
    assert "Traceback (most recent call last)" in text and "in boom" in text
    timing = json.loads((out / "timing.json").read_text())
    assert timing["exit"] == "error" and timing["runs"] == 3


def test_an_unexpected_error_before_any_folder_is_logged_in_the_temp_folder(
    tiny: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import tempfile

    def broken(path: Any) -> Any:
        raise ZeroDivisionError("division by zero in the loader")

    logs = tmp_path / "tmp"
    logs.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(logs))
    monkeypatch.setattr(campaigns, "load_plan", broken)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["run", str(tiny)]) == 3
    (log,) = logs.iterdir()
    assert re.fullmatch(r"triplex-error-\d{8}-\d{6}-\d+\.log", log.name)
    _one_line_error(
        capsys.readouterr().err,
        f"ZeroDivisionError: division by zero in the loader (traceback in {log})",
    )
    assert "in broken" in log.read_text() and "command: triplex run" in log.read_text()
    assert list(work.iterdir()) == []  # nothing in the user's folder


def test_ctrl_c_in_the_report_step_leaves_timing_json(
    tiny: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def interrupted(*args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt

    out = tmp_path / "o"
    monkeypatch.setattr(campaigns, "_write_report", interrupted)  # the figures
    assert main(["run", str(tiny), "--out", str(out), "--quiet"]) == 130
    err = capsys.readouterr().err
    assert err == (
        "triplex: interrupted: all 3 runs are done and kept; run the same command again to "
        "write the summary and the report\n"
    )
    timing = json.loads((out / "timing.json").read_text())
    assert timing["exit"] == "interrupted" and timing["runs"] == 3 and timing["earlier"] == []
    assert timing["traces_seconds"] > 0  # the worst run was rerun before the figures

    # ... and in the worst-run reruns (inside the runner)
    monkeypatch.setattr(runner, "_rerun_worst", interrupted)
    assert main(["run", str(tiny), "--out", str(out), "--quiet"]) == 130
    assert "all 3 runs are done and kept" in capsys.readouterr().err
    timing = json.loads((out / "timing.json").read_text())
    assert timing["exit"] == "interrupted" and timing["runs"] == 0
    assert timing["skipped_runs"] == 3 and [t["exit"] for t in timing["earlier"]] == ["interrupted"]


# --- progress ---------------------------------------------------------------------------------


def test_the_frame_progress_hook_reports_every_n_frames_and_changes_no_bit() -> None:
    system = triplex.reference_system()
    faults = [triplex.Fault("sensor", 1, "bias", at=0.02, size=1e-4)]
    calls: list[int] = []
    a = triplex.simulate(system, faults, duration=0.0605, seeds=[1, 2], progress=calls.append)
    b = triplex.simulate(system, faults, duration=0.0605, seeds=[1, 2])
    n = round(0.0605 / system.loop.controller.dt)
    assert n % PROGRESS_EVERY != 0  # so the last call is the extra one
    assert calls == [*range(PROGRESS_EVERY, n, PROGRESS_EVERY), n]
    for k in a.metrics:
        assert np.array_equal(a.metrics[k].view(np.int64), b.metrics[k].view(np.int64)), k


def test_a_batch_reports_its_runs_worth_as_it_goes(tiny: Path) -> None:
    plan = load_plan(tiny)
    seen: list[float] = []
    run_batch(plan, Batch((0, 1, 2)), seen.append)
    steps = plan.steps(0)
    frames = [*range(PROGRESS_EVERY, steps, PROGRESS_EVERY), steps]
    assert seen == [3 * k / steps for k in frames] and seen[-1] == 3.0


class _Counter:
    """A stand-in for the pool's shared ``multiprocessing.Value`` that records every value."""

    def __init__(self) -> None:
        self.values = [0.0]

    def get_lock(self) -> Any:
        return threading.Lock()

    @property
    def value(self) -> float:
        return self.values[-1]

    @value.setter
    def value(self, v: float) -> None:
        self.values.append(v)


def test_a_pool_worker_adds_exactly_its_batch_to_the_shared_counter(
    tiny: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    counter = _Counter()
    monkeypatch.setattr(executors, "_WORKER_PLAN", load_plan(tiny))
    monkeypatch.setattr(executors, "_WORKER_COUNTER", counter)
    executors._pool_task(Batch((0, 1, 2)))
    v = counter.values
    assert v[-1] == 3.0 and all(x < y for x, y in itertools.pairwise(v[:-1]))
    assert 0.0 < v[1] < 3.0  # within the batch, not only at its end


def test_progress_bars_the_compile_line_and_the_report_time(
    tiny: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import triplex.system.warmup as warmup

    monkeypatch.setattr(warmup, "kernels_cached", lambda: False)
    monkeypatch.setattr(warmup, "warm_up", lambda: 12.5)
    import triplex.apps.report as report

    def figures(*args: Any, progress: Any = None) -> None:  # two figures, no drawing
        progress(1, 2)
        progress(2, 2)

    monkeypatch.setattr(report, "write_report", figures)
    out = tmp_path / "o"
    assert main(["run", str(tiny), "--out", str(out), "--workers", "1"]) == 0
    cap = capsys.readouterr()
    err = cap.err.replace("\r", "\n")
    assert (
        "compiling kernels (one-time, about 45 s; cached afterwards)\ncompiled kernels in " in err
    )
    assert "compiled kernels in 12.5 s" in err
    assert re.search(r"^tiny: 100%.*3/3", err, re.M)
    assert re.search(r"^report: worst runs with traces: 100%.*1/1", err, re.M)
    assert re.search(r"^report: figures: 100%.*2/2", err, re.M)  # its total from the callback
    timing = json.loads((out / "timing.json").read_text())
    assert timing["compile_seconds"] == 12.5 and timing["exit"] == "passed"
    line = next(x for x in cap.out.splitlines() if x.startswith("ran 3 runs"))
    assert line.endswith(f"; report in {timing['report_seconds']:.1f} s")


def test_kernels_cached_is_false_for_an_empty_cache(tmp_path: Path) -> None:
    code = "from triplex.system.warmup import kernels_cached; print(kernels_cached())"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "empty")}
    res = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert res.stdout == "False\n"
    # and this process, whose kernels are loaded, has them
    from triplex.system.warmup import kernels_cached, warm_up

    warm_up()
    assert kernels_cached() is True


# --- replay: statuses by name -----------------------------------------------------------------


def test_replay_prints_statuses_by_name(
    tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "o"
    assert main(["run", str(tiny), "--out", str(out), "--quiet", "--no-report"]) == 0
    capsys.readouterr()
    assert main(["replay", str(out), "1"]) == 0
    text = capsys.readouterr().out
    row = read_runs(out).slice(1, 1)
    names = 0
    for col in row.column_names:
        enum = campaigns.status_enum(col)
        if enum is None:
            continue
        code = int(row.column(col).to_numpy()[0])
        assert f"  {col} = {enum(code).name} ({code})\n" in text, col
        names += 1
    assert names == 3 + 1 + 3  # sensor/controller/actuator.status, worst_status, 3 channels
    assert "  isolation_db = " in text and "identical to the stored run, bit for bit" in text


def test_show_value_names_statuses_and_leaves_other_numbers_exact() -> None:
    from triplex.actuators.servovalve import ServoStatus
    from triplex.processors.voting import VoterStatus
    from triplex.sensors.monitor import SensorStatus

    show = campaigns.show_value
    assert show("sensor.status", 2.0) == f"{SensorStatus(2).name} (2)" == "ONE_ISOLATED (2)"
    assert show("controller.status", 5.0) == f"{VoterStatus(5).name} (5)"
    assert show("actuator.status", 3.0) == f"{ServoStatus(3).name} (3)"
    assert show("channel.2.sensor_status", -1.0) == "DOWN (-1)"
    assert show("sensor.status", -1.0) == "-1.0 (not a SensorStatus)"
    assert show("sensor.status", 2.5) == "2.5" and show("sensor.status", float("nan")) == "nan"
    x = np.nextafter(2.0, 3.0)
    assert show("isolation_db", x) == repr(x) and show("isolation_db", 2.0) == "2.0"


def test_a_batch_failing_on_the_cluster_is_one_line_naming_its_runs() -> None:
    """What a task's failure becomes (a worker that joined without triplex after the check,
    a batch whose every worker died, anything else); the cluster tests run the real ones."""
    from distributed.scheduler import KilledWorker

    e = dask_executor._cluster_error(
        ModuleNotFoundError("No module named 'triplex'"), Batch((3, 4, 5))
    )
    assert isinstance(e, runner.CampaignError) and isinstance(e, RuntimeError)
    assert str(e) == (
        "a Dask worker cannot import triplex (ModuleNotFoundError: No module named 'triplex'): "
        f"install triplex {__version__} (the same version as here) on every worker"
    )
    from types import SimpleNamespace

    killed = KilledWorker("_dask_task-1", SimpleNamespace(address="tcp://10.0.0.7:4000"), 3)
    assert str(dask_executor._cluster_error(killed, Batch((8, 9)))) == (
        "runs 8-9 failed on the cluster: every worker that ran it died (4 in a row, the last "
        "tcp://10.0.0.7:4000): out of memory? try a smaller --batch-size"
    )
    assert str(dask_executor._cluster_error(ValueError("bad"), Batch((7,)))) == (
        "run 7 failed on the cluster: ValueError: bad"
    )
    assert str(dask_executor._cluster_error(Exception("remote text"), None)) == (
        "the cluster failed: remote text"
    )
