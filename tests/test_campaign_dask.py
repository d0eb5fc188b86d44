"""A campaign on a real Dask cluster: a ``dask scheduler`` and two ``dask worker`` processes on
127.0.0.1 give the local results bit for bit; a worker that cannot import triplex is a one-line
error (exit 3, nothing written); a worker lost mid-campaign is reported by name with the batches
it held, which are retried."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from test_campaign_run import CAMPAIGN, assert_same_runs

from triplex.apps.cli import main
from triplex.campaign.results import read_runs


def _dask() -> list[str]:
    exe = shutil.which("dask", path=os.path.dirname(sys.executable)) or shutil.which("dask")
    assert exe is not None, "the dask command is not installed (distributed is a dependency)"
    return [exe]


def _start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    with open(log, "wb") as f:
        return subprocess.Popen(
            args, stdout=f, stderr=subprocess.STDOUT, start_new_session=True, cwd=log.parent
        )


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    tmp = tmp_path_factory.mktemp("dask")
    sched_file = tmp / "scheduler.json"
    procs = [
        _start(
            [
                *_dask(),
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(sched_file),
            ],
            tmp / "scheduler.log",
        )
    ]
    try:
        end = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < end:
            assert procs[0].poll() is None, (tmp / "scheduler.log").read_text()
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        for i in range(2):
            procs.append(
                _start(
                    [
                        *_dask(),
                        "worker",
                        address,
                        "--nthreads",
                        "1",
                        "--nworkers",
                        "1",
                        "--host",
                        "127.0.0.1",
                        "--no-dashboard",
                        "--memory-limit",
                        "2GiB",
                    ],
                    tmp / f"worker{i}.log",
                )
            )
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=90)
        yield address
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def test_a_campaign_on_a_dask_cluster_gives_the_local_results_bit_for_bit(
    cluster: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "c.yaml"
    f.write_text(CAMPAIGN)
    local, remote = tmp_path / "local", tmp_path / "dask"
    assert main(["run", str(f), "--out", str(local), "--workers", "1", "--no-report"]) == 0
    capsys.readouterr()
    rc = main(["run", str(f), "--out", str(remote), "--scheduler", cluster, "--batch-size", "3"])
    assert rc == 0
    out = capsys.readouterr().out
    assert f"on dask {cluster}, 2 workers, 2 threads" in out
    assert_same_runs(read_runs(local), read_runs(remote))
    assert (local / "summary.json").read_bytes() == (remote / "summary.json").read_bytes()
    # the report's worst runs were rerun on the cluster too
    assert (remote / "figures" / "worst-case-1.png").exists()


def test_an_unreachable_scheduler_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "c.yaml"
    f.write_text(CAMPAIGN)
    rc = main(["run", str(f), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"])
    assert rc == 3  # a cluster error
    err = capsys.readouterr().err
    assert "--scheduler tcp://127.0.0.1:9: connection refused: no Dask scheduler listens" in err
    assert not (tmp_path / "o").exists()
    rc = main(["run", str(f), "--out", str(tmp_path / "o2"), "--scheduler", "bogus"])
    assert rc == 2  # bad input
    assert "--scheduler bogus: expected a Dask scheduler address" in capsys.readouterr().err
    assert not (tmp_path / "o2").exists()


def _extra_worker(address: str, log: Path, name: str, *, triplex: bool) -> subprocess.Popen[bytes]:
    """One more worker process (no nanny: killed, it stays dead), with or without triplex
    (``sys.modules['triplex'] = None``: every import of it fails with ModuleNotFoundError, as
    on a machine where it is not installed)."""
    code = (
        "import sys\n"
        + ("" if triplex else "sys.modules['triplex'] = None\n")
        + "from distributed.cli.dask_worker import main\n"
        + f"sys.argv = ['dask-worker', {address!r}, '--nthreads', '1', '--no-nanny', "
        + f"'--host', '127.0.0.1', '--no-dashboard', '--name', {name!r}]\n"
        + "main()\n"
    )
    return _start([sys.executable, "-c", code], log)


def _address_of(client: object, name: str) -> str:
    workers = client.scheduler_info(n_workers=-1)["workers"]  # type: ignore[attr-defined]
    return next(a for a, w in workers.items() if w.get("name") == name)


def _stop(proc: subprocess.Popen[bytes], client: object, n: int) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=20)
    end = time.monotonic() + 30
    while len(client.scheduler_info(n_workers=-1)["workers"]) > n:  # type: ignore[attr-defined]
        assert time.monotonic() < end
        time.sleep(0.1)


def test_a_worker_without_triplex_is_a_one_line_error_and_nothing_is_written(
    cluster: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from distributed import Client

    from triplex._version import __version__

    f = tmp_path / "c.yaml"
    f.write_text(CAMPAIGN)
    out = tmp_path / "o"
    with Client(cluster, timeout="30s") as client:
        proc = _extra_worker(cluster, tmp_path / "bare.log", "bare", triplex=False)
        try:
            client.wait_for_workers(3, timeout=60)
            bare = _address_of(client, "bare")
            assert main(["run", str(f), "--out", str(out), "--scheduler", cluster]) == 3
        finally:
            _stop(proc, client, 2)
    err = capsys.readouterr().err
    pattern = (  # (Python words the import error's text its own way)
        rf"triplex: error: Dask worker {re.escape(bare)} cannot import triplex "
        r"\(ModuleNotFoundError: [^\n]*triplex[^\n]*\): install triplex "
        rf"{re.escape(__version__)} \(the same version as here\) on every worker\n"
    )
    assert re.fullmatch(pattern, err), err
    assert not out.exists()


def test_a_lost_worker_is_reported_by_name_and_its_batches_retried(
    cluster: str, tmp_path: Path
) -> None:
    from distributed import Client

    f = tmp_path / "c.yaml"
    f.write_text(
        "name: lost\nduration: 0.1\nsweep: {seeds: 24}\n"
        "faults: [{plane: sensor, channel: 2, kind: bias, at: 0.05, size: 1.0e-4}]\n"
    )
    out = tmp_path / "o"
    with Client(cluster, timeout="30s") as client:
        doomed = _extra_worker(cluster, tmp_path / "doomed.log", "doomed", triplex=True)
        try:
            client.wait_for_workers(3, timeout=60)
            address = _address_of(client, "doomed")
            args = ["run", str(f), "--out", str(out), "--scheduler", cluster, "--batch-size", "2"]
            proc = subprocess.Popen(
                [sys.executable, "-m", "triplex.apps.cli", *args, "--no-report", "--quiet"],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
            end = time.monotonic() + 120
            while not client.processing(workers=[address]).get(address):
                assert proc.poll() is None and time.monotonic() < end, proc.communicate()
                time.sleep(0.02)
            os.killpg(doomed.pid, signal.SIGKILL)  # mid-batch: its first batch loads kernels
            _, err = proc.communicate(timeout=300)
        finally:
            _stop(doomed, client, 2)
    assert proc.returncode == 0, err
    lines = err.splitlines()
    assert lines and all(x.startswith("triplex: warning: ") for x in lines), err
    pattern = (
        rf"^triplex: warning: Dask worker {re.escape(address)} left the cluster \(lost\) with "
        r"runs \d+-\d+(, runs \d+-\d+)* in progress: retried on the others$"
    )
    assert re.search(pattern, err, re.M), err
    assert json.loads((out / "timing.json").read_text())["lost_workers"] == [address]
    assert read_runs(out).column("run_id").to_pylist() == list(range(24))
