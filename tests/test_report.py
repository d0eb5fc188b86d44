"""The report built for sweeps (one self-contained HTML file, its figures, its progress) and
the traces behind its worst-run figures (:class:`~triplex.system.recorders.TraceRecorder`).

The report tests use hand-made tables and traces (no campaign run); the trace tests simulate
two short runs. About 25 s in all on a loaded 2-core machine (most of it the simulations' first
compile and matplotlib's import).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pyarrow as pa
import pytest

from faults import reference_fault
from triplex import simulate
from triplex.apps.report import _marks, log_axis, plot_traces, write_report
from triplex.campaign.plan import Plan, load_plan
from triplex.campaign.summary import UNITS, summarize
from triplex.sensors.monitor import SensorStatus
from triplex.system.config import reference_system
from triplex.system.recorders import TRACE_SIGNALS

SWEEP = """\
name: sweep
duration: 0.1
faults:
  - {plane: actuator, channel: 1, kind: drift, at: 0.05, rate: 1.0}
sweep:
  seeds: 3
  grid: {faults.0.rate: [1.0, 10.0, 30.0]}
"""


def _plan(tmp_path: Path) -> Plan:
    f = tmp_path / "c.yaml"
    f.write_text(SWEEP)
    return load_plan(f)


def _table(plan: Plan) -> pa.Table:
    """Case 0 never detects; cases 1 and 2 detect and isolate actuator.1 in every run."""
    n = plan.runs
    case = [plan.locate(i)[0] for i in range(n)]
    hit = [c > 0 for c in case]
    data: dict[str, Any] = {
        "case": case,
        "run": [plan.locate(i)[1] for i in range(n)],
        "run_id": list(range(n)),
        "passed": [True] * n,
        "reason": [""] * n,
        "isolation_db": [80.0 - i for i in range(n)],
        "system.failsafe_at": [math.nan] * n,
    }
    for u in UNITS:
        data[f"{u}.detected_at"] = [math.nan] * n
        data[f"{u}.isolated_at"] = [math.nan] * n
        data[f"{u}.isolated"] = [0.0] * n
        data[f"{u}.false_alarms"] = [0.0] * n
    data["actuator.1.detected_at"] = [0.06 if h else math.nan for h in hit]
    data["actuator.1.isolated_at"] = [0.07 if h else math.nan for h in hit]
    data["actuator.1.isolated"] = [1.0 if h else 0.0 for h in hit]
    data["actuator.1.drift.detection_delay"] = [0.01 if h else math.nan for h in hit]
    return pa.table(data)


def _traces(n: int = 200) -> dict[str, np.ndarray]:
    t = np.arange(n) * 5e-4
    out: dict[str, np.ndarray] = {"t": t, "f_d": np.sin(t * 100.0)}
    for name, (shape, dtype, _) in TRACE_SIGNALS.items():
        if dtype == "f8":
            out[name] = np.zeros((1, n, *shape))
        else:
            out[name] = np.zeros((1, n, *shape), dtype=np.int8)
    out["voter_status"][0, n // 2 :] = 2
    return out


def _worst(plan: Plan, table: pa.Table) -> dict[int, Any]:
    """Each case's last run as its worst, with hand-made traces."""
    out = {}
    for c in plan.cases:
        rid = plan.run_id(c.index, plan.seeds - 1)
        out[c.index] = SimpleNamespace(
            batch=SimpleNamespace(run_ids=(rid,)), columns={"reason": [""]}, traces=_traces()
        )
    return out


def test_the_report_is_one_self_contained_file(tmp_path: Path) -> None:
    plan = _plan(tmp_path)
    table = _table(plan)
    summary = summarize(plan, table)
    calls: list[tuple[int, int]] = []
    out = tmp_path / "out"
    path = write_report(
        out, plan, table, summary, _worst(plan, table), progress=lambda d, t: calls.append((d, t))
    )
    page = path.read_text()
    # every image is embedded: no src= that is not a data: URL
    srcs = re.findall(r"src='([^']*)'", page)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    # 1 sweep figure, 1 delay figure, the isolation figure, 3 worst runs
    assert len(srcs) == 6
    assert calls == [(i, 6) for i in range(1, 7)]
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == [
        "delay-actuator.1.drift.png",
        "isolation-db.png",
        "sweep-0.png",
        "worst-case-0.png",
        "worst-case-1.png",
        "worst-case-2.png",
    ]
    for name in figures:
        assert f"figures/{name}" in page
    # readable names with units, the swept value as a column, the level of the intervals
    for name in ("rate 1 mA/s", "rate 10 mA/s", "rate 30 mA/s"):
        assert f"<td>{name}</td>" in page
    assert "<th>rate</th>" in page and "<td>10 mA/s</td>" in page
    assert "two-sided 95 %" in page
    for c in plan.cases:
        rid = plan.run_id(c.index, plan.seeds - 1)
        assert f"<code>triplex replay {out} {rid} --traces</code>" in page


def test_the_sweep_figure_has_the_summarys_interval_bars(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from triplex.apps import report

    plan = _plan(tmp_path)
    table = _table(plan)
    summary = summarize(plan, table)
    seen: dict[str, Any] = {}
    real = report._sweep_figure

    def spy(axis: Any, lines: Any, level: str) -> Any:
        fig = real(axis, lines, level)
        ax = fig.axes[0]
        seen["log"] = ax.get_xscale()
        (bars,) = ax.containers
        seen["y"] = bars.lines[0].get_ydata()
        seen["segments"] = bars.lines[2][0].get_segments()
        return fig

    monkeypatch.setattr(report, "_sweep_figure", spy)
    write_report(tmp_path / "o", plan, table, summary, {})
    assert seen["log"] == "log"  # 1 to 30 mA/s: more than a decade
    assert list(seen["y"]) == [0.0, 1.0, 1.0]
    for seg, f in zip(seen["segments"], [c["faults"][0] for c in summary["cases"]], strict=True):
        lo, hi = f["detection_ci"]
        assert seg[0][1] == pytest.approx(lo, abs=1e-12)
        assert seg[1][1] == pytest.approx(hi, abs=1e-12)


def test_a_log_axis_from_a_decade_on() -> None:
    assert log_axis([1.0, 10.0])
    assert not log_axis([1.0, np.nextafter(10.0, 0.0)])
    assert log_axis([3e-6, 3e-5])
    assert not log_axis([0.0, 1.0, 1000.0])  # a zero cannot go on a log axis
    assert not log_axis([-10.0, -1.0])
    assert not log_axis([5.0])


def test_the_marks_are_each_units_detection_and_isolation(tmp_path: Path) -> None:
    plan = _plan(tmp_path)
    table = _table(plan)
    assert _marks(plan, 1, 0, table) == [
        ("det actuator.1", 0.06, "detected"),
        ("iso actuator.1", 0.07, "isolated"),
    ]
    assert _marks(plan, 0, 0, table) == []


def test_plot_traces_takes_old_traces_too(tmp_path: Path) -> None:
    """``triplex replay --traces`` of traces without the new signals still plots."""
    tr = _traces()
    old = {k: tr[k] for k in ("t", "f_d", "f_t", "f_t_filtered", "delta", "u", "commands")}
    png = plot_traces(old, [("actuator.1.drift", 0.05)], "old", tmp_path / "a.png")
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and (tmp_path / "a.png").read_bytes() == png


# -- the traces -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def traced() -> tuple[Any, Any]:
    system = reference_system()
    faults = [reference_fault("sensor", 1, "bias", at=0.05)]
    with_traces = simulate(system, faults, duration=0.15, seeds=[3, 4], traces=[1])
    without = simulate(system, faults, duration=0.15, seeds=[3, 4])
    return with_traces, without


def test_traces_change_no_metric(traced: tuple[Any, Any]) -> None:
    a, b = traced
    assert a.metrics.keys() == b.metrics.keys()
    for k, v in a.metrics.items():
        assert np.array_equal(v, b.metrics[k], equal_nan=True), k


def test_the_traces_hold_every_planes_signals(traced: tuple[Any, Any]) -> None:
    res, _ = traced
    n = res.traces["t"].shape[0]
    engine_only = {"sensors", "pair_statistic"}  # when the engine gives them (Frame)
    for name, (shape, _, _) in TRACE_SIGNALS.items():
        if name in engine_only and name not in res.traces:
            continue
        assert res.traces[name].shape == (1, n, *shape), name
    m = res.metrics
    last = {k: v[0, -1] for k, v in res.traces.items() if k not in ("t", "f_d")}
    # the final statuses and isolations are the metrics' (run 1 of the batch)
    for c in range(3):
        assert last["sensor_status"][c] == m[f"channel.{c + 1}.sensor_status"][1]
        assert last["voter_isolated"][c] == m[f"controller.{c + 1}.isolated"][1]
        assert (1 - last["lane_active"][c]) == m[f"actuator.{c + 1}.isolated"][1]
    assert last["voter_status"] == m["controller.status"][1]
    assert last["servo_status"] == m["actuator.status"][1]
    # the biased sensor is isolated by every channel's monitor, and their status says so
    assert m["sensor.1.isolated"][1] == 1.0
    assert list(last["sensor_isolated"][:, 0]) == [1, 1, 1]
    assert set(last["sensor_status"]) == {SensorStatus.ONE_ISOLATED}
    assert np.all(res.traces["lane_current"][0] != 0.0)  # three live coils
