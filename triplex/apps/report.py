"""A campaign's ``report.html`` and its figures (matplotlib PNGs, written atomically).

Figures, in ``DIR/figures/``:

- ``delay-<fault>.png``: the detection delay histogram of each fault, one colour per case;
- ``isolation-db.png``: ``isolation_db`` at the end of the runs, per case (box plot);
- ``worst-case-<c>.png``: the time traces of the worst run of each case (a failed run first,
  then the lowest isolation; :func:`triplex.campaign.summary.worst_runs`): transmitted force
  and relative displacement, the faults' onsets marked.

``report.html`` holds the summary tables (rates with their 95 % bounds, delays, false alarms,
isolation, failed expectations with a run id to replay) and the figures. Every file is written
through :func:`triplex._io.atomic_write`, so a report is whole or absent.
"""

from __future__ import annotations

import html
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from triplex._io import atomic_write, save_figure
from triplex.campaign.plan import Plan
from triplex.campaign.summary import _col, _fault_at, _labels

__all__ = ["plot_traces", "write_report"]


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _figure(*args: Any, **kw: Any) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kw)


def _close(fig: Any) -> None:
    import matplotlib.pyplot as plt

    plt.close(fig)


def plot_traces(
    traces: Mapping[str, np.ndarray], onsets: Sequence[tuple[str, float]], title: str, path: Path
) -> None:
    """Transmitted force and relative displacement of one run, the fault onsets marked."""
    t = np.asarray(traces["t"])
    fig, (ax1, ax2) = _figure(2, 1, figsize=(9, 5.5), sharex=True)
    ax1.plot(t, np.asarray(traces["f_d"]), lw=0.5, color="0.7", label="disturbance F_d")
    ax1.plot(t, np.asarray(traces["f_t"])[0], lw=0.6, color="C0", label="transmitted F_t")
    ax1.set_ylabel("force (N)")
    ax2.plot(t, np.asarray(traces["delta"])[0] * 1e3, lw=0.6, color="C1")
    ax2.set_ylabel("relative displacement (mm)")
    ax2.set_xlabel("time (s)")
    for label, at in onsets:
        if np.isfinite(at) and at <= t[-1]:
            for ax in (ax1, ax2):
                ax.axvline(at, color="C3", lw=0.8, ls="--")
            ax1.annotate(
                label,
                (at, 1.0),
                xycoords=("data", "axes fraction"),
                fontsize=7,
                rotation=90,
                va="top",
                ha="right",
                color="C3",
            )
    ax1.legend(loc="lower left", fontsize=7)
    ax1.set_title(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
    _close(fig)


def _delay_figures(plan: Plan, table: pa.Table, figs: Path) -> list[tuple[str, str]]:
    by_label: dict[str, list[tuple[str, np.ndarray]]] = {}
    case_col = _col(table, "case")
    for c in plan.cases:
        rows = table.filter(pa.array(case_col == c.index))
        for label in _labels(c.faults):
            d = _col(rows, f"{label}.detection_delay")
            d = d[np.isfinite(d)]
            if d.size:
                by_label.setdefault(label, []).append((c.label, d))
    out = []
    for label, series in by_label.items():
        fig, ax = _figure(figsize=(7, 3.6))
        hi = max(float(d.max()) for _, d in series)
        bins = np.linspace(0.0, max(hi, 1e-3) * 1.05, 40) * 1e3
        for name, d in series[:12]:
            ax.hist(d * 1e3, bins=bins, alpha=0.55, label=name[:40])
        ax.set_xlabel("detection delay (ms)")
        ax.set_ylabel("runs")
        ax.set_title(f"{label}: detection delay", fontsize=9)
        if len(series) > 1:
            ax.legend(fontsize=6)
        fig.tight_layout()
        name = f"delay-{_safe(label)}.png"
        save_figure(fig, figs / name)
        _close(fig)
        out.append((f"detection delay, {label}", name))
    return out


def _isolation_figure(plan: Plan, table: pa.Table, figs: Path) -> list[tuple[str, str]]:
    case_col = _col(table, "case")
    db = _col(table, "isolation_db")
    data, names = [], []
    for c in plan.cases:
        x = db[(case_col == c.index) & np.isfinite(db)]
        if x.size:
            data.append(x)
            names.append(f"{c.index}")
    if not data:
        return []
    fig, ax = _figure(figsize=(max(5.0, 0.45 * len(data) + 2), 3.6))
    ax.boxplot(data, tick_labels=names, showfliers=True)
    ax.set_xlabel("case")
    ax.set_ylabel("isolation at the end (dB)")
    if plan.expect.min_isolation_db is not None:
        ax.axhline(plan.expect.min_isolation_db, color="C3", ls="--", lw=0.8, label="expected")
        ax.legend(fontsize=7)
    ax.set_title("vibration isolation per case", fontsize=9)
    fig.tight_layout()
    save_figure(fig, figs / "isolation-db.png")
    _close(fig)
    return [("isolation_db per case", "isolation-db.png")]


def _onsets(plan: Plan, case: int, run: int, table: pa.Table) -> list[tuple[str, float]]:
    row = table.filter(pa.array((_col(table, "case") == case) & (_col(table, "run") == run)))
    c = plan.cases[case]
    return [
        (label, float(_fault_at(plan, case, j, row)[0]))
        for j, label in enumerate(_labels(c.faults))
    ]


def _fmt(x: Any, spec: str = ".3g") -> str:
    return "&ndash;" if x is None else format(x, spec)


def _case_table(c: Mapping[str, Any]) -> str:
    rows = []
    for f in c["faults"]:
        ci = f["detection_ci95"]
        d = f["detection_delay_s"]
        rows.append(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
            "<td>{}</td></tr>".format(
                html.escape(f["fault"]),
                html.escape(", ".join(f"{k}={v}" for k, v in f["params"].items())),
                f"{f['detected']}/{f['happened']}",
                f"{_fmt(f['detection_probability'])} [{_fmt(ci and ci[0])}, {_fmt(ci and ci[1])}]",
                f"{_fmt(f['isolation_probability'])}",
                *(_fmt(None if d[k] is None else d[k] * 1e3, ".2f") for k in ("p50", "p95")),
                _fmt(None if d["max"] is None else d["max"] * 1e3, ".2f"),
            )
        )
    fa = c["false_alarms"]
    iso = c["isolation_db"]
    fails = "".join(
        f"<li>{html.escape(f['expectation'])}: {f['runs']} run(s), e.g. "
        f"<code>triplex replay DIR {f['example_run_id']}</code></li>"
        for f in c["failed_expectations"]
    )
    ci = fa["probability_ci95"] or [None, None]
    hci = fa["per_hour_ci95"] or [None, None]
    return (
        f"<h3>case {c['case']}: {html.escape(c['label'])} "
        f"({'passed' if c['passed'] else 'FAILED'})</h3>"
        f"<p>{c['runs']} runs of {c['duration_s']} s; {c['passed_runs']} met the expectations. "
        f"False alarms: {fa['runs_with_any']} runs with any, P = {_fmt(fa['probability'])} "
        f"[{_fmt(ci[0])}, {_fmt(ci[1])}]; {fa['total']} in {_fmt(fa['simulated_hours'])} h "
        f"simulated, {_fmt(fa['per_hour'])}/h [{_fmt(hci[0])}, {_fmt(hci[1])}]. "
        f"Fail-passive: {c['outcome']['failsafe_runs']} runs; a plane declared failed: "
        + ", ".join(f"{p} {k}" for p, k in c["outcome"]["plane_failed_runs"].items())
        + ". Isolation: "
        f"mean {_fmt(iso['mean'], '.1f')} dB, 5th percentile {_fmt(iso['p5'], '.1f')} dB, "
        f"min {_fmt(iso['min'], '.1f')} dB.</p>"
        + (
            "<table><tr><th>fault</th><th>parameters</th><th>detected</th>"
            "<th>P(detect) [95% CI]</th><th>P(isolated)</th><th>delay p50 (ms)</th>"
            "<th>p95</th><th>max</th></tr>" + "".join(rows) + "</table>"
            if rows
            else ""
        )
        + (f"<p>Failed expectations:</p><ul>{fails}</ul>" if fails else "")
    )


def write_report(
    out: Path,
    plan: Plan,
    table: pa.Table,
    summary: Mapping[str, Any],
    worst: Mapping[int, Any],
) -> Path:
    """Write ``out/report.html`` and ``out/figures/*.png``; ``worst`` maps a case to the
    :class:`~triplex.campaign.runner.BatchResult` of its worst run (with traces)."""
    out = Path(out)
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    images = _delay_figures(plan, table, figs) + _isolation_figure(plan, table, figs)
    for case, res in sorted(worst.items()):
        run = plan.locate(res.batch.run_ids[0])[1]
        name = f"worst-case-{case}.png"
        rid = plan.run_id(case, run)
        reason = res.columns["reason"][0] or "passed"
        title = f"case {case} ({plan.cases[case].label}): worst run {rid}: {reason}"
        plot_traces(res.traces, _onsets(plan, case, run, table), title[:160], figs / name)
        images.append((f"case {case}: worst run (run id {rid}): {reason}", name))
    m = "".join(
        f"<li>{html.escape(d['fault'])} {d['param']}: {_fmt(d['min_detectable'])} {d['unit']} "
        f"(swept {', '.join(_fmt(s) for s in d['sizes'])})</li>"
        for d in summary.get("min_detectable", [])
    )
    body = (
        f"<h1>{html.escape(plan.name)}: {'PASSED' if summary['passed'] else 'FAILED'}</h1>"
        f"<p>{summary['runs']} runs, {len(plan.cases)} case(s) x {plan.seeds} seeds; campaign "
        f"hash <code>{plan.campaign_hash[:16]}</code>, entropy <code>{plan.entropy}</code>. "
        "Intervals are exact (Clopper-Pearson) 95 % bounds.</p>"
        + (f"<h2>Minimum detectable sizes</h2><ul>{m}</ul>" if m else "")
        + "<h2>Cases</h2>"
        + "".join(_case_table(c) for c in summary["cases"])
        + "<h2>Figures</h2>"
        + "".join(
            f"<figure><img src='figures/{html.escape(n)}' alt='{html.escape(t)}'>"
            f"<figcaption>{html.escape(t)}</figcaption></figure>"
            for t, n in images
        )
    )
    page = (
        "<!doctype html><html><head><meta charset='utf-8'>"
        f"<title>{html.escape(plan.name)}: triplex campaign</title><style>"
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
        "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #ccc;"
        "padding:2px 6px;text-align:right}th{background:#eee}img{max-width:100%}"
        "figure{margin:1em 0}</style></head><body>" + body + "</body></html>\n"
    )
    path = out / "report.html"
    atomic_write(path, page.encode())
    return path
