"""The campaign commands: ``triplex run``, ``validate``, ``schema`` and ``replay``.

``run FILE`` checks the campaign, runs what is not done yet (locally or on a Dask cluster),
then writes ``summary.json``, ``report.html`` with its figures and ``timing.json``, prints the
summary table and exits 0 if every run met ``expect:``, 1 if not (2 for a bad file or
argument). ``replay DIR RUN_ID`` reruns one run alone from what ``DIR`` holds and checks that it
gives the stored numbers bit for bit; ``--traces`` also saves its time traces (``.npz``) and a
plot of them.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from triplex._io import atomic_write
from triplex.campaign.plan import Plan, load_plan, plan_from_text
from triplex.campaign.results import read_manifest, read_runs
from triplex.campaign.runner import Batch, run_batch, run_campaign
from triplex.campaign.summary import format_summary, summarize, worst_runs
from triplex.errors import ScenarioError

__all__ = ["replay", "run", "schema", "validate"]


def _say(msg: str, quiet: bool = False) -> None:
    if not quiet:
        print(msg, flush=True)


def run(
    file: Path,
    out: Path | None,
    *,
    workers: int | None,
    scheduler: str | None,
    batch_size: int | None,
    report: bool = True,
    quiet: bool = False,
) -> int:
    """``triplex run``: the exit status (0 passed, 1 an expectation failed)."""
    plan = load_plan(file)
    out = Path("triplex-out") / plan.name if out is None else Path(out)
    steps = sum(plan.steps(c.index) for c in plan.cases) * plan.seeds
    _say(
        f"campaign {plan.name}: {len(plan.cases)} case(s) x {plan.seeds} seeds = {plan.runs} "
        f"runs, {steps:,} run-steps -> {out}",
        quiet,
    )
    worst = None
    if report:

        def worst(table: Any) -> list[tuple[int, int]]:
            return worst_runs(plan, table)

    did, traces = run_campaign(
        plan,
        out,
        workers=workers,
        scheduler=scheduler,
        batch_size=batch_size,
        progress=not quiet,
        worst_runs=worst,
    )
    table = read_runs(out)
    summary = summarize(plan, table)
    atomic_write(out / "summary.json", (json.dumps(summary, indent=2) + "\n").encode())
    if did.runs:  # a run with nothing left to do keeps the timing of the one that did the work
        timing = did.as_dict()
        atomic_write(out / "timing.json", (json.dumps(timing, indent=2) + "\n").encode())
    if report:
        from triplex.apps.report import write_report

        write_report(out, plan, table, summary, traces)
    _say(format_summary(summary), quiet)
    if did.runs:
        _say(
            f"ran {did.runs} runs ({did.skipped} already done) in {did.seconds:.1f} s on "
            f"{did.where}: {did.runs_per_s:.1f} runs/s, {did.run_steps_per_s:,.0f} run-steps/s",
            quiet,
        )
    else:
        _say(f"all {plan.runs} runs were already done", quiet)
    _say(
        f"wrote {out / 'runs.parquet'}, {out / 'summary.json'}"
        + (f", {out / 'report.html'}" if report else ""),
        quiet,
    )
    return 0 if summary["passed"] else 1


def validate(files: list[Path]) -> int:
    """``triplex validate``: check every file without running it (2 if any is bad)."""
    status = 0
    for f in files:
        try:
            plan = load_plan(f)
        except ScenarioError as e:
            print(f"triplex: error: {e}", file=sys.stderr)
            status = 2
            continue
        print(
            f"{f}: ok: campaign {plan.name}, {len(plan.cases)} case(s) x {plan.seeds} seeds = "
            f"{plan.runs} runs of {', '.join(sorted({str(c.duration) for c in plan.cases}))} s"
        )
    return status


def schema(out: Path | None) -> int:
    """``triplex schema``: the campaign file's JSON Schema (to stdout or a file)."""
    from triplex.campaign.schema import schema_text

    text = schema_text()
    if out is None:
        sys.stdout.write(text)
    else:
        atomic_write(Path(out), text.encode())
        print(f"wrote {out}")
    return 0


def load_results_plan(folder: Path) -> Plan:
    """The plan of a results folder, from the campaign (and system) text it keeps."""
    manifest = read_manifest(folder)
    src = folder / "campaign.yaml"
    try:
        text = src.read_text(encoding="utf-8")
        sys_path = folder / "system.yaml"
        sys_text = sys_path.read_text(encoding="utf-8") if sys_path.exists() else None
    except OSError as e:
        raise ScenarioError(f"{src}: cannot read: {e.strerror or e}") from None
    plan = plan_from_text(text, str(src), system_text=sys_text)
    if plan.campaign_hash != manifest["campaign_hash"]:
        raise ScenarioError(
            f"{folder}: the campaign it holds now checks to another hash ({plan.campaign_hash[:12]}"
            f" vs {str(manifest['campaign_hash'])[:12]}): a different triplex version? Its runs "
            "cannot be replayed as they were"
        )
    return plan


def _num(v: Any) -> float:
    return math.nan if v is None else float(v)


def _same(a: float, b: float) -> bool:
    """Equal to the bit (NaN equal to NaN)."""
    return bool(np.float64(a).view(np.int64) == np.float64(b).view(np.int64))


def replay(folder: Path, run_id: int, *, traces: bool, out: Path | None) -> int:
    """``triplex replay``: rerun one run alone; 0 if it gives the stored numbers exactly."""
    folder = Path(folder)
    plan = load_results_plan(folder)
    case, run = plan.locate(run_id)
    res = run_batch(plan, Batch((run_id,), traces=traces))
    table = read_runs(folder, cases=[case])
    ids = table.column("run_id").to_pylist() if table.num_rows else []
    stored = None
    if run_id in ids:
        i = ids.index(run_id)
        stored = {k: table.column(k)[i].as_py() for k in table.column_names}
    print(f"run {run_id}: case {case} ({plan.cases[case].label}), run {run} of {plan.seeds}")
    print(f"  seed: SeedSequence({plan.entropy}, spawn_key=({case}, {run}))")
    cols = res.columns
    for k in sorted(cols):
        if k in ("passed", "reason"):
            continue
        v = float(np.asarray(cols[k])[0])
        print(f"  {k} = {v!r}")
    print(f"  passed = {bool(cols['passed'][0])}  {cols['reason'][0]}")
    status = 0
    if stored is None:
        print(f"  (run {run_id} is not in {folder / 'runs.parquet'} yet: nothing to compare)")
    else:
        diffs = [
            k
            for k in cols
            if k not in ("passed", "reason")
            and not _same(float(np.asarray(cols[k])[0]), _num(stored.get(k)))
        ]
        if stored.get("passed") != bool(cols["passed"][0]):
            diffs.append("passed")
        if diffs:
            print(f"  DIFFERS from the stored run in {len(diffs)} field(s): {', '.join(diffs)}")
            status = 1
        else:
            n = sum(1 for k in cols if k != "reason")
            print(f"  identical to the stored run, bit for bit ({n} values)")
    if traces:
        from triplex.apps.report import _onsets, plot_traces

        dest = folder / "replay" if out is None else Path(out)
        dest.mkdir(parents=True, exist_ok=True)
        import io

        buf = io.BytesIO()
        savez: Any = np.savez_compressed
        savez(buf, **res.traces)
        atomic_write(dest / f"run-{run_id}.npz", buf.getvalue())
        onsets = _onsets(plan, case, run, table) if stored is not None else []
        title = (
            f"{plan.name}: run {run_id} (case {case}, run {run}): {cols['reason'][0] or 'passed'}"
        )
        plot_traces(res.traces, onsets, title[:160], dest / f"run-{run_id}.png")
        print(f"  wrote {dest / f'run-{run_id}.npz'} and {dest / f'run-{run_id}.png'}")
    return status
