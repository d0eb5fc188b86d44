"""A campaign's results folder: its manifest, its Parquet dataset of runs, read and written.

Layout of ``DIR``:

- ``campaign.json``: the manifest (name, campaign hash, entropy, cases, seeds, triplex version);
  ``campaign.yaml`` (and ``system.yaml`` for a system file) the texts that were run, so that
  ``triplex replay DIR RUN_ID`` reruns a run from what is in ``DIR`` alone;
- ``runs.parquet/``: a dataset of one part file per finished batch, ``part-FIRST-N`` (the batch's
  first ``run_id`` and its number of runs; a batch may hold runs of several cases of one group),
  each written under a hidden temporary name and then renamed (:func:`write_part`): a part is
  whole or absent, so a campaign killed at any instant resumes from the parts that exist
  (:func:`done_runs` reads their ``run_id`` columns), and no run is lost or counted twice;
- ``summary.json``, ``report.html`` and ``figures/`` once every run is done.

A folder that holds another campaign's results (a different hash) is refused
(:class:`~triplex.errors.ScenarioError`): results of two campaigns never mix.
"""

from __future__ import annotations

import io
import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from triplex._io import atomic_write
from triplex._version import __version__
from triplex.errors import ScenarioError

from .plan import Plan

__all__ = [
    "RUNS",
    "ResultsLock",
    "batch_table",
    "check_results",
    "done_runs",
    "open_results",
    "read_manifest",
    "read_runs",
    "write_part",
]

RUNS = "runs.parquet"
_PART = re.compile(r"^part-(\d{9})-(\d{6})\.parquet$")


def _version() -> str:
    return __version__


def _manifest(plan: Plan) -> dict[str, Any]:
    return {
        "name": plan.name,
        "campaign_hash": plan.campaign_hash,
        "entropy": str(plan.entropy),
        "seeds": plan.seeds,
        "cases": [{"case": c.index, "label": c.label} for c in plan.cases],
        "runs": plan.runs,
        "source": plan.source,
        "triplex_version": _version(),
    }


def read_manifest(out: Path) -> dict[str, Any]:
    """The manifest of a results folder (:class:`~triplex.errors.ScenarioError` if none)."""
    path = Path(out) / "campaign.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScenarioError(f"{out}: not a campaign results folder (no campaign.json)") from None
    except (OSError, ValueError) as e:
        raise ScenarioError(f"{path}: cannot read the manifest: {e}") from None
    if not isinstance(data, dict) or "campaign_hash" not in data:
        raise ScenarioError(f"{path}: not a triplex campaign manifest")
    return data


def check_results(out: Path, plan: Plan) -> bool:
    """Whether ``out`` holds ``plan``'s own results already (True) or may receive them (False:
    absent, or a folder without run files); :class:`~triplex.errors.ScenarioError` if it holds
    another campaign's or is not a folder. Reads only: a run checks this before it connects to
    a cluster, so that nothing is written when it cannot start."""
    out = Path(out)
    if (out / "campaign.json").exists():
        have = read_manifest(out)
        if have["campaign_hash"] != plan.campaign_hash:
            raise ScenarioError(
                f"{out}: holds the results of another campaign ({have.get('name')!r}, hash "
                f"{str(have['campaign_hash'])[:12]}; this one is {plan.name!r}, "
                f"{plan.campaign_hash[:12]}); use another --out"
            )
        return True
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"{out}: expected a folder for the results, it is a file")
    if out.is_dir() and (out / RUNS).exists():
        raise ScenarioError(f"{out}: holds run files but no campaign.json; use another --out")
    return False


def open_results(out: Path, plan: Plan) -> None:
    """Create ``out`` for ``plan``, or check that it holds ``plan``'s own results."""
    out = Path(out)
    if check_results(out, plan):
        return
    (out / RUNS).mkdir(parents=True, exist_ok=True)
    atomic_write(out / "campaign.yaml", plan.text.encode())
    if plan.system_text is not None:
        atomic_write(out / "system.yaml", plan.system_text.encode())
    # the manifest last: a folder with a manifest has every file replay needs
    atomic_write(out / "campaign.json", (json.dumps(_manifest(plan), indent=2) + "\n").encode())


def _parts(out: Path) -> list[Path]:
    folder = Path(out) / RUNS
    return sorted(p for p in folder.iterdir() if _PART.match(p.name)) if folder.is_dir() else []


class ResultsLock:
    """An exclusive lock on a results folder (``DIR/.lock``, ``flock``) while a campaign runs
    into it: a second ``triplex run`` on the same folder is refused, not mixed in. The kernel
    drops the lock when the process ends, SIGKILL included. Holding it, the temporary files a
    killed run left behind are removed."""

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / ".lock"
        self._fd: int | None = None

    def __enter__(self) -> ResultsLock:
        import fcntl
        import os

        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise ScenarioError(
                f"{self.path.parent}: another triplex run is writing into this folder; wait for "
                "it to end or use another --out"
            ) from None
        self._fd = fd
        for stale in (self.path.parent / RUNS).glob(".part-*.tmp"):
            stale.unlink(missing_ok=True)
        return self

    def __exit__(self, *exc: object) -> None:
        import os

        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor releases the lock
            self._fd = None


def done_runs(out: Path) -> set[int]:
    """The run ids of every finished run (the ``run_id`` column of each part file)."""
    done: set[int] = set()
    for p in _parts(out):
        done.update(pq.read_table(p, columns=["run_id"]).column(0).to_pylist())
    return done


def part_name(first: int, n: int) -> str:
    """The part file of a batch of ``n`` runs whose first run id is ``first``."""
    return f"part-{first:09d}-{n:06d}.parquet"


def _grid_value_columns(plan: Plan) -> dict[str, bool]:
    """Each swept path, and whether all its values are numbers (a float column; else JSON)."""
    out: dict[str, bool] = {}
    for key in plan.grid_paths:
        vals = [dict(c.values)[key] for c in plan.cases]
        out[key] = all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals)
    return out


def batch_table(plan: Plan, run_ids: Sequence[int], columns: Mapping[str, np.ndarray]) -> pa.Table:
    """One row per run of a batch: identity, swept values, metrics, ``passed``, ``reason``."""
    ids = np.asarray(run_ids, dtype=np.int64)
    n = len(ids)
    case, run = np.divmod(ids, plan.seeds)
    cols: dict[str, Any] = {
        "run_id": pa.array(ids),
        "case": pa.array(case.astype(np.int32)),
        "run": pa.array(run),
        "entropy": pa.array([str(plan.entropy)] * n, pa.string()),
        "spawn_key": pa.array(
            [[int(c), int(r)] for c, r in zip(case, run, strict=True)], pa.list_(pa.int64())
        ),
        "campaign_hash": pa.array([plan.campaign_hash] * n, pa.string()),
        "triplex_version": pa.array([_version()] * n, pa.string()),
    }
    for key, numeric in _grid_value_columns(plan).items():
        vals = [dict(plan.cases[int(c)].values)[key] for c in case]
        if numeric:
            cols[key] = pa.array(np.asarray(vals, dtype=np.float64))
        else:
            cols[key] = pa.array([json.dumps(v, sort_keys=True) for v in vals], pa.string())
    for key, arr in columns.items():
        if key in ("passed", "reason"):
            continue
        cols[key] = pa.array(np.asarray(arr, dtype=np.float64))
    cols["passed"] = pa.array(np.asarray(columns["passed"], dtype=bool))
    cols["reason"] = pa.array([str(r) for r in columns["reason"]], pa.string())
    meta = {b"triplex.campaign": plan.name.encode()}
    return pa.table(cols).replace_schema_metadata(meta)


def write_part(out: Path, table: pa.Table) -> Path:
    """Write a batch's table as its part file, atomically (temporary name, then rename)."""
    first = int(table.column("run_id")[0].as_py())
    path = Path(out) / RUNS / part_name(first, table.num_rows)
    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd")
    atomic_write(path, buf.getvalue())
    return path


def read_runs(out: Path, *, cases: Sequence[int] | None = None) -> pa.Table:
    """Every finished run of a results folder, one table sorted by ``run_id`` (columns a case
    does not have, such as another case's fault labels, are null)."""
    parts = _parts(out)
    if not parts:
        return pa.table({"run_id": pa.array([], pa.int64())})
    tables = [pq.read_table(p) for p in parts]
    table = pa.concat_tables(
        [t.replace_schema_metadata(None) for t in tables], promote_options="default"
    ).sort_by("run_id")
    if cases is not None:
        keep = np.isin(table.column("case").to_numpy(), np.asarray(list(cases)))
        table = table.filter(pa.array(keep))
    return table
