"""Servo hardover transient peak and time to shutdown (plane 3, paper section 7.c).

Run: ``python benchmarks/bench_servovalve.py``. For each command amplitude at 21.6 Hz (12-bit DAC
at +/-1000 N, 2 kHz) and each hardover polarity, 64 runs with the onset spread over one period:
the peak of ``|y - y_fault_free|`` (the transient the two good lanes limit until the lane is shut
down), the time from onset to shutdown, and the analytic bound
``ServovalveConfig.single_failure_bound``. Also the same for one lane already shut down (hardover
of one of the two remaining lanes).
"""

from __future__ import annotations

import numpy as np

from triplex.actuators.servovalve import (
    FaultKind,
    LaneFaultSchedule,
    ServovalveConfig,
    simulate_servovalve,
)
from triplex.quantizer import Quantizer


def main() -> None:
    cfg = ServovalveConfig()
    dac = Quantizer(bits=12, full_scale=1000.0)
    w = 2.0 * np.pi * 21.6
    n_runs, n_steps = 64, 200
    period_steps = 1.0 / 21.6 / cfg.dt
    onset = 60 + np.round(np.linspace(0.0, period_steps, n_runs, endpoint=False)).astype(int)
    t = np.arange(n_steps + 60) * cfg.dt
    print(
        f"config: tau={cfg.tau * 1e3} ms tau_v={cfg.tau_v * 1e3} ms i_max={cfg.i_max} mA "
        f"lane_rate={cfg.lane_rate:.3g} N/s threshold={cfg.monitor_threshold} mA "
        f"T_c={cfg.confirmation_time * 1e3} ms (current check "
        f"{cfg.current_confirmation_time * 1e3} ms); "
        f"force_fight_offset={cfg.force_fight_offset:.1f} N"
    )
    print("lanes  amplitude  polarity  peak_max  peak_median  bound   t_shut_min..max (ms)")
    for n_lanes in (3, 2):
        for amp in (0.0, 500.0, 900.0, 1000.0):
            u = dac.quantize(amp * np.sin(w * t))
            cmds = np.repeat(u[:, None], n_runs, axis=1)
            for kind in (FaultKind.HARDOVER_POS, FaultKind.HARDOVER_NEG):
                k = np.zeros((n_runs, 3), dtype=np.int64)
                k[:, 1] = kind
                start = np.zeros((n_runs, 3), dtype=np.int64)
                start[:, 1] = onset
                if n_lanes == 2:  # lane 0 lost its supply 60 steps before the hardover
                    k[:, 0] = FaultKind.LOSS_OF_SUPPLY
                    start[:, 0] = onset - 60
                sched = LaneFaultSchedule(kind=k, onset=start, drift_rate=np.zeros(3))
                run = simulate_servovalve(cfg, cmds, sched)
                if n_lanes == 2:  # transient after the second failure only
                    rel = np.arange(cmds.shape[0])[:, None] >= onset[None, :]
                    dev = np.where(rel, np.abs(run.y - run.y_fault_free), 0.0)
                    peak = np.max(dev, axis=0)
                else:
                    peak = run.transient_peak
                tts = run.time_to_shutdown[:, 1] * 1e3
                e_ff = float(np.max(run.fault_free_error_peak))
                valid = n_lanes == 3 and cfg.k_e * e_ff <= cfg.i_max / 3.0  # bound's domain
                bound = cfg.single_failure_bound(e_ff) if valid else np.nan
                sign = "+" if kind == FaultKind.HARDOVER_POS else "-"
                print(
                    f"{n_lanes:5d}  {amp:9.0f}  {sign:>8}  {np.max(peak):8.1f}  "
                    f"{np.median(peak):11.1f}  {bound:6.1f}  "
                    f"{np.nanmin(tts):.1f}..{np.nanmax(tts):.1f}"
                )


if __name__ == "__main__":
    main()
