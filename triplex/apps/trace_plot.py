"""The time traces of one run as a figure: what an engineer replays a run for.

:func:`plot_traces` draws, on one time axis, an events row (the faults' onsets, each unit's
first flag and isolation, the system's fail-passive, as vertical lines through every panel),
the forces, the displacement with the sensor readings, the monitors' GLR statistics (or their
pair alarms), every plane's status by name and the servo lanes' coil currents. Used by
:mod:`triplex.apps.report` for each case's worst run and by ``triplex replay --traces``.
"""

from __future__ import annotations

import io
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from triplex._io import atomic_write
from triplex.campaign.plan import Plan
from triplex.campaign.summary import UNITS, _col, _fault_at, _labels

__all__ = ["DPI", "Mark", "plot_traces"]

DPI = 80
"""Figure resolution: a 9-inch figure is 720 pixels, the page's width; rendering is most of
the report's time and grows with the pixels."""


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any) -> bytes:
    """The figure as PNG bytes (and closed)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    _plt().close(fig)
    return buf.getvalue()


# -- the worst runs' traces -----------------------------------------------------------------

Mark = tuple[str, float, str]
"""A vertical line on a trace: ``(label, time s, kind)``, kind ``onset``, ``detected``,
``isolated`` or ``failsafe``."""

_MARK_STYLE = {
    "onset": {"color": "C3", "ls": "--"},
    "detected": {"color": "C1", "ls": ":"},
    "isolated": {"color": "C4", "ls": "-"},
    "failsafe": {"color": "k", "ls": "-."},
}


def _status_names() -> dict[str, dict[int, str]]:
    from triplex.actuators.servovalve import ServoStatus
    from triplex.processors.voting import VoterStatus
    from triplex.sensors.monitor import SensorStatus

    down = {-1: "DOWN"}
    return {
        "sensor": {**down, **{int(s): s.name for s in SensorStatus}},
        "voter": {int(s): s.name for s in VoterStatus},
        "servo": {int(s): s.name for s in ServoStatus},
    }


def _segments(x: np.ndarray) -> list[tuple[int, int]]:
    """``(start, end)`` sample ranges over which ``x`` is constant."""
    if x.size == 0:
        return []
    edges = np.flatnonzero(np.diff(x)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [x.size]])
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _status_panel(ax: Any, t: np.ndarray, tr: Mapping[str, np.ndarray]) -> None:
    """Every plane's status as bands, one row each, coloured by code (the nominal one grey)
    and named where the band is long enough to hold the name, or lasts to the end."""
    names = _status_names()
    rows = [(f"sensor ch{c + 1}", "sensor", tr["sensor_status"][0, :, c]) for c in range(3)]
    rows += [("voter", "voter", tr["voter_status"][0]), ("servo", "servo", tr["servo_status"][0])]
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    min_len = max(1, t.size // 12)  # a name only where it fits (a blip is coloured, unnamed)
    for i, (_, plane, x) in enumerate(rows):
        segs = _segments(np.asarray(x))
        colours = ["0.9" if int(x[s]) == 0 else f"C{int(x[s]) % 10}" for s, _ in segs]
        spans = [(t[s], (e - s) * dt) for s, e in segs]
        ax.broken_barh(spans, (i - 0.4, 0.8), facecolors=colours, alpha=0.6)
        named = None
        for s, e in segs:
            code = int(x[s])
            if code != named and (e - s >= min_len or (code != 0 and e == x.size)):
                named = code
                name = names[plane].get(code, str(code))
                ax.text(t[s], i, f" {name}", va="center", fontsize=6, clip_on=True)
    ax.set_yticks(range(len(rows)), [r[0] for r in rows], fontsize=7)
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.invert_yaxis()
    ax.set_ylabel("status")


def _glr_panel(ax: Any, t: np.ndarray, tr: Mapping[str, np.ndarray]) -> None:
    """Channel 1's monitor: the GLR statistic of each sensor pair over its threshold (1 alarms)
    when the engine recorded it, else its pair alarms."""
    pairs = ("pair 1-2", "pair 2-3", "pair 3-1")
    if "pair_statistic" in tr:
        for p in range(3):
            ax.plot(t, tr["pair_statistic"][0, :, 0, p], lw=0.6, label=pairs[p])
        ax.axhline(1.0, color="C3", lw=0.6, ls="--")
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_ylabel("GLR / threshold")
    else:
        for p in range(3):
            ax.step(t, tr["pair_alarm"][0, :, 0, p] * 0.8 + p, lw=0.6, where="post", label=pairs[p])
        ax.set_yticks([0, 1, 2], list(pairs), fontsize=7)
        ax.set_ylabel("GLR alarms")
    ax.legend(loc="upper left", fontsize=6, ncol=3)


def _draw_marks(axes: Sequence[Any], events: Any, marks: Sequence[Mark], t_end: float) -> None:
    """Vertical lines at each mark on every panel, and a row per mark in the ``events``
    panel, labelled with what it is and when (ms): marks a few samples apart stay apart."""
    shown = [m for m in marks if np.isfinite(m[1]) and m[1] <= t_end]
    for i, (label, at, kind) in enumerate(shown):
        style = _MARK_STYLE.get(kind, _MARK_STYLE["onset"])
        for ax in axes:
            ax.axvline(at, lw=0.8, **style)
        events.plot([at], [i], "o", ms=3, color=style["color"])
        left = at > 0.6 * t_end  # the label on the side with room
        events.text(at, i, f"  {label} at {at * 1e3:.1f} ms  ", fontsize=6, va="center",
                    ha="right" if left else "left", color=style["color"])  # fmt: skip
    events.set_ylim(len(shown) - 0.5 if shown else 0.5, -0.5)
    events.set_yticks([])
    events.set_ylabel("events", fontsize=7)


def plot_traces(
    traces: Mapping[str, np.ndarray],
    onsets: Sequence[tuple[str, float]],
    title: str,
    path: Path | None = None,
    marks: Sequence[Mark] = (),
) -> bytes:
    """One run's traces as a PNG (written to ``path`` if given; the bytes are returned): the
    forces, the displacement with the sensor readings, the GLR statistics (or alarms), every
    plane's status by name and the lane currents, whichever of them ``traces`` holds; the fault
    onsets and the ``marks`` (detections, isolations) as vertical lines."""
    tr = {k: np.asarray(v) for k, v in traces.items()}
    t = tr["t"]
    all_marks = [(label, at, "onset") for label, at in onsets] + list(marks)
    panels = ["events", "force", "delta"]
    panels += [p for p, key in (("glr", "pair_alarm"), ("status", "voter_status")) if key in tr]
    panels += ["current"] if "lane_current" in tr else []
    heights = {"force": 1.2, "delta": 1.0, "glr": 0.9, "status": 1.1, "current": 0.9}
    heights["events"] = 0.2 + 0.1 * len(all_marks)
    fig, axes = _plt().subplots(
        len(panels),
        1,
        figsize=(9, 1.6 * sum(heights[p] for p in panels) + 0.6),
        sharex=True,
        gridspec_kw={"height_ratios": [heights[p] for p in panels]},
        squeeze=False,
    )
    ax = dict(zip(panels, axes[:, 0], strict=True))
    ax["force"].plot(t, tr["f_d"], lw=0.5, color="0.7", label="disturbance F_d")
    ax["force"].plot(t, tr["f_t"][0], lw=0.6, color="C0", label="transmitted F_t")
    ax["force"].set_ylabel("force (N)")
    ax["force"].legend(loc="lower left", fontsize=6, ncol=2)
    ax["delta"].plot(t, tr["delta"][0] * 1e3, lw=0.8, color="k", label="Delta")
    if "sensors" in tr:
        for s in range(3):
            ax["delta"].plot(t, tr["sensors"][0, :, s] * 1e3, lw=0.5, label=f"sensor {s + 1}")
        ax["delta"].legend(loc="lower left", fontsize=6, ncol=4)
    ax["delta"].set_ylabel("displacement (mm)")
    if "glr" in ax:
        _glr_panel(ax["glr"], t, tr)
    if "status" in ax:
        _status_panel(ax["status"], t, tr)
    if "current" in ax:
        for c in range(3):
            ax["current"].plot(t, tr["lane_current"][0, :, c], lw=0.6, label=f"lane {c + 1}")
        ax["current"].set_ylabel("coil current (mA)")
        ax["current"].legend(loc="lower left", fontsize=6, ncol=3)
    axes[-1, 0].set_xlabel("time (s)")
    t_end = float(t[-1]) if t.size else 0.0
    _draw_marks(list(axes[1:, 0]), ax["events"], all_marks, t_end)
    axes[0, 0].set_title(title, fontsize=8)
    # fixed margins: tight_layout measures every label first, a third of the figure's time
    fig.subplots_adjust(
        left=0.1,
        right=0.98,
        top=1 - 0.35 / fig.get_figheight(),
        bottom=0.45 / fig.get_figheight(),
        hspace=0.12,
    )
    png = _png(fig)
    if path is not None:
        atomic_write(Path(path), png)
    return png


def _row(plan: Plan, case: int, run: int, table: pa.Table) -> pa.Table:
    return table.filter(pa.array((_col(table, "case") == case) & (_col(table, "run") == run)))


def _onsets(plan: Plan, case: int, run: int, table: pa.Table) -> list[tuple[str, float]]:
    """The faults' onsets in one run: ``(label, s)`` each."""
    row = _row(plan, case, run, table)
    c = plan.cases[case]
    return [
        (label, float(_fault_at(plan, case, j, row)[0]))
        for j, label in enumerate(_labels(c.faults))
    ]


def _marks(plan: Plan, case: int, run: int, table: pa.Table) -> list[Mark]:
    """Each unit's first flag and isolation in one run, and the system's fail-passive."""
    row = _row(plan, case, run, table)
    out: list[Mark] = []
    for u in UNITS:
        for what, kind in (("detected_at", "detected"), ("isolated_at", "isolated")):
            at = _col(row, f"{u}.{what}")
            if at.size and np.isfinite(at[0]):
                out.append((f"{kind[:3]} {u}", float(at[0]), kind))
    fs = _col(row, "system.failsafe_at")
    if fs.size and np.isfinite(fs[0]):
        out.append(("fail-passive", float(fs[0]), "failsafe"))
    return out
