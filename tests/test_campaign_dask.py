"""A campaign on a real Dask cluster: a ``dask scheduler`` and two ``dask worker`` processes on
127.0.0.1 give the local results bit for bit."""

from __future__ import annotations

import json
import os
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
    assert rc == 2
    err = capsys.readouterr().err
    assert "--scheduler tcp://127.0.0.1:9: cannot reach the Dask scheduler" in err
    rc = main(["run", str(f), "--out", str(tmp_path / "o2"), "--scheduler", "bogus"])
    assert rc == 2
    assert "--scheduler bogus: expected a Dask scheduler address" in capsys.readouterr().err
    assert not (tmp_path / "o2").exists()
