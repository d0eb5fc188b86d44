"""``triplex demo``: the built-in default scenario.

One run of 3 s of the triplex system with the paper's excitation ``1000 sin(135.72 t)`` N: a sensor
fault at 1.0 s (sensor 1 reads zero), a controller fault at 1.6 s (processor 2 sends its gain
words 200 LSB high) and an actuator hardover at 2.2 s (servo lane 3), on three different channels.
It prints a table (fault, injected at, detected at, isolated, isolation in dB before and after)
and writes a PNG of ``F_t`` and ``Delta`` with the fault times marked.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from faults import Fault
from triplex._io import save_figure
from triplex.system import SimulationResult, reference_system, simulate

__all__ = ["DEMO_FAULTS", "demo_table", "run_demo"]

DEMO_FAULTS = (
    Fault("sensor", 1, "zero", at=1.0),
    Fault("controller", 2, "offset", at=1.6, size=200),
    Fault("actuator", 3, "hardover", at=2.2, polarity=1),
)
"""The demo's three faults, one per plane, on three different channels."""


def _fmt(v: float, spec: str) -> str:
    return "-" if not math.isfinite(v) else format(v, spec)


def demo_table(result: SimulationResult, run: int = 0) -> str:
    """The demo's table for one run of a :class:`~triplex.system.simulation.SimulationResult`."""
    m = result.run(run)
    head = f"{'fault':<26}{'injected':>9}{'detected':>10}{'isolated':>10}{'before':>9}{'after':>9}"
    lines = [head, f"{'':<26}{'(s)':>9}{'(s)':>10}{'(s)':>10}{'(dB)':>9}{'(dB)':>9}"]
    for f, label in zip(result.faults, result.labels, strict=True):
        key = f"{f.plane}.{f.channel}"
        at = float(np.broadcast_to(f.at, (len(result.seeds),))[run])
        lines.append(
            f"{label:<26}{at:>9.3f}{_fmt(m[key + '.detected_at'], '.4f'):>10}"
            f"{_fmt(m[key + '.isolated_at'], '.4f'):>10}"
            f"{_fmt(m[label + '.isolation_db_before'], '.1f'):>9}"
            f"{_fmt(m[label + '.isolation_db_after'], '.1f'):>9}"
        )
    lines.append(
        f"isolation at omega_b over the last 0.5 s: {m['isolation_db']:.1f} dB; "
        f"peak |F_t| after the first fault {m['peak_force_n']:.1f} N; "
        f"peak |Delta| {m['peak_displacement_m'] * 1e3:.2f} mm"
    )
    others = [
        f"{p}.{c}"
        for p in ("sensor", "controller", "actuator")
        for c in (1, 2, 3)
        if m[f"{p}.{c}.isolated"]
        and not any(f.plane == p and f.channel == c for f in result.faults)
    ]
    lines.append("channels isolated without a fault: " + (", ".join(others) or "none"))
    tau = _slowest_time_constant()
    lines.append(
        f"note: a transient rings down with the loop's slowest closed-loop time constant, "
        f"{tau:.2f} s; a fault late in a run still shows in its 'after' window"
    )
    return "\n".join(lines)


def _slowest_time_constant() -> float:
    """Time constant (s) of the closed loop's slowest pole, with the design HDC gains."""
    from triplex.loop.closed_loop import closed_loop_poles
    from triplex.loop.config import reference_config
    from triplex.loop.control import solve_hdc_gains

    cfg = reference_config()
    rho = closed_loop_poles(cfg, solve_hdc_gains(cfg).gains).spectral_radius
    return float(-cfg.controller.dt / math.log(rho))


def _plot(result: SimulationResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr = result.traces
    t = tr["t"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    a1.plot(t, tr["f_t"][0], lw=0.6, label="transmitted force $F_t$")
    a1.set_ylabel("force (N)")
    a1.set_ylim(-400, 400)
    a2.plot(
        t, tr["delta"][0] * 1e3, lw=0.6, color="tab:green", label=r"relative displacement $\Delta$"
    )
    a2.set_ylabel("displacement (mm)")
    a2.set_xlabel("time (s)")
    for f in result.faults:
        at = float(np.broadcast_to(f.at, (len(result.seeds),))[0])
        for ax in (a1, a2):
            ax.axvline(at, color="tab:red", lw=0.8, ls="--")
        a1.annotate(
            f.label,
            (at, 380),
            fontsize=8,
            color="tab:red",
            ha="left",
            va="top",
            rotation=0,
            xytext=(3, 0),
            textcoords="offset points",
        )
    a1.legend(loc="lower left", fontsize=8)
    a2.legend(loc="lower left", fontsize=8)
    a1.set_title("triplex demo: one fault per plane, paper excitation 1000 sin(135.72 t) N")
    fig.tight_layout()
    try:
        save_figure(fig, path)
    finally:
        plt.close(fig)


def run_demo(out_dir: Path = Path("triplex-out"), seed: int = 2026, engine: str = "batched") -> str:
    """Run the demo (with ``engine``, see :func:`triplex.simulate`), write ``out_dir/demo.png``,
    and return the table to print."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    result = simulate(
        reference_system(), DEMO_FAULTS, duration=3.0, seeds=[seed], traces=True, engine=engine
    )
    png = out_dir / "demo.png"
    _plot(result, png)
    table = demo_table(result)
    for p in result.processes:
        table += f"\nchannel {p.channel}: process {p.pid}, exit code {p.exit_code} ({p.reason})"
    return table + f"\nwrote {png}"
