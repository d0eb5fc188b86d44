"""A campaign's summary: per case rates with exact bounds, delays, isolation, pass or fail.

:func:`summarize` reads the runs table (:func:`triplex.campaign.results.read_runs`) and gives,
per case (its steps: :func:`_fault_entries`, :func:`_wrong_isolation`, :func:`_false_alarm_entry`,
:func:`_outcome_entry`, :func:`_isolation_db_entry`, :func:`_expectation_entry`):

- for each fault (``plane.channel.kind``): the runs in which it happened (onset before the end),
  the detection probability with its exact Clopper-Pearson interval (:func:`clopper_pearson`:
  zero detections in ``n`` runs read as ``[0, 1 - 0.025^(1/n)]`` two-sided 95 %, not as zero),
  the isolation probability, and the detection and isolation delays' percentiles 50/95/99 and
  maximum (s) over the runs that detected (isolated) it after its onset;
- P(a healthy unit wrongly isolated) (:func:`_wrong_isolation`): the runs in which a plane
  isolated a channel's unit that had no fault of its own under way at that time, per unit, per
  plane and for any unit, with bounds;
- false alarms (flags rising before the unit's own fault) for the whole case, per plane and per
  unit: the runs with any, P(a run has one) with bounds, the count and the count per hour of
  simulated time with the exact (Garwood) Poisson interval (:func:`garwood`);
- the runs that went fail-passive (``system.failsafe_at``), with bounds, and those in which each
  plane declared it failed (``p.failed_at``);
- ``isolation_db`` at the end of the runs: mean, 5th percentile, minimum; the same of
  ``isolation_db_recovered`` (1 s after the last isolation; its NaN runs are those that
  isolated nothing, or too late in the run to measure it);
- the runs that met ``expect:`` and, for those that did not, each failed expectation with its
  count and a run id to replay;

and, for the campaign, pass or fail and the minimum detectable size of each fault kind whose
size the grid sweeps (:func:`min_detectable`). :func:`format_summary` is the terminal table.

**Intervals.** Every interval ``*_ci`` is at the campaign's :class:`~triplex.campaign.options.
SummaryOptions` (``plan.summary``: confidence level, two-sided or a one-sided lower or upper
bound), stated once at the top of the summary as ``"interval"`` (e.g. ``"two-sided 95 %"``).
The keys ``*_ci95`` are the exact two-sided 95 % intervals whatever the options: what
summaries have always held, kept for their readers.

>>> lo, hi = clopper_pearson(0, 1000)
>>> lo, round(hi, 5)
(0.0, 0.00368)
>>> round(clopper_pearson(0, 1000, sided="upper")[1], 5)  # all 5 % in one tail
0.00299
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
from triplex.rare.estimate import Estimate, weighted_estimate
from triplex.rare.signature import SignatureTilt

from .options import SummaryOptions
from .plan import Case, Plan, case_miss, case_tilt, pilot_entropy

__all__ = [
    "SIZE_PARAMS",
    "case_name",
    "clopper_pearson",
    "format_summary",
    "garwood",
    "interval_label",
    "min_detectable",
    "quantity",
    "summarize",
    "worst_runs",
]

CONFIDENCE = 0.95
"""The level of the ``*_ci95`` keys (two-sided), and the default of :class:`SummaryOptions`."""

SIZE_PARAMS: Mapping[tuple[str, str], str] = {
    ("sensor", "bias"): "size",
    ("sensor", "drift"): "rate",
    ("sensor", "noise"): "std",
    ("sensor", "intermittent"): "size",
    ("controller", "offset"): "size",
    ("actuator", "drift"): "rate",
}
"""The parameter that sizes each kind (what :func:`min_detectable` sweeps)."""

MIN_DETECTABLE_BOUND = SummaryOptions().detect_target
"""The default target of :func:`min_detectable` (``SummaryOptions.detect_target``)."""

UNITS = tuple(f"{p}.{c}" for p in PLANES for c in (1, 2, 3))
"""The units a plane can isolate: ``plane.channel``."""


def _tails(confidence: float, sided: str) -> tuple[float, float]:
    """The probability left below the lower end and above the upper end (0: that end open)."""
    alpha = 1.0 - confidence
    if sided == "two-sided":
        return alpha / 2.0, alpha / 2.0
    if sided == "lower":
        return alpha, 0.0
    if sided == "upper":
        return 0.0, alpha
    raise ValueError(f"sided: expected two-sided, lower or upper, got {sided!r}")


def clopper_pearson(
    k: int, n: int, confidence: float = CONFIDENCE, sided: str = "two-sided"
) -> tuple[float, float]:
    """Exact binomial interval of ``k`` events in ``n`` trials (beta quantiles).

    ``sided``: ``two-sided`` (``(1 - confidence) / 2`` in each tail), ``lower`` (a one-sided
    lower bound: ``[lo, 1]`` with all of ``1 - confidence`` below ``lo``) or ``upper``
    (``[0, hi]``). With ``k = 0`` the upper end is ``1 - a^(1/n)``, ``a`` the upper tail.
    """
    if n <= 0:
        return (math.nan, math.nan)
    a_lo, a_hi = _tails(confidence, sided)
    lo = 0.0 if k == 0 or a_lo == 0.0 else float(stats.beta.ppf(a_lo, k, n - k + 1))
    hi = 1.0 if k == n or a_hi == 0.0 else float(stats.beta.ppf(1.0 - a_hi, k + 1, n - k))
    return lo, hi


def garwood(
    k: int, exposure: float, confidence: float = CONFIDENCE, sided: str = "two-sided"
) -> tuple[float, float]:
    """Exact Poisson interval of a rate: ``k`` events in ``exposure`` (chi-square quantiles);
    ``sided`` as in :func:`clopper_pearson` (a one-sided lower bound has ``inf`` above)."""
    a_lo, a_hi = _tails(confidence, sided)
    lo = 0.0 if k == 0 or a_lo == 0.0 else float(stats.chi2.ppf(a_lo, 2 * k)) / 2.0
    hi = math.inf if a_hi == 0.0 else float(stats.chi2.ppf(1.0 - a_hi, 2 * k + 2)) / 2.0
    return lo / exposure, hi / exposure


def interval_label(options: SummaryOptions) -> str:
    """How the summary's intervals read: ``two-sided 95 %``, ``one-sided 99 % lower bound``.

    >>> interval_label(SummaryOptions(confidence=0.99, sided="lower"))
    'one-sided 99 % lower bound'
    """
    level = f"{options.confidence * 100:g} %"
    if options.sided == "two-sided":
        return f"two-sided {level}"
    return f"one-sided {level} {options.sided} bound"


def _json_bounds(b: tuple[float, float]) -> list[float | None]:
    """An interval as JSON: an open end (``inf``) is ``None``."""
    return [x if math.isfinite(x) else None for x in b]


def _cp(k: int, n: int, opts: SummaryOptions) -> list[float | None] | None:
    return _json_bounds(clopper_pearson(k, n, opts.confidence, opts.sided)) if n else None


def _cp95(k: int, n: int) -> list[float | None] | None:
    return _json_bounds(clopper_pearson(k, n)) if n else None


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
    """The summary (plain JSON data) of a campaign's runs table, at ``plan.summary``'s
    intervals (see the module docstring)."""
    case_col = _col(table, "case")
    cases_out = [
        _case_entry(plan, c, table.filter(pa.array(case_col == c.index))) for c in plan.cases
    ]
    failures = [{"case": e["case"], **f} for e in cases_out for f in e["failed_expectations"]]
    runs = int(table.num_rows)
    opts = plan.summary
    return {
        "name": plan.name,
        "campaign_hash": plan.campaign_hash,
        "entropy": str(plan.entropy),
        "runs": runs,
        "complete": runs == plan.runs,
        "passed": all(e["passed"] for e in cases_out) and runs == plan.runs,
        "confidence": opts.confidence,
        "sided": opts.sided,
        "interval": interval_label(opts),
        "options": {
            "confidence": opts.confidence,
            "sided": opts.sided,
            "detect_target": opts.detect_target,
            "max_delay": opts.max_delay,
        },
        "cases": cases_out,
        "failures": failures,
        "min_detectable": min_detectable(plan, cases_out),
    }


def _case_entry(plan: Plan, c: Case, rows: pa.Table) -> dict[str, Any]:
    """One case's entry: its identity, then each step's figures."""
    n = rows.num_rows
    entry: dict[str, Any] = {
        "case": c.index,
        "label": c.label,
        "name": case_name(c),
        "values": {k: v for k, v in c.values},
        "runs": n,
        "duration_s": c.duration,
        "run_steps": n * plan.steps(c.index),
        "faults": _fault_entries(plan, c, rows),
        "false_alarms": _false_alarm_entry(rows, n * c.duration / 3600.0, plan.summary),
        "wrong_isolation": _wrong_isolation(plan, c, rows),
        "outcome": _outcome_entry(rows, plan.summary),
        "isolation_db": _isolation_db_entry(rows),
        "isolation_db_recovered": _isolation_db_entry(rows, "isolation_db_recovered"),
    }
    if plan.sampling is not None and n >= 2:
        entry["false_alarms"]["importance"] = _importance_entry(plan, c, rows)
    entry.update(_expectation_entry(rows, plan.seeds))
    return entry


def _estimate_json(e: Estimate) -> dict[str, Any]:
    """A weighted estimate as JSON (:class:`triplex.rare.Estimate`)."""
    ri = e.rate_interval
    return {
        "probability": e.p,
        "probability_ci": _json_bounds(e.interval),
        "probability_upper": e.upper,
        "standard_error": e.se,
        "relative_error": e.rel_error if math.isfinite(e.rel_error) else None,
        "effective_runs": e.ess,
        "effective_event_runs": e.ess_events,
        "largest_weight_share": e.max_share,
        "runs": e.runs,
        "event_runs": e.events,
        "per_hour": e.rate_per_hour,
        "per_hour_ci": None if ri is None else _json_bounds(ri),
        "per_hour_upper": e.rate_upper,
    }


def _weighted(plan: Plan, c: Case, log_weight: np.ndarray, event: np.ndarray) -> dict[str, Any]:
    """P(``event``) over runs of case ``c`` weighted by their ``log_weight``, at the summary's
    confidence, per flight hour from the case's duration; with no event seen, bounded by the
    tilt's bound on a run's weight (``1 / defensive``)."""
    tilt = case_tilt(plan, c.index)
    assert tilt is not None
    bound = tilt.max_weight if math.isfinite(tilt.max_weight) else None
    return _estimate_json(weighted_estimate(
        log_weight, event, confidence=plan.summary.confidence, run_seconds=c.duration,
        weight_bound=bound,
    ))  # fmt: skip


def _importance_entry(plan: Plan, c: Case, rows: pa.Table) -> dict[str, Any]:
    """Under importance sampling (``sampling:``), P(a run has a false alarm) and the rate per
    flight hour weighted by each run's ``log_weight`` (:func:`triplex.rare.weighted_estimate`):
    any plane, and per plane; the counts of the other entries are of the tilted runs. The
    interval is at the summary's confidence (two-sided), the upper bound one-sided; with no
    event seen the bound uses the tilt's bound on a run's weight (``1 / defensive``)."""
    assert plan.sampling is not None
    lw = _col(rows, "log_weight")
    units = {u: _col(rows, f"{u}.false_alarms") > 0 for u in UNITS}

    def est(event: np.ndarray) -> dict[str, Any]:
        return _weighted(plan, c, lw, np.asarray(event, dtype=np.bool_))

    o = plan.sampling
    tilt = case_tilt(plan, c.index)
    if isinstance(tilt, SignatureTilt):
        how: dict[str, Any] = {"kind": "signature", "radius_sigma": tilt.radius,
                               "components": tilt.components, "defensive": o.defensive}  # fmt: skip
    elif o.tilt == "cross-entropy":
        how = _cross_entropy_entry(plan, c)
    else:
        how = {
            "kind": "shift",
            "sensors": list(o.sensors),
            "shift": o.shift,
            "window_s": o.window,
            "start_s": o.start,
            "mirrored": o.mirrored,
            "defensive": o.defensive,
        }
    return {
        "method": o.method,
        "tilt": how,
        "any": est(np.any(list(units.values()), axis=0)),
        "per_plane": {
            p: est(np.any([units[f"{p}.{ch}"] for ch in (1, 2, 3)], axis=0)) for p in PLANES
        },
    }


def _cross_entropy_entry(plan: Plan, c: Case) -> dict[str, Any]:
    """What ``tilt: cross-entropy`` fitted for case ``c``: the fault it aims at, the window in
    which a detection counts and the frames shifted (first and last frames' times, s), the
    shift of each sensor's noise (standard deviations), the stages' levels, the pilot runs a
    stage and in all."""
    assert plan.sampling is not None
    miss = case_miss(plan, c.index)
    fit = plan.sampling.fit(plan.system.monitor, miss, pilot_entropy(plan))
    rate = miss.rate_hz
    return {
        "kind": "cross-entropy",
        "fault": f"sensor.{miss.channel}.{miss.kind}",
        "window_s": [miss.onset / rate, (miss.stop - 1) / rate],
        "shift_s": [miss.onset / rate, (miss.shift_stop - 1) / rate],
        "shift_sigma": [float(v) for v in fit.shift],
        "exchanged": True,
        "levels": [float(v) for v in fit.levels],
        "reached": fit.reached,
        "pilot_runs": plan.sampling.pilot_runs,
        "pilot_runs_total": fit.runs,
        "defensive": plan.sampling.defensive,
    }


def _unit_columns(plane: str, channel: int, rows: pa.Table, name: str) -> np.ndarray:
    """``plane.channel.<name>`` of each run; a channel fault (plane ``channel``) is a fault of
    that channel in every plane: the first plane's time."""
    if plane in PLANES:
        return _col(rows, f"{plane}.{channel}.{name}")
    return np.asarray(np.fmin.reduce([_col(rows, f"{p}.{channel}.{name}") for p in PLANES]))


def _fault_entries(plan: Plan, c: Case, rows: pa.Table) -> list[dict[str, Any]]:
    """Each fault's detection and isolation: counts, probabilities with bounds, delays."""
    opts = plan.summary
    out = []
    for j, (spec, label) in enumerate(zip(c.faults, _labels(c.faults), strict=True)):
        at = _fault_at(plan, c.index, j, rows)
        happened = at < c.duration
        delay = _col(rows, f"{label}.detection_delay")
        det = happened & np.isfinite(delay)
        plane, ch = spec["plane"], spec["channel"]
        iso = _col(rows, f"{plane}.{ch}.isolated") == 1 if plane in PLANES else det
        iso_at = _unit_columns(plane, ch, rows, "isolated_at")
        iso_delay = np.where(happened & (iso_at >= at), iso_at - at, np.nan)
        k, m = int(det.sum()), int(happened.sum())
        ki = int((happened & iso).sum())
        params = {p: spec[p] for p in KINDS[plane][spec["kind"]] if p in spec}
        f: dict[str, Any] = {
            "fault": label,
            "index": j,
            "params": params,
            "happened": m,
            "detected": k,
            "detection_probability": k / m if m else None,
            "detection_ci95": _cp95(k, m),
            "detection_ci": _cp(k, m, opts),
            "isolated": ki,
            "isolation_probability": ki / m if m else None,
            "isolation_ci95": _cp95(ki, m),
            "isolation_ci": _cp(ki, m, opts),
            "detection_delay_s": _pct(delay[det]),
            "isolation_delay_s": _pct(iso_delay[np.isfinite(iso_delay)]),
        }
        if opts.max_delay is not None:
            kd = int((det & (delay <= opts.max_delay)).sum())
            f["detected_in_time"] = kd
            f["detection_in_time_probability"] = kd / m if m else None
            f["detection_in_time_ci"] = _cp(kd, m, opts)
        if plan.sampling is not None and m >= 2:
            in_time = det if opts.max_delay is None else det & (delay <= opts.max_delay)
            f["importance"] = _missed_entry(plan, c, rows, happened, in_time)
        out.append(f)
    return out


def _missed_entry(plan: Plan, c: Case, rows: pa.Table, happened: np.ndarray,
                  in_time: np.ndarray) -> dict[str, Any]:  # fmt: skip
    """Under importance sampling: P(the fault is not detected, within the summary's
    ``max_delay`` if it has one), weighted by each run's ``log_weight``, over the runs in which
    it happened (the tilt's own counts are of the tilted runs)."""
    lw = _col(rows, "log_weight")[happened]
    missed = _weighted(plan, c, lw, ~in_time[happened])
    return {"missed": missed, "within_s": plan.summary.max_delay}


def _own_onsets(plan: Plan, c: Case, rows: pa.Table) -> dict[str, np.ndarray]:
    """Per unit ``plane.channel``, the earliest onset (s) of a fault of its own in each run
    (``inf``: healthy all run); a channel fault is its channel's fault in every plane."""
    onset = {u: np.full(rows.num_rows, np.inf) for u in UNITS}
    for j, spec in enumerate(c.faults):
        at = _fault_at(plan, c.index, j, rows)
        for p in PLANES if spec["plane"] == "channel" else (spec["plane"],):
            u = f"{p}.{spec['channel']}"
            onset[u] = np.minimum(onset[u], at)
    return onset


def _rate(k: int, n: int, opts: SummaryOptions) -> dict[str, Any]:
    return {"runs": k, "probability": k / n if n else None, "ci": _cp(k, n, opts)}


def _wrong_isolation(plan: Plan, c: Case, rows: pa.Table) -> dict[str, Any]:
    """P(a healthy unit wrongly isolated): the runs in which a plane isolated a unit
    (``plane.channel.isolated_at``) before any fault of its own had begun (one that never
    begins leaves it healthy all run), per unit, per plane (any of its three) and for any unit.

    Why "before its own onset" rather than "a unit with no fault in the case": a random onset
    can fall after the isolation, and a unit isolated before its fault began was healthy then.
    """
    n, opts = rows.num_rows, plan.summary
    onset = _own_onsets(plan, c, rows)
    wrong = {}
    for u in UNITS:
        iso_at = _col(rows, f"{u}.isolated_at")
        wrong[u] = np.isfinite(iso_at) & (iso_at < onset[u])
    per_plane = {p: np.logical_or.reduce([wrong[f"{p}.{ch}"] for ch in (1, 2, 3)]) for p in PLANES}
    anyone = np.logical_or.reduce(list(per_plane.values())) if n else np.zeros(0, bool)
    return {
        **_rate(int(anyone.sum()), n, opts),
        "per_plane": {p: _rate(int(w.sum()), n, opts) for p, w in per_plane.items()},
        "per_unit": {u: _rate(int(w.sum()), n, opts) for u, w in wrong.items()},
    }


def _fa_figures(fa: np.ndarray, hours: float, opts: SummaryOptions) -> dict[str, Any]:
    """False alarm counts ``fa`` (one per run): runs with any, P(a run has one), per hour."""
    n = fa.shape[0]
    k, total = int((fa > 0).sum()), int(fa.sum())
    return {
        "runs_with_any": k,
        "probability": k / n if n else None,
        "probability_ci": _cp(k, n, opts),
        "total": total,
        "per_hour": total / hours if hours else None,
        "per_hour_ci": (
            _json_bounds(garwood(total, hours, opts.confidence, opts.sided)) if hours else None
        ),
    }


def _false_alarm_entry(rows: pa.Table, hours: float, opts: SummaryOptions) -> dict[str, Any]:
    """False alarms (a flag rising before the unit's own fault): all planes and channels
    together (with the ``*_ci95`` keys of old), per plane, per unit."""
    from .expect import false_alarms

    n = rows.num_rows
    cols = {k: _col(rows, k) for k in _fa_keys()}
    fa = false_alarms(cols) if n else np.zeros(0)
    k_fa, total = int((fa > 0).sum()), int(fa.sum())
    out: dict[str, Any] = {
        "runs_with_any": k_fa,
        "probability": k_fa / n if n else None,
        "probability_ci95": _cp95(k_fa, n),
        "total": total,
        "per_hour": total / hours if hours else None,
        "per_hour_ci95": _json_bounds(garwood(total, hours)) if hours else None,
        "simulated_hours": hours,
    }
    out.update({k: v for k, v in _fa_figures(fa, hours, opts).items() if k.endswith("_ci")})
    per_unit = {u: cols[f"{u}.false_alarms"] for u in UNITS}
    out["per_plane"] = {
        p: _fa_figures(np.sum([per_unit[f"{p}.{ch}"] for ch in (1, 2, 3)], axis=0), hours, opts)
        for p in PLANES
    }
    out["per_unit"] = {u: _fa_figures(x, hours, opts) for u, x in per_unit.items()}
    return out


def _outcome_entry(rows: pa.Table, opts: SummaryOptions) -> dict[str, Any]:
    """The runs that went fail-passive, and those in which each plane declared it failed."""
    n = rows.num_rows
    k = int(np.isfinite(_col(rows, "system.failsafe_at")).sum())
    return {
        "failsafe_runs": k,
        "failsafe_ci95": _cp95(k, n),
        "failsafe_ci": _cp(k, n, opts),
        "plane_failed_runs": {
            p: int(np.isfinite(_col(rows, f"{p}.failed_at")).sum()) for p in PLANES
        },
    }


def _isolation_db_entry(rows: pa.Table, name: str = "isolation_db") -> dict[str, Any]:
    """``isolation_db`` (or ``name``) of the runs: mean, 5th percentile, minimum, NaN runs."""
    db = _col(rows, name)
    fin = db[np.isfinite(db)]
    return {
        "mean": float(fin.mean()) if fin.size else None,
        "p5": float(np.percentile(fin, 5)) if fin.size else None,
        "min": float(fin.min()) if fin.size else None,
        "nan_runs": int((~np.isfinite(db)).sum()),
    }


def _expectation_entry(rows: pa.Table, seeds: int) -> dict[str, Any]:
    """The runs that met ``expect:``; each failed expectation with its count and a run id."""
    n = rows.num_rows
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
    return {
        "passed_runs": int(passed.sum()),
        "passed": bool(passed.all()) and n == seeds,
        "failed_expectations": [
            {"expectation": k, **v}
            for k, v in sorted(groups.items(), key=lambda kv: -kv[1]["runs"])
        ],
    }


def _fa_keys() -> list[str]:
    return [f"{u}.false_alarms" for u in UNITS]


def min_detectable(plan: Plan, cases: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The smallest swept size of each fault kind at which detection is sure enough.

    Cases with one fault of a sized kind (:data:`SIZE_PARAMS`) are grouped by everything but
    that size; in each group with two sizes or more, the minimum detectable size is the smallest
    ``|size|`` for which that size and every larger one have a detection probability whose
    interval (``plan.summary``'s level and sidedness) has its lower end at least
    ``plan.summary.detect_target`` (None if no size in the sweep has). With
    ``plan.summary.max_delay`` set, a run counts as detected only if its detection delay is at
    most that. ``detection_lower95`` keeps the two-sided 95 % lower ends of P(detect) (any
    delay), what this gave before the options.
    """
    opts = plan.summary
    key_ci = "detection_ci" if opts.max_delay is None else "detection_in_time_ci"
    groups: dict[str, list[tuple[float, float, float, dict[str, Any]]]] = {}
    for c, entry in zip(plan.cases, cases, strict=True):
        if len(c.faults) != 1 or not entry["faults"]:
            continue
        spec = c.faults[0]
        param = SIZE_PARAMS.get((spec["plane"], spec["kind"]))
        if param is None or any(rf.fault == 0 and rf.field == param for rf in plan.random):
            continue
        f = entry["faults"][0]
        if f[key_ci] is None:
            continue
        rest = {k: v for k, v in spec.items() if k != param}
        others = [(k, v) for k, v in c.values if not k.startswith("faults.0")]
        key = repr((sorted(rest.items()), others, c.duration))
        item = (abs(float(spec[param])), f[key_ci][0], f["detection_ci95"][0], spec)
        groups.setdefault(key, []).append(item)
    return [m for items in groups.values() if (m := _min_detectable_of(items, opts))]


def _min_detectable_of(
    items: list[tuple[float, float, float, dict[str, Any]]], opts: SummaryOptions
) -> dict[str, Any] | None:
    """One group's minimum detectable size (None for a group of fewer than two sizes)."""
    if len({s for s, _, _, _ in items}) < 2:
        return None
    items.sort(key=lambda t: t[0])
    best = None
    for i in range(len(items)):
        if all(lo >= opts.detect_target for _, lo, _, _ in items[i:]):
            best = items[i][0]
            break
    spec = items[0][3]
    param = SIZE_PARAMS[(spec["plane"], spec["kind"])]
    within = "" if opts.max_delay is None else f" within {opts.max_delay:g} s of the onset"
    return {
        "fault": f"{spec['plane']}.{spec['channel']}.{spec['kind']}",
        "param": param,
        "unit": KINDS[spec["plane"]][spec["kind"]][param].unit,
        "sizes": [s for s, _, _, _ in items],  # one per case (a +size and a -size are two)
        "detection_lower95": [lo95 for _, _, lo95, _ in items],
        "detection_lower": [lo for _, lo, _, _ in items],
        "min_detectable": best,
        "target": opts.detect_target,
        "max_delay_s": opts.max_delay,
        "criterion": f"lower end of the {interval_label(opts)} interval on P(detect{within}) "
        f">= {opts.detect_target:g} at this size and every larger one swept",
    }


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


_PREFIXED = {"m": ("µm", 1e6), "m/s": ("µm/s", 1e6)}
"""Units shown scaled: a sensor fault of 2.5e-6 m reads ``2.5 µm``."""


def quantity(name: str, value: Any, unit: str | None) -> str:
    """``name value unit``, readable: ``rate 5 mA/s``, ``size 2.5 µm``, ``bit 3``.

    >>> quantity("size", 2.5e-6, "m"), quantity("rate", 5.0, "mA/s"), quantity("bit", 3, "bit")
    ('size 2.5 µm', 'rate 5 mA/s', 'bit 3')
    """
    if not isinstance(value, int | float) or isinstance(value, bool):
        return f"{name} {value}"
    v = float(value)
    if unit in _PREFIXED and v != 0.0 and abs(v) < 0.1:
        unit, scale = _PREFIXED[unit]
        v *= scale
    shown = f"{v:.6g}"
    if unit in (None, "", "1", "+1/-1", name):
        return f"{name} {shown}"
    return f"{name} {shown} {unit}"


def _fault_param_unit(spec: Mapping[str, Any], param: str) -> str | None:
    if param == "at":
        return "s"
    kind = KINDS.get(spec.get("plane", ""), {}).get(spec.get("kind", ""), {})
    return kind[param].unit if param in kind else None


def case_name(c: Case) -> str:
    """A case's readable name: each swept value as ``name value unit`` (``rate 5 mA/s``; a
    whole swept fault as ``sensor.1.bias size 2.5 µm``), the fault named when the case has
    several; ``c.label`` for a case without a grid."""
    if not c.values:
        return c.label
    parts = []
    for path, v in c.values:
        m = re.fullmatch(r"faults\.(\d+)(?:\.(\w+))?", path)
        if m is None or int(m.group(1)) >= len(c.faults):
            last = path.rsplit(".", 1)[-1]
            parts.append(quantity(last, v, "s" if path == "duration" else None))
            continue
        spec = c.faults[int(m.group(1))]
        fault = f"{spec['plane']}.{spec['channel']}.{spec['kind']}"
        if m.group(2) is None:  # a whole fault: its parameters
            params = [p for p in KINDS[spec["plane"]][spec["kind"]] if p in spec]
            parts.append(
                " ".join(
                    [fault] + [quantity(p, spec[p], _fault_param_unit(spec, p)) for p in params]
                )
            )
            continue
        q = quantity(m.group(2), v, _fault_param_unit(spec, m.group(2)))
        parts.append(q if len(c.faults) == 1 else f"{fault} {q}")
    return ", ".join(parts)


def _f(x: Any, fmt: str = ".3g") -> str:
    return "-" if x is None else format(x, fmt)


def _names(summary: Mapping[str, Any]) -> list[str]:
    """The cases' names, made distinct: a name two cases share gets its case number."""
    names = [str(c.get("name", c["label"])) for c in summary["cases"]]
    seen = {n: names.count(n) for n in names}
    return [
        n if seen[n] == 1 else f"{n} (case {c['case']})"
        for n, c in zip(names, summary["cases"], strict=True)
    ]


def format_summary(summary: Mapping[str, Any]) -> str:
    """The terminal table: one line per case and fault, each case by its readable name in
    full (:func:`case_name`), the intervals at the summary's level (said in the header)."""
    names = _names(summary)
    wide = max([4] + [len(n) for n in names])
    level = summary.get("interval", "two-sided 95 %")
    pd_head = f"P(detect) [{level.replace(' bound', '')}]"
    head = (
        f"{'case':<{wide}} {'runs':>6} {'fault':<24} {pd_head:>28} "
        f"{'delay p50/p99 ms':>17} {'P(FA) upper':>11} {'wrong iso':>9} {'fail-pass.':>10} "
        f"{'iso dB min':>10} {'pass':>5}"
    )
    lines = [head, "-" * len(head)]
    for c, name in zip(summary["cases"], names, strict=True):
        fa = c["false_alarms"]
        fa_ci = fa.get("probability_ci", fa["probability_ci95"])
        tail = (
            f"{_f(fa_ci and fa_ci[1], '.2e'):>11} "
            f"{_f(c.get('wrong_isolation', {}).get('runs')):>9} "
            f"{c['outcome']['failsafe_runs']:>10} {_f(c['isolation_db']['min'], '.1f'):>10} "
            f"{'yes' if c['passed'] else 'NO':>5}"
        )
        for i, f in enumerate(c["faults"] or [None]):
            fault, pd, dl = "(none)", "-", "-"
            if f is not None:
                fault = f["fault"]
                ci = f.get("detection_ci", f["detection_ci95"])
                if ci:
                    pd = (
                        f"{f['detection_probability']:.3f} [{_f(ci[0], '.3f')}, {_f(ci[1], '.3f')}]"
                    )
                d = f["detection_delay_s"]
                dl = f"{d['p50'] * 1e3:.1f}/{d['p99'] * 1e3:.1f}" if d["p50"] is not None else "-"
            first = i == 0
            lines.append(
                f"{name if first else '':<{wide}} {str(c['runs']) if first else '':>6} "
                f"{fault:<24} {pd:>28} {dl:>17} {tail if first else ''}".rstrip()
            )
    for m in summary.get("min_detectable", []):
        lines.append(
            f"minimum detectable {m['fault']} {m['param']}: {_f(m['min_detectable'])} {m['unit']}"
            f" (swept {', '.join(_f(s) for s in m['sizes'])}; "
            f"{m.get('criterion', 'lower 95 % bound >= 0.9')})"
        )
    for c, name in zip(summary["cases"], names, strict=True):
        imp = c["false_alarms"].get("importance")
        if imp:
            a = imp["any"]
            ci = a["probability_ci"]
            few = a["effective_event_runs"] < 10
            lines.append(
                f"{name}: importance-sampled P(false alarm per run) {_f(a['probability'], '.3g')}"
                f" [{_f(ci[0], '.3g')}, {_f(ci[1], '.3g')}], per flight hour upper "
                f"{_f(a['per_hour_upper'], '.3g')}; {_f(a['effective_event_runs'], '.1f')} "
                f"effective of {a['event_runs']} event runs"
                + (" (fewer than 10: not to be relied on)" if few else "")
            )
        for f in c["faults"]:
            fi = f.get("importance")
            if not fi:
                continue
            m, within = fi["missed"], fi["within_s"]
            ci, few = m["probability_ci"], m["effective_event_runs"] < 10
            lines.append(
                f"{name}: importance-sampled P({f['fault']} not detected"
                + ("" if within is None else f" within {within:g} s")
                + f") {_f(m['probability'], '.3g')} [{_f(ci[0], '.3g')}, {_f(ci[1], '.3g')}]; "
                f"{_f(m['effective_event_runs'], '.1f')} effective of {m['event_runs']} event runs"
                + (" (fewer than 10: not to be relied on)" if few else "")
            )
        tilt = (imp or {}).get("tilt", {})
        if tilt.get("kind") == "cross-entropy" and not tilt["reached"]:
            lines.append(
                f"{name}: the cross-entropy fit stopped short of the miss after "
                f"{len(tilt['levels'])} stages (level {_f(tilt['levels'][-1], '.3g')} of -1): "
                "the estimate is unbiased, its tilt poor"
            )
    verdict = "PASSED" if summary["passed"] else "FAILED"
    lines.append(f"{summary['name']}: {verdict} ({summary['runs']} runs; intervals {level})")
    for f in summary["failures"][:10]:
        lines.append(
            f"  case {f['case']}: {f['expectation']} in {f['runs']} run(s), e.g. run "
            f"{f['example_run_id']}"
        )
    return "\n".join(lines)
