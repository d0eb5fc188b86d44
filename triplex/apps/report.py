"""A campaign's ``report.html``: one self-contained file, built for sweeps.

The page (every figure embedded as a base64 PNG: the file alone is the report) holds, in order:

- the verdict, the campaign's identity and the level of its intervals (``summary["interval"]``,
  e.g. "two-sided 95 %": the bars and brackets are exact Clopper-Pearson intervals at it);
- the minimum detectable sizes (:func:`triplex.campaign.summary.min_detectable`) with their
  criterion;
- per swept value (``sweep-<n>.png``): P(detect) and P(isolate) of each fault against it, with
  the interval as error bars, on a log x-axis where the values span a decade or more;
- one table across cases: each case by its readable name, the swept values as columns (with
  their units), then P(detect), P(isolate), detection and isolation delays, P(a healthy unit
  wrongly isolated), false alarms, fail-passive runs, isolation at the end, pass or fail;
- per fault (``delay-<fault>.png``): the detection and isolation delays of each case on a log
  axis; ``isolation-db.png``: the isolation at the end, per case;
- per case (``worst-case-<c>.png``): the worst run (a failed run first, then the lowest
  isolation; :func:`triplex.campaign.summary.worst_runs`) with its traces (forces, displacement
  and sensor readings, the monitors' GLR statistics or alarms, every plane's status by name, the
  lane currents), the faults' onsets and each unit's detection and isolation marked, and the
  command that replays it;
- per case, the details (false alarms per plane and unit, wrong isolations, failed expectations).

The PNGs are also written to ``DIR/figures/`` (for slides; the page links each). Every file goes
through :func:`triplex._io.atomic_write`, so a report is whole or absent. ``progress(done,
total)``, if given, is called after each figure.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import re
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from faults.model import KINDS, PLANES
from triplex._io import atomic_write
from triplex.apps.trace_plot import _marks, _onsets, _plt, _png, _safe, plot_traces
from triplex.campaign.plan import Case, Plan
from triplex.campaign.summary import (
    SIZE_PARAMS,
    _col,
    _fault_at,
    _labels,
    _names,
    quantity,
)

__all__ = ["plot_traces", "write_report"]

MAX_SERIES = 12
"""Lines (or cases) drawn in one figure at most; the table holds every case."""

Progress = Callable[[int, int], None]

# -- the sweep figures ----------------------------------------------------------------------


def log_axis(values: Sequence[float]) -> bool:
    """A log x-axis when every value is positive and they span a decade or more.

    >>> log_axis([1.0, 10.0]), log_axis([1.0, 9.99]), log_axis([0.0, 1.0, 100.0])
    (True, False, False)
    """
    x = np.asarray(values, dtype=np.float64)
    return bool(x.size > 1 and (x > 0).all() and x.max() >= 10.0 * x.min())


Point = tuple[float, Mapping[str, Any]]
"""A swept value and the summary's entry of the fault at it."""


def _unit_of(spec: Mapping[str, Any], param: str) -> str | None:
    if param == "at":
        return "s"
    kind = KINDS.get(spec.get("plane", ""), {}).get(spec.get("kind", ""), {})
    return kind[param].unit if param in kind else None


def _x_of(c: Case, path: str, v: Any) -> list[tuple[int, str, str | None, float]]:
    """The faults of case ``c`` a swept ``path = v`` sizes: ``(fault index, axis name, unit,
    x)`` each (none when the value is not a number)."""
    m = re.fullmatch(r"faults\.(\d+)(?:\.(\w+))?", path)
    if m is not None and int(m.group(1)) < len(c.faults):
        j = int(m.group(1))
        spec = c.faults[j]
        param = m.group(2) or SIZE_PARAMS.get((spec["plane"], spec["kind"]))
        if param is None or not isinstance(spec.get(param), int | float):
            return []
        name = param if m.group(2) else f"{spec['plane']}.{spec['kind']} {param}"
        return [(j, name, _unit_of(spec, param), float(spec[param]))]
    if isinstance(v, bool) or not isinstance(v, int | float):
        return []
    last = path.rsplit(".", 1)[-1]
    return [(j, last, "s" if path == "duration" else None, float(v)) for j in range(len(c.faults))]


def _sweep_series(
    plan: Plan, summary: Mapping[str, Any]
) -> dict[tuple[str, str, str | None], dict[str, list[Point]]]:
    """Per x-axis ``(path, name, unit)``, the lines to draw: each fault at each swept value
    (a line per fault and combination of the other swept values)."""
    out: dict[tuple[str, str, str | None], dict[str, list[Point]]] = {}
    for c, entry in zip(plan.cases, summary["cases"], strict=True):
        for path, v in c.values:
            others = ", ".join(
                quantity(p.rsplit(".", 1)[-1], w, None) for p, w in c.values if p != path
            )
            for j, name, unit, x in _x_of(c, path, v):
                f = entry["faults"][j]
                line = f["fault"] + (f" ({others})" if others else "")
                out.setdefault((path, name, unit), {}).setdefault(line, []).append((x, f))
    return {k: v for k, v in out.items() if len({x for s in v.values() for x, _ in s}) > 1}


def _bars(points: Sequence[Point], p: str, ci: str) -> tuple[np.ndarray, ...]:
    """x, the probability and its error bars below and above, NaN where nothing happened."""
    pts = sorted(points, key=lambda t: t[0])
    x = np.array([q[0] for q in pts])
    y = np.array([np.nan if f[p] is None else f[p] for _, f in pts], dtype=np.float64)
    bounds = [f.get(ci) or f.get(ci + "95") or [None, None] for _, f in pts]
    lo = np.array([np.nan if b[0] is None else b[0] for b in bounds], dtype=np.float64)
    hi = np.array([1.0 if b[1] is None else b[1] for b in bounds], dtype=np.float64)
    return x, y, np.clip(y - lo, 0.0, None), np.clip(hi - y, 0.0, None)


def _sweep_figure(
    axis: tuple[str, str, str | None], lines: Mapping[str, list[Point]], level: str
) -> Any:
    """P(detect) and P(isolate) against one swept value, the intervals as error bars."""
    _, name, unit = axis
    fig, (a1, a2) = _plt().subplots(1, 2, figsize=(9, 3.4), sharey=True)
    xs = [x for pts in lines.values() for x, _ in pts]
    for i, (label, pts) in enumerate(list(lines.items())[:MAX_SERIES]):
        for ax, p, ci in (
            (a1, "detection_probability", "detection_ci"),
            (a2, "isolation_probability", "isolation_ci"),
        ):
            x, y, lo, hi = _bars(pts, p, ci)
            ax.errorbar(
                x,
                y,
                yerr=[lo, hi],
                marker="o",
                ms=3,
                lw=0.8,
                capsize=3,
                color=f"C{i % 10}",
                label=label,
            )
    for ax, what in ((a1, "P(detect)"), (a2, "P(isolate)")):
        if log_axis(xs):
            ax.set_xscale("log")
        ax.set_xlabel(name + (f" ({unit})" if unit and unit not in ("1", name) else ""))
        ax.set_title(f"{what}, bars: {level}", fontsize=8)
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    a1.set_ylabel("probability")
    a1.legend(fontsize=6)
    fig.tight_layout()
    return fig


# -- delays and isolation -------------------------------------------------------------------


def _delays(
    plan: Plan, table: pa.Table, names: Sequence[str]
) -> dict[str, list[tuple[str, np.ndarray, np.ndarray]]]:
    """Per fault label, each case's detection and isolation delays (s) of the runs that had
    them (as in the summary: isolation after the onset)."""
    by_label: dict[str, list[tuple[str, np.ndarray, np.ndarray]]] = {}
    case_col = _col(table, "case")
    for c, name in zip(plan.cases, names, strict=True):
        rows = table.filter(pa.array(case_col == c.index))
        for j, (spec, label) in enumerate(zip(c.faults, _labels(c.faults), strict=True)):
            det = _col(rows, f"{label}.detection_delay")
            at = _fault_at(plan, c.index, j, rows)
            planes = PLANES if spec["plane"] == "channel" else (spec["plane"],)
            iso_at = np.fmin.reduce(
                [_col(rows, f"{p}.{spec['channel']}.isolated_at") for p in planes]
            )
            iso = np.where(iso_at >= at, iso_at - at, np.nan)
            det, iso = det[np.isfinite(det)], iso[np.isfinite(iso)]
            if det.size or iso.size:
                by_label.setdefault(label, []).append((name, det, iso))
    return by_label


def _delay_figure(
    label: str, series: Sequence[tuple[str, np.ndarray, np.ndarray]], dt: float
) -> Any:
    """Detection and isolation delays per case on one log axis (ms, shared: the two read
    against each other); a delay of 0 (flagged in the onset's own frame) is drawn at half a
    frame."""
    series = list(series)[:MAX_SERIES]
    fig, axes = _plt().subplots(
        1, 2, figsize=(9, 1.0 + 0.28 * len(series)), sharex=True, sharey=True, squeeze=False
    )
    floor = 0.5 * dt * 1e3
    for ax, k, what in ((axes[0, 0], 0, "detection"), (axes[0, 1], 1, "isolation")):
        data = [np.maximum((s[1], s[2])[k] * 1e3, floor) for s in series]
        keep = [i for i, d in enumerate(data) if d.size]
        if keep:
            ax.boxplot(
                [data[i] for i in keep],
                positions=keep,
                orientation="horizontal",
                widths=0.6,
                flierprops={"markersize": 2},
            )
            ax.set_xscale("log")
        ax.set_yticks(range(len(series)), [s[0] for s in series], fontsize=6)
        ax.set_xlabel(f"{what} delay (ms, log)")
        ax.set_title(f"{label}: {what} delay", fontsize=8)
        ax.grid(alpha=0.3, axis="x")
    axes[0, 0].invert_yaxis()  # the first case on top, as in the table
    fig.tight_layout()
    return fig


def _isolation_figure(plan: Plan, table: pa.Table) -> Any | None:
    case_col = _col(table, "case")
    db = _col(table, "isolation_db")
    data, names = [], []
    for c in plan.cases:
        x = db[(case_col == c.index) & np.isfinite(db)]
        if x.size:
            data.append(x)
            names.append(f"{c.index}")
    if not data:
        return None
    fig, ax = _plt().subplots(figsize=(max(5.0, 0.45 * len(data) + 2), 3.2))
    ax.boxplot(data, tick_labels=names, showfliers=True)
    ax.set_xlabel("case")
    ax.set_ylabel("isolation at the end (dB)")
    if plan.expect.min_isolation_db is not None:
        ax.axhline(plan.expect.min_isolation_db, color="C3", ls="--", lw=0.8, label="expected")
        ax.legend(fontsize=7)
    ax.set_title("vibration isolation per case", fontsize=8)
    fig.tight_layout()
    return fig


# -- the page -------------------------------------------------------------------------------


def _fmt(x: Any, spec: str = ".3g") -> str:
    return "&ndash;" if x is None else format(x, spec)


def _p_ci(p: Any, ci: Sequence[Any] | None) -> str:
    """``p [lo, hi]``."""
    ci = ci or [None, None]
    return f"{_fmt(p)} [{_fmt(ci[0])}, {_fmt(ci[1])}]"


def _ms(d: Mapping[str, Any], keys: Sequence[str] = ("p50", "p99")) -> str:
    """Delay percentiles in ms, ``p50 / p99``."""
    return " / ".join(_fmt(None if d[k] is None else d[k] * 1e3, ".3g") for k in keys)


def _column_head(plan: Plan, path: str) -> str:
    """A swept value's column: its last name (``rate``; ``fault`` for a whole swept fault)."""
    if re.fullmatch(r"faults\.\d+", path):
        return "fault"
    return path.rsplit(".", 1)[-1]


def _value_cell(c: Case, path: str, v: Any) -> str:
    """A swept value with its unit (``5 mA/s``; a whole fault by its readable name)."""
    m = re.fullmatch(r"faults\.(\d+)(?:\.(\w+))?", path)
    if m is not None and int(m.group(1)) < len(c.faults):
        spec = c.faults[int(m.group(1))]
        if m.group(2) is None:
            from triplex.campaign.summary import case_name

            return case_name(dataclasses.replace(c, values=((path, v),), faults=(spec,)))
        name, unit = m.group(2), _unit_of(spec, m.group(2))
    else:
        name, unit = path.rsplit(".", 1)[-1], "s" if path == "duration" else None
    return quantity(name, v, unit).removeprefix(f"{name} ")


def _cases_table(plan: Plan, summary: Mapping[str, Any], names: Sequence[str]) -> str:
    """One table across cases: the swept values as columns, then the figures of each fault."""
    paths = list(plan.grid_paths)
    e = html.escape
    head = (
        ["case", "name"]
        + [e(_column_head(plan, p)) for p in paths]
        + [
            "runs",
            "fault",
            "detected",
            "P(detect)",
            "P(isolate)",
            "detection delay p50 / p99 (ms)",
            "isolation delay p50 / p99 (ms)",
            "P(healthy unit isolated)",
            "false alarms: runs, per hour",
            "fail-passive",
            "isolation min (dB)",
            "passed",
        ]
    )
    rows = []
    for c, entry, name in zip(plan.cases, summary["cases"], names, strict=True):
        values = dict(c.values)
        ident = [str(c.index), e(name)] + [e(_value_cell(c, p, values.get(p))) for p in paths]
        wi, fa = entry.get("wrong_isolation", {}), entry["false_alarms"]
        case_cells = [
            _p_ci(wi.get("probability"), wi.get("ci")),
            f"{fa['runs_with_any']}, {_p_ci(fa['per_hour'], fa.get('per_hour_ci'))}",
            str(entry["outcome"]["failsafe_runs"]),
            _fmt(entry["isolation_db"]["min"], ".1f"),
            "yes" if entry["passed"] else "<b>NO</b>",
        ]
        for i, f in enumerate(entry["faults"] or [None]):
            fault = (
                ["(none)", "", "", "", "", ""]
                if f is None
                else [
                    e(f["fault"]),
                    f"{f['detected']}/{f['happened']}",
                    _p_ci(f["detection_probability"], f.get("detection_ci")),
                    _p_ci(f["isolation_probability"], f.get("isolation_ci")),
                    _ms(f["detection_delay_s"]),
                    _ms(f.get("isolation_delay_s", {"p50": None, "p99": None})),
                ]
            )
            first = [*ident, str(entry["runs"])] if i == 0 else [""] * (len(ident) + 1)
            cells = first + fault + (case_cells if i == 0 else [""] * len(case_cells))
            rows.append("<tr>" + "".join(f"<td>{x}</td>" for x in cells) + "</tr>")
    return (
        "<table><tr>"
        + "".join(f"<th>{h}</th>" for h in head)
        + "</tr>"
        + "".join(rows)
        + "</table>"
    )


def _per_plane(block: Mapping[str, Any], key: str) -> str:
    """``sensor 0, controller 1, actuator 0`` from a ``per_plane`` block."""
    return ", ".join(f"{p} {v[key]}" for p, v in block.get("per_plane", {}).items())


def _case_details(c: Mapping[str, Any], name: str, folder: str) -> str:
    """One case's details: false alarms and wrong isolations per plane, outcomes, failures."""
    fa, iso, wi = c["false_alarms"], c["isolation_db"], c.get("wrong_isolation", {})
    units = [u for u, v in wi.get("per_unit", {}).items() if v["runs"]]
    fa_units = [f"{u} {v['total']}" for u, v in fa.get("per_unit", {}).items() if v["total"]]
    fails = "".join(
        f"<li>{html.escape(f['expectation'])}: {f['runs']} run(s), e.g. "
        f"<code>triplex replay {html.escape(folder)} {f['example_run_id']}</code></li>"
        for f in c["failed_expectations"]
    )
    return (
        f"<details><summary>case {c['case']}: {html.escape(name)} "
        f"({'passed' if c['passed'] else 'FAILED'})</summary><p>"
        f"{c['runs']} runs of {c['duration_s']} s; {c['passed_runs']} met the expectations. "
        f"False alarms: {fa['total']} in {_fmt(fa['simulated_hours'])} h simulated "
        f"(runs with any, per plane: {_per_plane(fa, 'runs_with_any')}; per unit: "
        f"{', '.join(fa_units) or 'none'}). Healthy units isolated: "
        f"{wi.get('runs', 0)} run(s) ({', '.join(units) or 'none'}). "
        f"Fail-passive: {c['outcome']['failsafe_runs']} runs; a plane declared failed: "
        + ", ".join(f"{p} {k}" for p, k in c["outcome"]["plane_failed_runs"].items())
        + f". Isolation: mean {_fmt(iso['mean'], '.1f')} dB, 5th percentile "
        f"{_fmt(iso['p5'], '.1f')} dB, min {_fmt(iso['min'], '.1f')} dB.</p>"
        + _importance_html(fa)
        + _missed_html(c.get("faults") or [])
        + (f"<p>Failed expectations:</p><ul>{fails}</ul>" if fails else "")
        + "</details>"
    )


def _missed_html(faults: Sequence[Mapping[str, Any]]) -> str:
    """The weighted P(missed) of each fault of an importance-sampled case (empty otherwise)."""
    parts = []
    for f in faults:
        imp = f.get("importance")
        if not imp:
            continue
        m = imp["missed"]
        within = "" if imp["within_s"] is None else f" within {imp['within_s']:g} s"
        few = " <b>fewer than 10: not to be relied on</b>" if m["effective_event_runs"] < 10 else ""
        parts.append(
            f"{html.escape(f['fault'])} not detected{within}: "
            f"{_p_ci(m['probability'], m['probability_ci'])} "
            f"({_fmt(m['effective_event_runs'], '.1f')} effective of {m['event_runs']} event "
            f"runs{few})"
        )
    return f"<p>Weighted misses: {'; '.join(parts)}.</p>" if parts else ""


def _importance_html(fa: Mapping[str, Any]) -> str:
    """The weighted false-alarm estimates of an importance-sampled case (empty otherwise)."""
    imp = fa.get("importance")
    if not imp:
        return ""
    a = imp["any"]
    planes = ", ".join(
        f"{p} {_p_ci(v['probability'], v['probability_ci'])}" for p, v in imp["per_plane"].items()
    )
    few = (
        " <b>Fewer than 10 effective event runs: the interval is not to be relied on.</b>"
        if a["effective_event_runs"] < 10
        else ""
    )
    t = imp["tilt"]
    if t.get("kind") == "signature":
        how = (f"the signature tilt: every GLR candidate of plane 1, radius "
               f"{t['radius_sigma']:.2f} sigma, {t['components']} components")  # fmt: skip
    elif t.get("kind") == "cross-entropy":
        shift = ", ".join(f"{v:+.2f}" for v in t["shift_sigma"])
        lo, hi = t["shift_s"]
        short = "" if t["reached"] else ", the last level short of the event"
        how = (f"the cross-entropy tilt toward {t['fault']} missed: the sensors' noise shifted "
               f"({shift}) sigma and its image with the other two exchanged, {lo:g}-{hi:g} s, "
               f"{len(t['levels'])} stages of {t['pilot_runs']} pilot runs{short}")  # fmt: skip
    elif t.get("start_s") is not None:
        how = (f"sensors {t['sensors']} shifted {t['shift']} sigma over {t['window_s']} s from "
               f"{t['start_s']} s")  # fmt: skip
    else:
        how = f"sensors {t['sensors']} shifted {t['shift']} sigma over the last {t['window_s']} s"
    return (
        f"<p>Importance sampling ({how}, {t['defensive']:g} of the runs untilted); the counts "
        f"above are of the tilted runs. Weighted: P(a false alarm in a run) "
        f"{_p_ci(a['probability'], a['probability_ci'])}, per flight hour "
        f"{_fmt(a['per_hour'], '.3g')} (upper {_fmt(a['per_hour_upper'], '.3g')}); "
        f"{_fmt(a['effective_event_runs'], '.1f')} effective of {a['event_runs']} event runs, "
        f"{_fmt(a['effective_runs'], '.0f')} of {a['runs']} runs; per plane: {planes}.{few}</p>"
    )


def _figure_html(caption: str, name: str, png: bytes, extra: str = "") -> str:
    data = base64.b64encode(png).decode("ascii")
    return (
        f"<figure><img src='data:image/png;base64,{data}' alt='{html.escape(caption)}'>"
        f"<figcaption>{html.escape(caption)} {extra}<a href='figures/{html.escape(name)}'>"
        "(png)</a></figcaption></figure>"
    )


Job = tuple[str, str, Callable[[], Any], str, str]
"""A figure to make: ``(section, file name, build -> figure or PNG bytes, caption, command)``
(``command``: the shell command that replays it, or empty)."""


def _jobs(
    out: Path, plan: Plan, table: pa.Table, summary: Mapping[str, Any], worst: Mapping[int, Any]
) -> list[Job]:
    """Every figure of the report, in page order (the count is known before the first)."""
    level = str(summary.get("interval", "two-sided 95 %"))
    names = _names(summary)
    jobs: list[Job] = []
    for i, (axis, lines) in enumerate(_sweep_series(plan, summary).items()):
        cap = f"P(detect) and P(isolate) against {axis[1]} (bars: exact {level} intervals)"
        jobs.append(
            ("sweep", f"sweep-{i}.png", partial(_sweep_figure, axis, lines, level), cap, "")
        )
    dt = plan.system.loop.controller.dt
    for label, series in _delays(plan, table, names).items():
        cap = f"{label}: detection and isolation delays per case (log axis)"
        build = partial(_delay_figure, label, series, dt)
        jobs.append(("delay", f"delay-{_safe(label)}.png", build, cap, ""))
    cap = "isolation_db at the end of the runs, per case"
    jobs.append(("isolation", "isolation-db.png", partial(_isolation_figure, plan, table), cap, ""))
    for case, res in sorted(worst.items()):
        run = plan.locate(res.batch.run_ids[0])[1]
        rid = plan.run_id(case, run)
        reason = res.columns["reason"][0] or "passed"
        title = f"case {case} ({names[case]}): worst run {rid}: {reason}"

        onsets, marks = _onsets(plan, case, run, table), _marks(plan, case, run, table)
        build = partial(plot_traces, res.traces, onsets, title[:160], marks=marks)
        replay = f"triplex replay {out} {rid} --traces"
        jobs.append(("worst", f"worst-case-{case}.png", build, title + ". Replay it:", replay))
    return jobs


def _render(jobs: Sequence[Job], figs: Path, progress: Progress | None) -> dict[str, str]:
    """Each section's figures as HTML (each PNG also written to ``figs``)."""
    parts: dict[str, str] = {}
    for i, (section, name, build, caption, command) in enumerate(jobs):
        made = build()
        if made is not None:
            png = made if isinstance(made, bytes) else _png(made)
            atomic_write(figs / name, png)
            code = f"<code>{html.escape(command)}</code> " if command else ""
            parts[section] = parts.get(section, "") + _figure_html(caption, name, png, code)
        if progress is not None:
            progress(i + 1, len(jobs))
    return parts


_STYLE = (
    "body{font-family:sans-serif;max-width:1200px;margin:2em auto;color:#222}"
    "table{border-collapse:collapse;font-size:80%}td,th{border:1px solid #ccc;"
    "padding:2px 5px;text-align:right}th{background:#eee}td:nth-child(2){text-align:left}"
    "img{max-width:100%}figure{margin:1em 0}figcaption{font-size:85%}"
    "details{margin:.4em 0}"
)


def write_report(
    out: Path,
    plan: Plan,
    table: pa.Table,
    summary: Mapping[str, Any],
    worst: Mapping[int, Any],
    progress: Progress | None = None,
) -> Path:
    """Write ``out/report.html`` (self-contained) and ``out/figures/*.png``; ``worst`` maps a
    case to the :class:`~triplex.campaign.runner.BatchResult` of its worst run (with traces);
    ``progress(done, total)`` is called after each figure."""
    out = Path(out)
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    parts = _render(_jobs(out, plan, table, summary, worst), figs, progress)
    names = _names(summary)
    level = html.escape(str(summary.get("interval", "two-sided 95 %")))
    m = "".join(
        f"<li>{html.escape(d['fault'])} {d['param']}: {_fmt(d['min_detectable'])} {d['unit']} "
        f"(swept {', '.join(_fmt(s) for s in d['sizes'])}; {html.escape(d['criterion'])})</li>"
        for d in summary.get("min_detectable", [])
    )
    section = [
        ("sweep", "P(detect) and P(isolate) against the swept values"),
        ("delay", "Delays"),
        ("isolation", "Isolation"),
        ("worst", "The worst run of each case"),
    ]
    details = "".join(
        _case_details(c, n, str(out)) for c, n in zip(summary["cases"], names, strict=True)
    )
    body = (
        f"<h1>{html.escape(plan.name)}: {'PASSED' if summary['passed'] else 'FAILED'}</h1>"
        f"<p>{summary['runs']} runs, {len(plan.cases)} case(s) x {plan.seeds} seeds; campaign "
        f"hash <code>{plan.campaign_hash[:16]}</code>, entropy <code>{plan.entropy}</code>. "
        f"Intervals are exact (Clopper-Pearson; Garwood for rates), {level}.</p>"
        + (f"<h2>Minimum detectable sizes</h2><ul>{m}</ul>" if m else "")
        + "".join(f"<h2>{t}</h2>{parts[s]}" for s, t in section[:1] if s in parts)
        + "<h2>Cases</h2>"
        + _cases_table(plan, summary, names)
        + "".join(f"<h2>{t}</h2>{parts[s]}" for s, t in section[1:] if s in parts)
        + "<h2>Case details</h2>"
        + details
    )
    page = (
        "<!doctype html><html><head><meta charset='utf-8'>"
        f"<title>{html.escape(plan.name)}: triplex campaign</title><style>{_STYLE}</style>"
        "</head><body>" + body + "</body></html>\n"
    )
    path = out / "report.html"
    atomic_write(path, page.encode())
    return path
