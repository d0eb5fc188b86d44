"""Reproduce the paper's simulation results (section 5, figures 5-12) and write ``paper.json``.

:func:`write_paper` runs the loop of :mod:`triplex.loop.closed_loop` in the documented reference
configuration (``triplex/data/paper.yaml``) and writes ``paper.json`` (atomically) plus one PNG
per figure. The numbers and their definitions:

* ``isolation_db``: {``bpf``, ``h1``} x {``passive``, ``float``, ``12bit``}: least-squares fits at
  ``omega_b`` and ``2 omega_b`` of the 300 Hz-filtered ``F_t`` over the whole periods in
  ``isolation_fit_window_s`` of a run excited by ``1000 sin(w_b t) + 500 sin(2 w_b t)`` N, each
  relative to its own excitation amplitude; sensor noise off as in the paper's simulation.
  ``isolation_db_with_noise``: the same with each sensor's 5 micrometre noise on (one seed).
* ``steady_force_amplitude_n``: the fitted ``F_t`` amplitude at ``omega_b`` under
  ``1000 sin(135.72 t)`` with control (float); ``settle_time_s``: the time after which the raw
  ``|F_t|`` stays below 1% of 1000 N.
* ``manoeuvre``: 3 g on the raft mass (``F_d = 3 g m_r``) ramped over 1 s from ``t = 0``;
  ``recovery_time_s`` counts from the end of the ramp until ``|Delta|`` stays below 1% of its
  peak; ``counter_case_final_displacement_m`` is the CDC behind the BPF (the paper's bracket).
* ``identification``: the on-line identifier from zero gains (float); ``convergence_time_s``:
  the time after which both gains of both harmonics stay within 1% of the sampled-data optimum.
* ``robustness``: per harmonic, ``|1 + G|`` (additive / inverse-multiplicative bound, eq. 6/8)
  and ``1/|T|`` (multiplicative bound, the corrected eq. 5/7), ``G`` broken at the command
  (:func:`triplex.loop.closed_loop.open_loop_response`).
* ``stable``, ``closed_loop_poles`` (discrete ``z`` as ``[re, im]``), ``spectral_radius``.
* ``notch``: how narrow the claims are (analytic sampled-data response).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from triplex._io import atomic_write, save_figure
from triplex.loop.closed_loop import (
    Disturbance,
    LoopResult,
    Manoeuvre,
    closed_loop_poles,
    isolation_response,
    open_loop_response,
    paper_disturbance,
    simulate_loop,
)
from triplex.loop.config import LoopConfig, load_config
from triplex.loop.control import continuous_hdc_gains, solve_hdc_gains
from triplex.loop.metrics import settle_time, whole_periods

__all__ = ["notch_width_hz", "paper_config", "write_paper"]


def paper_config() -> LoopConfig:
    """The shipped reference configuration, loaded from ``triplex/data/paper.yaml``."""
    path = resources.files("triplex").joinpath("data/paper.yaml")
    with resources.as_file(path) as p:
        return load_config(p)


def notch_width_hz(cfg: LoopConfig, gains: Any, omega: float, level_db: float) -> float:
    """Full width (Hz) of the band around ``omega`` where the isolation exceeds ``level_db``."""

    def above(df: float) -> bool:
        w = np.array([omega - 2 * math.pi * df, omega + 2 * math.pi * df])
        return bool(np.all(isolation_response(cfg, gains, w) > level_db))

    lo, hi = 0.0, 1.0
    if above(hi):
        return math.inf
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if above(mid) else (lo, mid)
    return 2.0 * lo


def _by_key(res: LoopResult) -> dict[str, float]:
    return {"bpf": float(res.isolation_db[0, 0]), "h1": float(res.isolation_db[0, 1])}


def _gain_convergence(res: LoopResult, opt: Any, tol: float = 0.01) -> float:
    if res.gains is None:
        return math.nan
    err = (np.abs(res.gains[0] - opt) / np.abs(opt)).max(axis=(1, 2))
    outside = np.nonzero(err > tol)[0]
    if outside.size == 0:
        return 0.0
    if outside[-1] + 1 >= res.t.size:
        return math.nan
    return float(res.t[outside[-1] + 1])


@dataclass(frozen=True)
class _Runs:
    """The experiments behind ``paper.json`` and the figures, each run once."""

    cfg: LoopConfig
    opt: Any  # the sampled-data optimum (:func:`solve_hdc_gains`)
    window: tuple[float, float]
    iso: dict[str, dict[str, float]]
    iso_noise: dict[str, dict[str, float]]
    with_c: LoopResult
    without: LoopResult
    mr: LoopResult
    behind: LoopResult
    lv: LoopResult
    lv_passive: LoopResult
    f: np.ndarray
    iso_f: np.ndarray
    iso_p: np.ndarray
    iso_cont: np.ndarray
    ident: LoopResult
    ident_12: LoopResult


def _isolation_tables(
    cfg: LoopConfig, two: Disturbance, window: tuple[float, float], duration: float
) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, float]]]:
    """Isolation at the harmonics (figure 11's claim), noise off and on: passive, float and
    12-bit."""
    iso: dict[str, dict[str, float]] = {"bpf": {}, "h1": {}}
    iso_noise: dict[str, dict[str, float]] = {"bpf": {}, "h1": {}}
    for label, gains, conv in (
        ("passive", None, "float"),
        ("float", "optimal", "float"),
        ("12bit", "optimal", "12bit"),
    ):
        for table, noise in ((iso, False), (iso_noise, True)):
            r = simulate_loop(
                cfg,
                duration,
                two,
                gains=gains,
                converters=conv,  # type: ignore[arg-type]
                sensor_noise=noise,
                seed=0,
                record=(),
                fit_window=window,
            )
            for k, v in _by_key(r).items():
                table[k][label] = v
    return iso, iso_noise


def _frequency_sweep(cfg: LoopConfig, opt: Any) -> tuple[np.ndarray, ...]:
    """Figure 11: isolation versus frequency (sampled-data loop, analytic): the frequencies
    (Hz), then the isolation of the design, passive and the continuous design at the rate."""
    wb = cfg.controller.omega_b
    f = np.unique(
        np.concatenate(
            [
                np.linspace(1.0, 100.0, 4000),
                wb / (2 * math.pi) + np.linspace(-0.05, 0.05, 201),
                2 * wb / (2 * math.pi) + np.linspace(-0.05, 0.05, 201),
            ]
        )
    )
    w = 2 * math.pi * f
    iso_f = isolation_response(cfg, opt.gains, w)
    iso_p = isolation_response(cfg, None, w)
    iso_cont = isolation_response(cfg, continuous_hdc_gains(cfg).gains, w)
    return f, iso_f, iso_p, iso_cont


def _run_all(cfg: LoopConfig) -> _Runs:
    """Every experiment, in the paper's order of figures."""
    wb = cfg.controller.omega_b
    opt = solve_hdc_gains(cfg)
    two = paper_disturbance(cfg)
    duration = 3.0
    window = whole_periods(2.0, duration, wb)
    iso, iso_noise = _isolation_tables(cfg, two, window, duration)
    # Figures 5 and 6: 1000 sin(135.72 t) with and without control.
    sine = Disturbance.sine(1000.0, wb)
    with_c = simulate_loop(cfg, 1.5, sine, record=("f_t",))
    without = simulate_loop(cfg, 1.5, sine, gains=None, record=("f_t",))
    # Figures 7 and 8: 3 g manoeuvre ramped in 1 s.
    man = Disturbance(manoeuvre=Manoeuvre(3.0, ramp_time=1.0))
    mr = simulate_loop(cfg, 3.0, man, record=("delta", "f_t"))
    behind = simulate_loop(
        cfg.replace(controller={"cdc_through_bpf": True}), 3.0, man, record=("delta",)
    )
    # Figures 9 and 10: three vibration levels within 1 s.
    levels = Disturbance(
        harmonics=sine.harmonics, levels=((0.0, 0.5), (1.0 / 3.0, 1.0), (2.0 / 3.0, 1.5))
    )
    lv = simulate_loop(cfg, 1.0, levels, record=("f_t",))
    lv_passive = simulate_loop(cfg, 1.0, levels, gains=None, record=("f_t",))
    f, iso_f, iso_p, iso_cont = _frequency_sweep(cfg, opt)
    # Figure 12: identification from zero gains (float; and 12-bit with noise for the record).
    ident = simulate_loop(cfg, 3.0, two, gains="identify", record=("gains",))
    ident_12 = simulate_loop(
        cfg, 3.0, two, gains="identify", converters="12bit", sensor_noise=True, record=("gains",)
    )
    return _Runs(
        cfg, opt, window, iso, iso_noise, with_c, without, mr, behind, lv, lv_passive,
        f, iso_f, iso_p, iso_cont, ident, ident_12,
    )  # fmt: skip


def _robustness(cfg: LoopConfig, opt: Any) -> list[dict[str, Any]]:
    """Per harmonic, ``|1 + G|`` and ``1/|T|`` (eq. 5-8), ``G`` broken at the command."""
    from triplex.loop.robustness import harmonic_bounds

    cc = cfg.controller
    g_h = open_loop_response(cfg, opt.gains, np.asarray(cc.omegas))
    bounds = harmonic_bounds(g_h, list(cc.harmonics), cc.omega_b)
    return [
        {
            "harmonic": b.harmonic,
            "omega": b.omega,
            "inverse_sensitivity": float(np.asarray(b.inverse_sensitivity)),
            "multiplicative_bound": float(np.asarray(b.multiplicative_bound)),
        }
        for b in bounds
    ]


def _notch(cfg: LoopConfig, opt: Any) -> dict[str, Any]:
    """How narrow the claims are: the bands above 90 and 40 dB, a 0.5 % speed error, the
    continuous design at the rate, a wider BPF's stability."""
    wb = cfg.controller.omega_b
    wide = cfg.replace(controller={"bpf_damping": 0.3})
    wide_poles = closed_loop_poles(wide, solve_hdc_gains(wide).gains)
    cont = continuous_hdc_gains(cfg).gains
    return {
        "width_90db_hz": notch_width_hz(cfg, opt.gains, wb, 90.0),
        "width_40db_hz": notch_width_hz(cfg, opt.gains, wb, 40.0),
        "isolation_at_0.5pct_speed_error_db": float(
            isolation_response(cfg, opt.gains, np.array([wb * 1.005]))[0]
        ),
        "continuous_design_at_rate_db": {
            "bpf": float(isolation_response(cfg, cont, [wb])[0]),
            "h1": float(isolation_response(cfg, cont, [2 * wb])[0]),
        },
        "bpf_damping_0.3_stable": bool(wide_poles.stable),
    }


def _manoeuvre(runs: _Runs) -> dict[str, Any]:
    """Figures 7 and 8's numbers: the peak, the recovery after the ramp, the end state."""
    mr, behind = runs.mr, runs.behind
    assert mr.delta is not None and mr.f_t is not None and behind.delta is not None
    peak = float(np.abs(mr.delta[0]).max())
    return {
        "g_level": 3.0,
        "force_n": 3.0 * 9.80665 * runs.cfg.plant.m_r,
        "ramp_time_s": 1.0,
        "peak_displacement_m": peak,
        "recovery_time_s": float(settle_time(mr.delta, mr.t, 0.01 * peak, t_start=1.0)[0]),
        "final_displacement_m": float(mr.delta[0, -1]),
        "final_transmitted_force_n": float(mr.f_t[0, -1]),
        "counter_case_final_displacement_m": float(behind.delta[0, -1]),
    }


def _identification(runs: _Runs) -> dict[str, Any]:
    """Figure 12's numbers: the identified gains against the optimum, the convergence."""
    ident, opt = runs.ident, runs.opt
    assert ident.gains is not None
    return {
        "k_op": ident.final_gains[0, :, 0].tolist(),
        "c_op": ident.final_gains[0, :, 1].tolist(),
        "optimum_k_op": opt.k_op.tolist(),
        "optimum_c_op": opt.c_op.tolist(),
        "convergence_time_s": _gain_convergence(ident, opt.gains),
        "isolation_db": _by_key(ident),
        "convergence_time_12bit_noise_s": _gain_convergence(runs.ident_12, opt.gains),
        "isolation_db_12bit_noise": _by_key(runs.ident_12),
    }


def _notes(notch: Mapping[str, Any], behind: LoopResult) -> list[str]:
    assert behind.delta is not None
    return [
        "Isolation above 90 dB holds only at the design frequency: the band above 90 dB is "
        f"{notch['width_90db_hz'] * 1e3:.2g} mHz wide (above 40 dB: "
        f"{notch['width_40db_hz'] * 1e3:.3g} mHz); a 0.5% rotor speed error leaves "
        f"{notch['isolation_at_0.5pct_speed_error_db']:.1f} dB.",
        "The float figures are a measurement floor: images of the DAC staircase pass the "
        "300 Hz filter and alias onto the harmonics at 2 kHz (a 50 Hz filter measures "
        "deeper); the 12-bit figures are noise-like and depend on the fit window.",
        "The identified gains (float) null the measured, filtered F_t including that "
        "aliased floor, so they sit a few 1e-5 from the model optimum and read higher.",
        "With the CDC behind the BPF (the paper's bracket) the manoeuvre leaves "
        f"{behind.delta[0, -1] * 1e3:.1f} mm of deflection.",
    ]


def _result(runs: _Runs) -> dict[str, Any]:
    """``paper.json`` without its list of figures (see the module docstring)."""
    cfg, opt, with_c = runs.cfg, runs.opt, runs.with_c
    assert with_c.f_t is not None and runs.without.f_t is not None
    poles = closed_loop_poles(cfg, opt.gains)
    notch = _notch(cfg, opt)
    return {
        "config": asdict(cfg),
        "disturbance_for_isolation": "1000 sin(w_b t) + 500 sin(2 w_b t) N",
        "isolation_fit_window_s": list(runs.window),
        "isolation_db": runs.iso,
        "isolation_db_with_noise": runs.iso_noise,
        "steady_force_amplitude_n": float(np.abs(with_c.ft_harmonics[0, 0])),
        "steady_force_amplitude_passive_n": float(np.abs(runs.without.ft_harmonics[0, 0])),
        "settle_time_s": float(settle_time(with_c.f_t, with_c.t, 10.0)[0]),
        "manoeuvre": _manoeuvre(runs),
        "identification": _identification(runs),
        "robustness": _robustness(cfg, opt),
        "stable": bool(poles.stable),
        "spectral_radius": poles.spectral_radius,
        "closed_loop_poles": [[float(z.real), float(z.imag)] for z in poles.z],
        "notch": notch,
        "notes": _notes(notch, runs.behind),
    }


# -- the figures: one function each, drawing on a fresh axes, returning its file name --------


def _finish(
    out: Path,
    fig: Any,
    ax: Any,
    name: str,
    labels: tuple[str, str, str],
    legend: dict[str, Any] | None = None,
) -> str:
    """Label the axes (``labels``: x, y, title), legend (if ``legend`` is given), grid; save
    the figure to ``out/name`` and close it; the name."""
    import matplotlib.pyplot as plt

    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(labels[2])
    if legend is not None:
        ax.legend(**legend)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    try:
        save_figure(fig, out / name)
    finally:
        plt.close(fig)
    return name


def _axes(figsize: tuple[float, float] = (8, 4)) -> tuple[Any, Any]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=figsize)


def _transmitted(out: Path, runs: _Runs, res: LoopResult, name: str, title: str) -> str:
    assert res.f_t is not None
    fig, ax = _axes()
    t = runs.with_c.t
    ax.plot(t, res.f_d, label="excitation force 1000 sin(135.72 t) (N)", lw=0.8)
    ax.plot(t, res.f_t[0], label="transmitted force to fuselage (N)", lw=0.8)
    return _finish(out, fig, ax, name, ("time (s)", "force (N)", title), dict(loc="upper right"))


def fig05(out: Path, runs: _Runs) -> str:
    """Figure 5: the transmitted force under ``1000 sin(135.72 t)`` with control."""
    name = "fig05_transmitted_with_control.png"
    return _transmitted(out, runs, runs.with_c, name, "Figure 5: with control")


def fig06(out: Path, runs: _Runs) -> str:
    """Figure 6: the same without control."""
    name = "fig06_transmitted_without_control.png"
    return _transmitted(out, runs, runs.without, name, "Figure 6: without control")


def fig07(out: Path, runs: _Runs) -> str:
    """Figure 7: the excitation and transmitted forces of the 3 g manoeuvre."""
    mr = runs.mr
    assert mr.f_t is not None
    fig, ax = _axes()
    ax.plot(mr.t, mr.f_d, label="excitation force F_d (3 g on m_r, ramped in 1 s)")
    ax.plot(mr.t, mr.f_t[0], label="transmitted force F_t")
    labels = ("time (s)", "force (N)", "Figure 7: excitation force during a sudden manoeuvre")
    return _finish(out, fig, ax, "fig07_manoeuvre_force.png", labels, dict(loc="lower right"))


def fig08(out: Path, runs: _Runs) -> str:
    """Figure 8: the relative displacement of the manoeuvre, and the paper's bracket."""
    mr, behind = runs.mr, runs.behind
    assert mr.delta is not None and behind.delta is not None
    fig, ax = _axes()
    ax.plot(mr.t, mr.delta[0] * 1e3, label="CDC on Delta (triplex)")
    ax.plot(behind.t, behind.delta[0] * 1e3, "--", label="CDC behind the BPF (paper's bracket)")
    labels = (
        "time (s)",
        "relative displacement Delta (mm)",
        "Figure 8: relative displacement during the manoeuvre",
    )
    name = "fig08_manoeuvre_displacement.png"
    return _finish(out, fig, ax, name, labels, dict(loc="upper left"))


def fig09(out: Path, runs: _Runs) -> str:
    """Figure 9: the disturbance at three levels within 1 s."""
    fig, ax = _axes()
    ax.plot(runs.lv.t, runs.lv.f_d, lw=0.8)
    labels = (
        "time (s)",
        "disturbance force F_d (N)",
        "Figure 9: disturbance with three levels (500, 1000, 1500 N) in 1 s",
    )
    return _finish(out, fig, ax, "fig09_disturbance_levels.png", labels)


def fig10(out: Path, runs: _Runs) -> str:
    """Figure 10: the transmitted force under the three levels, with and without control."""
    lv, lvp = runs.lv, runs.lv_passive
    assert lv.f_t is not None and lvp.f_t is not None
    fig, ax = _axes()
    ax.plot(lvp.t, lvp.f_t[0], lw=0.8, label="without control")
    ax.plot(lv.t, lv.f_t[0], lw=0.8, label="with control")
    labels = (
        "time (s)",
        "transmitted force F_t (N)",
        "Figure 10: transmitted force under the three levels",
    )
    return _finish(out, fig, ax, "fig10_transmitted_levels.png", labels, dict(loc="upper left"))


def fig11(out: Path, runs: _Runs) -> str:
    """Figure 11: the isolation against frequency, the time simulation's points on it."""
    f, wb = runs.f, runs.cfg.controller.omega_b
    fig, ax = _axes((8, 4.5))
    ax.plot(
        f, np.minimum(runs.iso_f, 200.0), label="sampled-data HDC design (2 kHz), capped at 200 dB"
    )
    ax.plot(f, runs.iso_cont, label="continuous design run at 2 kHz", lw=0.8)
    ax.plot(f, runs.iso_p, label="passive (U = 0)", lw=0.8)
    ax.axhline(90.0, color="k", ls=":", lw=0.8, label="90 dB")
    sim_f = np.array([wb, 2 * wb]) / (2 * math.pi)
    iso = runs.iso
    ax.plot(sim_f, [iso["bpf"]["12bit"], iso["h1"]["12bit"]], "o", label="time simulation, 12-bit")
    labels = (
        "frequency (Hz)",
        "isolation 20 log10 |F_d / F_t| (dB)",
        "Figure 11: vibration isolation versus frequency",
    )
    legend = dict(loc="upper right", fontsize=8)
    return _finish(out, fig, ax, "fig11_isolation_vs_frequency.png", labels, legend)


def fig12(out: Path, runs: _Runs) -> str:
    """Figure 12: the identified gains converging to the optimum (dotted)."""
    ident, opt = runs.ident, runs.opt
    assert ident.gains is not None
    fig, ax = _axes((8, 4.5))
    for i, n in enumerate(runs.cfg.controller.harmonics):
        ax.plot(ident.t, ident.gains[0, :, i, 0], label=f"K_op,{n} (N/m)")
        ax.plot(ident.t, ident.gains[0, :, i, 1] * 100.0, label=f"C_op,{n} x 100 (N s/m)")
        ax.axhline(opt.k_op[i], color="k", ls=":", lw=0.6)
        ax.axhline(opt.c_op[i] * 100.0, color="k", ls=":", lw=0.6)
    labels = (
        "time (s)",
        "gain",
        "Figure 12: on-line identification converging to the optimum (dotted)",
    )
    legend = dict(loc="lower right", fontsize=8)
    return _finish(out, fig, ax, "fig12_identification.png", labels, legend)


FIGURES: tuple[Callable[[Path, _Runs], str], ...] = (
    fig05, fig06, fig07, fig08, fig09, fig10, fig11, fig12,
)  # fmt: skip
"""The figures, in the paper's order: each draws from the experiments and saves its PNG."""


def write_paper(out_dir: Path, *, config: LoopConfig | None = None) -> dict[str, Any]:
    """Run every experiment (:func:`_run_all`), write ``out_dir/paper.json`` (:func:`_result`
    and the figure list) and the figure PNGs (:data:`FIGURES`); return the dict."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = _run_all(paper_config() if config is None else config)
    result = _result(runs)
    result["figures"] = [figure(out, runs) for figure in FIGURES]
    atomic_write(out / "paper.json", (json.dumps(result, indent=2) + "\n").encode())
    return result
