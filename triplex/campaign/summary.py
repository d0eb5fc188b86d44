"""A campaign's summary: per case rates with exact bounds, delays, isolation, pass or fail.

:func:`summarize` reads the runs table (:func:`triplex.campaign.results.read_runs`) and gives,
per case:

- for each fault (``plane.channel.kind``): the runs in which it happened (onset before the end),
  the detection probability with its exact Clopper-Pearson 95 % interval (:func:`clopper_pearson`:
  zero detections in ``n`` runs read as ``[0, 1 - 0.025^(1/n)]``, not as zero), the isolation
  probability, and the detection delay's percentiles 50/95/99 and maximum (s) over the detected
  runs;
- false alarms: the probability that a run has any (all planes and channels), with its
  Clopper-Pearson interval, and false alarms per hour of simulated time with the exact (Garwood)
  Poisson 95 % interval;
- the runs that went fail-passive (``system.failsafe_at``), with their Clopper-Pearson interval,
  and those in which each plane declared it failed (``p.failed_at``);
- ``isolation_db`` at the end of the runs: mean, 5th percentile, minimum;
- the runs that met ``expect:`` and, for those that did not, each failed expectation with its
  count and a run id to replay;

and, for the campaign, pass or fail and the minimum detectable size of each fault kind whose
size the grid sweeps (:func:`min_detectable`). :func:`format_summary` is the terminal table.

>>> lo, hi = clopper_pearson(0, 1000)
>>> lo, round(hi, 5)
(0.0, 0.00368)
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
from scipy import stats

from faults.model import KINDS, PLANES

from .plan import Plan

__all__ = [
    "SIZE_PARAMS",
    "clopper_pearson",
    "format_summary",
    "garwood",
    "min_detectable",
    "summarize",
    "worst_runs",
]

CONFIDENCE = 0.95

SIZE_PARAMS: Mapping[tuple[str, str], str] = {
    ("sensor", "bias"): "size",
    ("sensor", "drift"): "rate",
    ("sensor", "noise"): "std",
    ("sensor", "intermittent"): "size",
    ("controller", "offset"): "size",
    ("actuator", "drift"): "rate",
}
"""The parameter that sizes each kind (what :func:`min_detectable` sweeps)."""

MIN_DETECTABLE_BOUND = 0.9
"""A size is detectable when its detection probability's lower 95 % bound is at least this."""


def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Exact two-sided binomial interval of ``k`` events in ``n`` trials."""
    if n <= 0:
        return (math.nan, math.nan)
    a = (1.0 - confidence) / 2.0
    lo = 0.0 if k == 0 else float(stats.beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1.0 - a, k + 1, n - k))
    return lo, hi


def garwood(k: int, exposure: float, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Exact two-sided Poisson interval of a rate: ``k`` events in ``exposure``."""
    a = (1.0 - confidence) / 2.0
    lo = 0.0 if k == 0 else float(stats.chi2.ppf(a, 2 * k)) / 2.0
    hi = float(stats.chi2.ppf(1.0 - a, 2 * k + 2)) / 2.0
    return lo / exposure, hi / exposure


def _col(table: pa.Table, name: str) -> np.ndarray:
    if name not in table.column_names:
        return np.full(table.num_rows, np.nan)
    arr = table.column(name).to_numpy(zero_copy_only=False)
    return np.asarray(arr, dtype=np.float64) if arr.dtype != bool else arr


def _pct(x: np.ndarray) -> dict[str, float | None]:
    if x.size == 0:
        return {"p50": None, "p95": None, "p99": None, "max": None}
    p = np.percentile(x, [50, 95, 99])
    return {
        "p50": float(p[0]),
        "p95": float(p[1]),
        "p99": float(p[2]),
        "max": float(x.max()),
    }


def _fault_at(plan: Plan, case: int, j: int, table: pa.Table) -> np.ndarray:
    """Onset of fault ``j`` in each run of the table (a random onset is a column)."""
    key = f"faults.{j}.at"
    if any(rf.path == key for rf in plan.random):
        return _col(table, key)
    return np.full(table.num_rows, float(plan.cases[case].faults[j]["at"]))


def _labels(faults: Sequence[Mapping[str, Any]]) -> list[str]:
    from triplex.system.recorders import fault_labels

    class _F:
        def __init__(self, d: Mapping[str, Any]) -> None:
            self.plane, self.channel, self.kind = d["plane"], d["channel"], d["kind"]
            self.label = f"{self.plane}.{self.channel}.{self.kind}"

    return fault_labels([_F(d) for d in faults])


def _reason_key(part: str) -> str:
    part = re.sub(r"after [-+\d.e]+ s >", "after >", part)
    part = re.sub(r"isolation_db [-+\d.einfa]+ <", "isolation_db <", part)
    part = re.sub(r"^\d+ false alarms", "false alarms", part)
    return re.sub(r"fail-passive at [-+\d.e]+ s", "fail-passive", part)


def summarize(plan: Plan, table: pa.Table) -> dict[str, Any]:
    """The summary (plain JSON data) of a campaign's runs table."""
    cases_out = []
    all_ok = True
    failures: list[dict[str, Any]] = []
    case_col = _col(table, "case")
    for c in plan.cases:
        rows = table.filter(pa.array(case_col == c.index))
        n = rows.num_rows
        hours = n * c.duration / 3600.0
        entry: dict[str, Any] = {
            "case": c.index,
            "label": c.label,
            "values": {k: v for k, v in c.values},
            "runs": n,
            "duration_s": c.duration,
            "run_steps": n * plan.steps(c.index),
        }
        faults = []
        for j, (spec, label) in enumerate(zip(c.faults, _labels(c.faults), strict=True)):
            at = _fault_at(plan, c.index, j, rows)
            happened = at < c.duration
            delay = _col(rows, f"{label}.detection_delay")
            det = happened & np.isfinite(delay)
            plane_ch = f"{spec['plane']}.{spec['channel']}"
            iso = _col(rows, f"{plane_ch}.isolated") == 1 if spec["plane"] in PLANES else det
            k, m = int(det.sum()), int(happened.sum())
            ki = int((happened & iso).sum())
            params = {p: spec[p] for p in KINDS[spec["plane"]][spec["kind"]] if p in spec}
            faults.append(
                {
                    "fault": label,
                    "index": j,
                    "params": params,
                    "happened": m,
                    "detected": k,
                    "detection_probability": k / m if m else None,
                    "detection_ci95": list(clopper_pearson(k, m)) if m else None,
                    "isolated": ki,
                    "isolation_probability": ki / m if m else None,
                    "isolation_ci95": list(clopper_pearson(ki, m)) if m else None,
                    "detection_delay_s": _pct(delay[det]),
                }
            )
        entry["faults"] = faults
        from .expect import false_alarms

        fa = false_alarms({k: _col(rows, k) for k in _fa_keys()}) if n else np.zeros(0)
        k_fa = int((fa > 0).sum())
        total = int(fa.sum())
        entry["false_alarms"] = {
            "runs_with_any": k_fa,
            "probability": k_fa / n if n else None,
            "probability_ci95": list(clopper_pearson(k_fa, n)) if n else None,
            "total": total,
            "per_hour": total / hours if hours else None,
            "per_hour_ci95": list(garwood(total, hours)) if hours else None,
            "simulated_hours": hours,
        }
        fs = np.isfinite(_col(rows, "system.failsafe_at"))
        entry["outcome"] = {
            "failsafe_runs": int(fs.sum()),
            "failsafe_ci95": list(clopper_pearson(int(fs.sum()), n)) if n else None,
            "plane_failed_runs": {
                p: int(np.isfinite(_col(rows, f"{p}.failed_at")).sum()) for p in PLANES
            },
        }
        db = _col(rows, "isolation_db")
        fin = db[np.isfinite(db)]
        entry["isolation_db"] = {
            "mean": float(fin.mean()) if fin.size else None,
            "p5": float(np.percentile(fin, 5)) if fin.size else None,
            "min": float(fin.min()) if fin.size else None,
            "nan_runs": int((~np.isfinite(db)).sum()),
        }
        passed = _col(rows, "passed").astype(bool)
        reasons = rows.column("reason").to_pylist() if n else []
        run_ids = rows.column("run_id").to_pylist() if n else []
        groups: dict[str, dict[str, Any]] = {}
        for ok, why, rid in zip(passed, reasons, run_ids, strict=True):
            if ok:
                continue
            for part in str(why).split("; "):
                g = groups.setdefault(_reason_key(part), {"runs": 0, "example_run_id": rid})
                g["runs"] += 1
        entry["passed_runs"] = int(passed.sum())
        entry["passed"] = bool(passed.all()) and n == plan.seeds
        entry["failed_expectations"] = [
            {"expectation": k, **v}
            for k, v in sorted(groups.items(), key=lambda kv: -kv[1]["runs"])
        ]
        all_ok &= entry["passed"]
        failures += [{"case": c.index, **f} for f in entry["failed_expectations"]]
        cases_out.append(entry)
    runs = int(table.num_rows)
    return {
        "name": plan.name,
        "campaign_hash": plan.campaign_hash,
        "entropy": str(plan.entropy),
        "runs": runs,
        "complete": runs == plan.runs,
        "passed": bool(all_ok) and runs == plan.runs,
        "confidence": CONFIDENCE,
        "cases": cases_out,
        "failures": failures,
        "min_detectable": min_detectable(plan, cases_out),
    }


def _fa_keys() -> list[str]:
    return [f"{p}.{c}.false_alarms" for p in PLANES for c in (1, 2, 3)]


def min_detectable(plan: Plan, cases: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The smallest swept size of each fault kind at which detection is sure enough.

    Cases with one fault of a sized kind (:data:`SIZE_PARAMS`) are grouped by everything but
    that size; in each group with two sizes or more, the minimum detectable size is the smallest
    ``|size|`` for which that size and every larger one have a detection probability whose lower
    95 % bound is at least :data:`MIN_DETECTABLE_BOUND` (None if no size in the sweep is).
    """
    groups: dict[str, list[tuple[float, float, dict[str, Any]]]] = {}
    for c, entry in zip(plan.cases, cases, strict=True):
        if len(c.faults) != 1 or not entry["faults"]:
            continue
        spec = c.faults[0]
        param = SIZE_PARAMS.get((spec["plane"], spec["kind"]))
        if param is None or any(rf.fault == 0 and rf.field == param for rf in plan.random):
            continue
        f = entry["faults"][0]
        if f["detection_ci95"] is None:
            continue
        rest = {k: v for k, v in spec.items() if k != param}
        others = [(k, v) for k, v in c.values if not k.startswith("faults.0")]
        key = repr((sorted(rest.items()), others, c.duration))
        groups.setdefault(key, []).append((abs(float(spec[param])), f["detection_ci95"][0], spec))
    out = []
    for items in groups.values():
        sizes = sorted({s for s, _, _ in items})
        if len(sizes) < 2:
            continue
        items.sort(key=lambda t: t[0])
        sizes = [s for s, _, _ in items]  # one per case (a +size and a -size are two)
        best = None
        for i in range(len(items)):
            if all(lo >= MIN_DETECTABLE_BOUND for _, lo, _ in items[i:]):
                best = items[i][0]
                break
        spec = items[0][2]
        param = SIZE_PARAMS[(spec["plane"], spec["kind"])]
        unit = KINDS[spec["plane"]][spec["kind"]][param].unit
        out.append(
            {
                "fault": f"{spec['plane']}.{spec['channel']}.{spec['kind']}",
                "param": param,
                "unit": unit,
                "sizes": sizes,
                "detection_lower95": [lo for _, lo, _ in items],
                "min_detectable": best,
                "criterion": f"lower 95 % bound of P(detect) >= {MIN_DETECTABLE_BOUND} at this "
                "size and every larger one swept",
            }
        )
    return out


def worst_runs(plan: Plan, table: pa.Table) -> list[tuple[int, int]]:
    """The worst run of each case: a failed run first, then the lowest ``isolation_db``
    (NaN counts as lowest), then the smallest run number."""
    out = []
    case = _col(table, "case")
    run = _col(table, "run")
    passed = _col(table, "passed").astype(bool) if table.num_rows else np.zeros(0, bool)
    db = _col(table, "isolation_db")
    for c in plan.cases:
        sel = np.flatnonzero(case == c.index)
        if sel.size == 0:
            continue
        score = np.where(np.isfinite(db[sel]), db[sel], -np.inf)
        order = np.lexsort((run[sel], score, passed[sel]))
        out.append((c.index, int(run[sel][order[0]])))
    return out


def _f(x: Any, fmt: str = ".3g") -> str:
    return "-" if x is None else format(x, fmt)


def format_summary(summary: Mapping[str, Any]) -> str:
    """The terminal table: one line per case and fault."""
    head = (
        f"{'case':<34} {'runs':>6} {'fault':<24} {'P(detect) [95% CI]':>24} "
        f"{'delay p50/p99 ms':>17} {'P(FA) upper95':>13} {'fail-pass.':>10} {'iso dB min':>10} "
        f"{'pass':>5}"
    )
    lines = [head, "-" * len(head)]
    for c in summary["cases"]:
        fa = c["false_alarms"]
        fa_hi = _f(fa["probability_ci95"][1], ".2e") if fa["probability_ci95"] else "-"
        iso = _f(c["isolation_db"]["min"], ".1f")
        ok = "yes" if c["passed"] else "NO"
        rows = c["faults"] or [None]
        for i, f in enumerate(rows):
            label = _short_label(c["label"]) if i == 0 else ""
            runs = str(c["runs"]) if i == 0 else ""
            if f is None:
                fault, pd, dl = "(none)", "-", "-"
            else:
                fault = f["fault"]
                ci = f["detection_ci95"]
                pd = f"{f['detection_probability']:.3f} [{ci[0]:.3f}, {ci[1]:.3f}]" if ci else "-"
                d = f["detection_delay_s"]
                dl = f"{d['p50'] * 1e3:.1f}/{d['p99'] * 1e3:.1f}" if d["p50"] is not None else "-"
            fp = str(c["outcome"]["failsafe_runs"])
            tail = f"{fa_hi:>13} {fp:>10} {iso:>10} {ok:>5}" if i == 0 else ""
            lines.append(f"{label:<34} {runs:>6} {fault:<24} {pd:>24} {dl:>17} {tail}".rstrip())
    for m in summary.get("min_detectable", []):
        lines.append(
            f"minimum detectable {m['fault']} {m['param']}: {_f(m['min_detectable'])} {m['unit']}"
            f" (swept {', '.join(_f(s) for s in m['sizes'])})"
        )
    verdict = "PASSED" if summary["passed"] else "FAILED"
    lines.append(f"{summary['name']}: {verdict} ({summary['runs']} runs)")
    for f in summary["failures"][:10]:
        lines.append(
            f"  case {f['case']}: {f['expectation']} in {f['runs']} run(s), e.g. run "
            f"{f['example_run_id']}"
        )
    return "\n".join(lines)


def _short_label(label: str) -> str:
    label = re.sub(r"^faults\.\d+=", "", label)  # a grid over whole faults: the fault is the case
    return label if len(label) <= 34 else label[:31] + "..."
