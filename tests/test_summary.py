"""The summary's statistics at their boundaries: exact intervals one- and two-sided (k = 0,
k = n, the closed forms), P(healthy unit wrongly isolated), isolation delays, false alarms per
plane and unit, the minimum detectable size within a delay bound, and the readable table.

Every table here is made by hand (no simulation): about 3 s in all.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pytest
from scipy import stats

from faults.model import PLANES
from triplex.campaign.options import SummaryOptions
from triplex.campaign.plan import Plan, load_plan
from triplex.campaign.summary import (
    UNITS,
    case_name,
    clopper_pearson,
    format_summary,
    garwood,
    interval_label,
    summarize,
)

SWEEP = """\
name: t
duration: 1.0
faults:
  - {plane: sensor, channel: 1, kind: bias, at: 0.5, size: 1.0e-5}
sweep:
  seeds: 4
  grid: {faults.0.size: [1.0e-5, 2.0e-5]}
"""


def _plan(tmp_path: Path, text: str = SWEEP, **opts: Any) -> Plan:
    f = tmp_path / "c.yaml"
    f.write_text(text)
    plan = load_plan(f)
    return dataclasses.replace(plan, summary=SummaryOptions(**opts)) if opts else plan


def _table(plan: Plan, cols: dict[str, list[float]] | None = None) -> pa.Table:
    """Every run of ``plan`` healthy and passed; ``cols`` overrides columns (all runs, in
    run-id order)."""
    n = plan.runs
    data: dict[str, Any] = {
        "case": [plan.locate(i)[0] for i in range(n)],
        "run": [plan.locate(i)[1] for i in range(n)],
        "run_id": list(range(n)),
        "passed": [True] * n,
        "reason": [""] * n,
        "isolation_db": [80.0] * n,
        "system.failsafe_at": [math.nan] * n,
    }
    for u in UNITS:
        data[f"{u}.isolated_at"] = [math.nan] * n
        data[f"{u}.isolated"] = [0.0] * n
        data[f"{u}.false_alarms"] = [0.0] * n
    for p in PLANES:
        data[f"{p}.failed_at"] = [math.nan] * n
    data["sensor.1.bias.detection_delay"] = [math.nan] * n
    data.update(cols or {})
    return pa.table(data)


# -- exact intervals ------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 7, 60, 1000])
def test_zero_events_upper_end_is_the_closed_form_one_and_two_sided(n: int) -> None:
    alpha = 0.05
    assert clopper_pearson(0, n) == (0.0, pytest.approx(1 - (alpha / 2) ** (1 / n), rel=1e-12))
    lo, hi = clopper_pearson(0, n, 0.95, "upper")
    assert lo == 0.0 and hi == pytest.approx(1 - alpha ** (1 / n), rel=1e-12)
    assert clopper_pearson(0, n, 0.95, "lower") == (0.0, 1.0)  # nothing below 0 to exclude


@pytest.mark.parametrize("n", [1, 7, 60, 1000])
def test_all_events_lower_end_is_the_closed_form_one_and_two_sided(n: int) -> None:
    alpha = 0.01
    assert clopper_pearson(n, n, 0.99) == (pytest.approx((alpha / 2) ** (1 / n), rel=1e-12), 1.0)
    lo, hi = clopper_pearson(n, n, 0.99, "lower")
    assert lo == pytest.approx(alpha ** (1 / n), rel=1e-12) and hi == 1.0
    assert clopper_pearson(n, n, 0.99, "upper") == (0.0, 1.0)


@pytest.mark.parametrize(("k", "n"), [(1, 10), (3, 10), (9, 10), (17, 60)])
def test_one_sided_bounds_are_scipys_exact_one_sided_intervals(k: int, n: int) -> None:
    lower = stats.binomtest(k, n, alternative="greater").proportion_ci(0.9)
    upper = stats.binomtest(k, n, alternative="less").proportion_ci(0.9)
    assert clopper_pearson(k, n, 0.9, "lower") == (pytest.approx(lower.low, rel=1e-9), 1.0)
    assert clopper_pearson(k, n, 0.9, "upper") == (0.0, pytest.approx(upper.high, rel=1e-9))
    # one-sided 90 % ends are the two-sided 80 % interval's ends (all 10 % in one tail)
    two = clopper_pearson(k, n, 0.8)
    assert clopper_pearson(k, n, 0.9, "lower")[0] == pytest.approx(two[0], rel=1e-12)
    assert clopper_pearson(k, n, 0.9, "upper")[1] == pytest.approx(two[1], rel=1e-12)


def test_garwood_zero_events_is_the_closed_form_one_and_two_sided() -> None:
    # chi2 with 2 degrees of freedom: the 1 - a quantile is -2 ln a
    assert garwood(0, 2.0) == (0.0, pytest.approx(-math.log(0.025) / 2.0, rel=1e-12))
    assert garwood(0, 2.0, 0.95, "upper") == (0.0, pytest.approx(-math.log(0.05) / 2.0, rel=1e-12))
    assert garwood(0, 2.0, 0.95, "lower") == (0.0, math.inf)
    lo, hi = garwood(4, 1.0, 0.95, "lower")
    assert lo == pytest.approx(stats.chi2.ppf(0.05, 8) / 2.0, rel=1e-12) and hi == math.inf


def test_interval_labels_say_level_and_sidedness() -> None:
    assert interval_label(SummaryOptions()) == "two-sided 95 %"
    assert interval_label(SummaryOptions(0.99, "upper")) == "one-sided 99 % upper bound"
    assert interval_label(SummaryOptions(0.9, "lower")) == "one-sided 90 % lower bound"


# -- the summary ----------------------------------------------------------------------------


def test_intervals_follow_the_options_and_the_ci95_keys_stay_two_sided_95(
    tmp_path: Path,
) -> None:
    plan = _plan(tmp_path)
    delay = [0.01] * 4 + [0.02, math.nan, math.nan, math.nan]  # case 0: 4/4, case 1: 1/4
    s = summarize(plan, _table(plan, {"sensor.1.bias.detection_delay": delay}))
    assert s["interval"] == "two-sided 95 %" and s["confidence"] == 0.95
    f0, f1 = s["cases"][0]["faults"][0], s["cases"][1]["faults"][0]
    assert f0["detection_ci"] == f0["detection_ci95"] == list(clopper_pearson(4, 4))
    assert f1["detection_ci"] == list(clopper_pearson(1, 4))
    one = _plan(tmp_path, confidence=0.99, sided="lower")
    s = summarize(one, _table(one, {"sensor.1.bias.detection_delay": delay}))
    assert s["interval"] == "one-sided 99 % lower bound" and s["sided"] == "lower"
    f1 = s["cases"][1]["faults"][0]
    assert f1["detection_ci95"] == list(clopper_pearson(1, 4))
    assert f1["detection_ci"] == [pytest.approx(1 - 0.99 ** (1 / 4), rel=1e-12), 1.0]
    # a one-sided lower bound on a rate has no upper end: None in JSON, not Infinity
    assert s["cases"][0]["false_alarms"]["per_hour_ci"][1] is None


def test_a_unit_isolated_before_its_own_fault_began_is_wrongly_isolated(tmp_path: Path) -> None:
    plan = _plan(tmp_path)
    n = plan.runs
    at = 0.5  # sensor.1's fault onset
    iso = {u: [math.nan] * n for u in UNITS}
    iso["sensor.1"][:3] = [at, np.nextafter(at, -math.inf), np.nextafter(at, math.inf)]
    iso["sensor.2"][0] = 0.9  # no fault of its own: wrong whenever
    iso["actuator.3"][2] = 0.1
    iso["actuator.3"][5] = 0.1  # case 1, run 1
    cols = {f"{u}.isolated_at": v for u, v in iso.items()}
    s = summarize(plan, _table(plan, cols))
    w0, w1 = s["cases"][0]["wrong_isolation"], s["cases"][1]["wrong_isolation"]
    assert w0["per_unit"]["sensor.1"]["runs"] == 1  # only the one just before the onset
    assert w0["per_unit"]["sensor.2"]["runs"] == 1
    assert w0["per_plane"]["sensor"]["runs"] == 2  # runs 0 and 1
    assert w0["per_plane"]["actuator"]["runs"] == 1
    assert w0["per_plane"]["controller"] == {
        "runs": 0,
        "probability": 0.0,
        "ci": list(clopper_pearson(0, 4)),
    }
    assert w0["runs"] == 3 and w0["probability"] == 0.75
    assert w0["ci"] == list(clopper_pearson(3, 4))
    assert w1["runs"] == 1 and w1["per_unit"]["actuator.3"]["runs"] == 1


def test_a_channel_fault_is_its_channels_own_fault_in_every_plane(tmp_path: Path) -> None:
    text = SWEEP.replace(
        "- {plane: sensor, channel: 1, kind: bias, at: 0.5, size: 1.0e-5}",
        "- {plane: sensor, channel: 1, kind: bias, at: 0.5, size: 1.0e-5}\n"
        "  - {plane: channel, channel: 3, kind: kill, at: 0.4}",
    )
    plan = _plan(tmp_path, text)
    n = plan.runs
    cols = {f"{p}.3.isolated_at": [0.4] + [math.nan] * (n - 1) for p in PLANES}
    cols["controller.3.isolated_at"][1] = np.nextafter(0.4, 0.0)
    w = summarize(plan, _table(plan, cols))["cases"][0]["wrong_isolation"]
    assert w["runs"] == 1 and w["per_unit"]["controller.3"]["runs"] == 1


def test_isolation_recovered_is_summarised_as_isolation_db_is(tmp_path: Path) -> None:
    plan = _plan(tmp_path)
    n = plan.runs  # 8: 4 per case
    rec = [50.0, 30.0, math.nan, 45.0] + [math.nan] * 4
    s = summarize(plan, _table(plan, {"isolation_db_recovered": rec}))
    fin = np.array([50.0, 30.0, 45.0])
    assert s["cases"][0]["isolation_db_recovered"] == {
        "mean": float(fin.mean()),
        "p5": float(np.percentile(fin, 5)),
        "min": 30.0,
        "nan_runs": 1,
    }
    assert s["cases"][1]["isolation_db_recovered"]["nan_runs"] == n // 2
    # a results table written before the metric existed: every run NaN, no error
    old = summarize(plan, _table(plan))["cases"][0]["isolation_db_recovered"]
    assert old == {"mean": None, "p5": None, "min": None, "nan_runs": n // 2}


def test_isolation_delays_are_percentiles_of_isolated_at_minus_the_onset(tmp_path: Path) -> None:
    plan = _plan(tmp_path)
    n = plan.runs
    iso_at = [0.51, 0.53, 0.49, math.nan] + [0.6] * 4  # 0.49: before the onset, not counted
    cols = {"sensor.1.isolated_at": iso_at, "sensor.1.isolated": [1.0] * 3 + [0.0] + [1.0] * 4}
    s = summarize(plan, _table(plan, cols))
    d0 = s["cases"][0]["faults"][0]["isolation_delay_s"]
    x = np.array([0.51, 0.53]) - 0.5
    assert d0 == {
        "p50": float(np.percentile(x, 50)),
        "p95": float(np.percentile(x, 95)),
        "p99": float(np.percentile(x, 99)),
        "max": float(x.max()),
    }
    assert s["cases"][0]["faults"][0]["isolated"] == 3
    assert s["cases"][1]["faults"][0]["isolation_delay_s"]["max"] == pytest.approx(0.1)
    assert n == 8


def test_false_alarms_per_plane_and_unit(tmp_path: Path) -> None:
    plan = _plan(tmp_path)
    n = plan.runs
    fa = {u: [0.0] * n for u in UNITS}
    fa["controller.2"][0] = 3.0
    fa["controller.1"][0] = 1.0
    fa["actuator.1"][1] = 1.0
    cols = {f"{u}.false_alarms": v for u, v in fa.items()}
    s = summarize(plan, _table(plan, cols))
    f = s["cases"][0]["false_alarms"]
    hours = 4 * 1.0 / 3600.0
    assert f["total"] == 5 and f["runs_with_any"] == 2
    assert f["per_plane"]["controller"]["total"] == 4
    assert f["per_plane"]["controller"]["runs_with_any"] == 1
    assert f["per_plane"]["actuator"]["probability"] == 0.25
    assert f["per_plane"]["actuator"]["probability_ci"] == list(clopper_pearson(1, 4))
    assert f["per_unit"]["controller.2"]["total"] == 3
    assert f["per_unit"]["controller.2"]["per_hour"] == 3 / hours
    assert f["per_unit"]["controller.2"]["per_hour_ci"] == list(garwood(3, hours))
    assert f["per_unit"]["sensor.3"]["runs_with_any"] == 0
    assert s["cases"][1]["false_alarms"]["total"] == 0


def _min_det(tmp_path: Path, delays: list[float], **opts: Any) -> dict[str, Any]:
    plan = _plan(tmp_path, SWEEP.replace("seeds: 4", "seeds: 30"), **opts)
    s = summarize(plan, _table(plan, {"sensor.1.bias.detection_delay": delays}))
    (m,) = s["min_detectable"]
    return m


def test_min_detectable_counts_a_detection_within_max_delay_only(tmp_path: Path) -> None:
    bound = 0.05
    # case 0 (size 1e-5): 30 of 30 detected, one of them just past the bound; case 1: all at it
    late = [0.01] * 29 + [np.nextafter(bound, math.inf)] + [bound] * 30
    top = clopper_pearson(30, 30)[0]  # 0.025^(1/30) = 0.884
    m = _min_det(tmp_path, late, detect_target=top)
    assert m["min_detectable"] == 1e-5 and m["max_delay_s"] is None
    m = _min_det(tmp_path, late, detect_target=top, max_delay=bound)
    assert m["min_detectable"] == 2e-5  # case 0 has 29 in time
    assert m["detection_lower"] == [clopper_pearson(29, 30)[0], top]
    assert m["detection_lower95"] == [top, top]  # any delay
    assert "within 0.05 s of the onset" in m["criterion"] and f"{top:g}" in m["criterion"]
    m = _min_det(tmp_path, late, detect_target=np.nextafter(top, 1.0), max_delay=bound)
    assert m["min_detectable"] is None


def test_min_detectable_target_is_met_at_the_lower_end_exactly(tmp_path: Path) -> None:
    delays = [0.01] * 60
    top = clopper_pearson(30, 30, 0.9, "lower")[0]  # 0.1^(1/30)
    assert top == pytest.approx(0.1 ** (1 / 30), rel=1e-12)
    m = _min_det(tmp_path, delays, confidence=0.9, sided="lower", detect_target=top)
    assert m["min_detectable"] == 1e-5 and m["target"] == top
    assert "one-sided 90 % lower bound" in m["criterion"]
    m = _min_det(
        tmp_path, delays, confidence=0.9, sided="lower", detect_target=np.nextafter(top, 1.0)
    )
    assert m["min_detectable"] is None


# -- names and the table --------------------------------------------------------------------


def test_case_names_are_readable_with_units(tmp_path: Path) -> None:
    plan = _plan(tmp_path)
    assert [case_name(c) for c in plan.cases] == ["size 10 µm", "size 20 µm"]
    whole = """\
name: w
duration: 1.0
faults:
  - {plane: actuator, channel: 1, kind: drift, at: 0.5, rate: 1.0}
sweep:
  seeds: 2
  grid:
    faults.0:
      - {plane: actuator, channel: 1, kind: drift, at: 0.5, rate: 5.0}
      - {plane: controller, channel: 2, kind: bitflip, at: 0.5, bit: 3}
"""
    plan = _plan(tmp_path, whole)
    assert [case_name(c) for c in plan.cases] == [
        "actuator.1.drift rate 5 mA/s",
        "controller.2.bitflip bit 3",
    ]


def test_the_table_shows_long_names_whole_and_distinct(tmp_path: Path) -> None:
    plan = _plan(tmp_path)
    s = summarize(plan, _table(plan))
    for c in s["cases"]:
        c["name"] = "size 10 µm " + "x" * 40
    lines = format_summary(s).splitlines()
    rows = [ln for ln in lines if ln.startswith("size 10 µm")]
    assert len(rows) == 2 and rows[0] != rows[1]
    assert rows[0].startswith("size 10 µm " + "x" * 40 + " (case 0)")
    assert rows[1].startswith("size 10 µm " + "x" * 40 + " (case 1)")
    assert "P(detect) [two-sided 95 %]" in lines[0]
    assert lines[-1] == "t: PASSED (8 runs; intervals two-sided 95 %)"
