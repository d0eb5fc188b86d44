# Two-fail operative in plane 1: sensor 1 biased +100 um at 0.7 s, then sensor 3 biased -200 um
# at the same sample, 20 ms or 200 ms later (one case per gap class of the claims' matrix), 75
# runs per case. With two sensors left a miscompare cannot say which one is wrong; the
# analytical sensor (Delta from the measured force and the commands) locates the second, and
# plane 1 goes SIMPLEX on sensor 2. What it shows: both faulty sensors isolated, the healthy one
# never, no fail-passive, 40 dB at the end and again 1 s after the second isolation.
name: two-fail-operative
duration: 2.5
faults:
  - {plane: sensor, channel: 1, kind: bias, at: 0.7, size: 1.0e-4}
  - {plane: sensor, channel: 3, kind: bias, at: 0.7, size: -2.0e-4}
sweep:
  seeds: 75
  grid:
    faults.1.at: [0.7, 0.72, 0.9]
expect:
  isolated: [sensor.1, sensor.3]
  not_isolated: [sensor.2]
  no_failsafe: true
  min_isolation_db: 40
  min_recovered_db: 40
