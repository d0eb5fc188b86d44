"""What plane 1's in-lane checks (:class:`~triplex.sensors.monitor.SensorMonitorConfig`,
``flatline_samples``, ``range_limit``, ``range_samples``) must never see of a healthy sensor: its
longest run of identical consecutive words, and its longest run at the ADC's rail.

Run: ``python benchmarks/flat_runs.py [--runs 64] [--duration 3.0]``. Runs of
:func:`triplex.simulate` with healthy sensors under the paper's 1000 N harmonic, a 200 N one
(whose smaller ``Delta`` turns more slowly at its peaks), the 1000 N one with the 3 g manoeuvre
ramped over 1 s from 0.5 s, and the extremes of the disturbances the claims are searched over
(:data:`triplex.claims.space.DISTURBANCES`: 2000 N with a second harmonic of 1000 N, 2000 N with
+/-3 g ramped over 0.2 s, from the start or at 1 s), and the 1000 N harmonic with 3 g after the
servovalve went to bypass at 0.8 s (passive isolation: the mount's deflection then leaves the
sensors' range). A recorder rebuilds every sensor's 12-bit word from what the physics shows each
frame (``Delta`` plus the sensor's noise, through the ADC: what a healthy channel sends) and
keeps, per sensor, the longest run of identical words within the range limit, the longest run
at or beyond it (all three sensors together: ``Delta`` beyond their range), the longest such run
the range check counts (while another sensor reads within the limit) and the peak
``|reading|``. Prints one line per case and writes nothing.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

import triplex
from faults import Fault
from triplex.quantizer import Quantizer
from triplex.sensors.monitor import SensorMonitorConfig
from triplex.system.recorders import Frame


class FlatRuns:
    """Per run and sensor: the runs of identical in-range words and of words at the rail."""

    def __init__(self, system: triplex.SystemConfig, batch: int) -> None:
        cv = system.loop.converters
        self.adc = Quantizer(cv.adc_bits, cv.adc_full_scale)
        self.noise_std = system.loop.sensors.noise_std
        self.limit = SensorMonitorConfig().range_limit  # the range check's default
        self.last = np.full((batch, 3), -1, dtype=np.int64)
        self.run = np.zeros((batch, 3), dtype=np.int64)
        self.rail = np.zeros((batch, 3), dtype=np.int64)
        self.counted = np.zeros((batch, 3), dtype=np.int64)
        self.longest = np.zeros((batch, 3), dtype=np.int64)
        self.longest_rail = np.zeros((batch, 3), dtype=np.int64)
        self.longest_counted = np.zeros((batch, 3), dtype=np.int64)
        self.peak = np.zeros((batch, 3))

    def record(self, frame: Frame) -> None:
        ph = frame.physics
        words = self.adc.encode(ph.delta[:, None] + self.noise_std * ph.noise)
        y = np.abs(self.adc.decode(words))
        out = y >= self.limit
        other_in = ~out[:, [1, 2, 0]] | ~out[:, [2, 0, 1]]
        # a flat run counts in-range words only (a word at the rail is the range check's)
        self.run = np.where(out, 0, np.where(words == self.last, self.run + 1, 1))
        self.rail = np.where(out, self.rail + 1, 0)
        self.counted = np.where(out & other_in, self.counted + 1, 0)
        self.last = words
        self.longest = np.maximum(self.longest, self.run)
        self.longest_rail = np.maximum(self.longest_rail, self.rail)
        self.longest_counted = np.maximum(self.longest_counted, self.counted)
        self.peak = np.maximum(self.peak, y)


def _cases() -> dict[str, tuple[list[Any], list[Fault]]]:
    h, m, w = triplex.Harmonic, triplex.Manoeuvre, 135.72
    bypass = [Fault("actuator", c, "loss_of_supply", at=0.8 + 0.02 * c) for c in (1, 2, 3)]
    return {
        "1000 N": ([h(1000.0, w)], []),
        "200 N": ([h(200.0, w)], []),
        "1000 N, 3 g over 1 s from 0.5 s": ([h(1000.0, w), m(3.0, 1.0, 0.5)], []),
        "2000 N + 1000 N at 2 omega_b": ([h(2000.0, w), h(1000.0, 2 * w)], []),
        "2000 N, 3 g over 0.2 s from 0": ([h(2000.0, w), m(3.0, 0.2, 0.0)], []),
        "2000 N, -3 g over 0.2 s from 1 s": ([h(2000.0, w), m(-3.0, 0.2, 1.0)], []),
        "1000 N, 3 g from 1 s, servo bypass": ([h(1000.0, w), m(3.0, 0.2, 1.0)], bypass),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--duration", type=float, default=3.0)
    a = ap.parse_args()
    system = triplex.reference_system()
    for name, (dist, faults) in _cases().items():
        t0 = time.perf_counter()
        rec = FlatRuns(system, a.runs)
        with triplex.Simulation(
            system, faults, a.duration, range(a.runs), disturbance=dist, recorders=[rec]
        ) as sim:
            sim.run()
        hist = np.bincount(rec.longest.ravel())
        hist_str = ", ".join(f"{n}: {c}" for n, c in enumerate(hist.tolist()) if c)
        print(
            f"{name}: longest run of identical in-range words {int(rec.longest.max())} "
            f"samples (sensors by their longest run: {hist_str}); at the rail "
            f"{int(rec.longest_rail.max())} samples, {int(rec.longest_counted.max())} of them "
            f"counted by the range check; peak |y| {rec.peak.max() * 1e3:.3f} mm ({a.runs} runs "
            f"x {a.duration} s, {time.perf_counter() - t0:.0f} s)"
        )


if __name__ == "__main__":
    main()
