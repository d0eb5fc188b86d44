# A counterexample to the claim 'two-fail-operative-sensor', found and shrunk by
# `triplex claims` on the code before this fix.
# What failed: healthy sensor 1 isolated at 0.9350 s
# Kept as a regression: a fast drift and a bias at the same sample: the bias met the healthy sensor
# first and comparison isolated the healthy one (healthy sensor 1 isolated at 0.9350 s); now
# revised on the model's alarms 2 ms later, SIMPLEX on it.
# Replay: triplex run THIS_FILE (run 0 of case 0 has the search's seed).
name: regression-sensor-drift-bias-same-sample
duration: 3.0
disturbance:
- {kind: harmonic, amplitude: 1675.0611725222495, omega: 135.64195138615264, phase: 6.255561551010892}
- {kind: manoeuvre, g: 1.965616123362417, ramp: 0.9267423656961993, start: 2.0171872362140038}
faults:
- {plane: sensor, channel: 3, kind: drift, at: 0.934, rate: 0.04887956619354868}
- {plane: sensor, channel: 2, kind: bias, at: 0.934, size: 2.4240360061376116e-05}
sweep: {seeds: 1, entropy: 1029508964789960798}
expect:
  isolated: [sensor.2, sensor.3]
  not_isolated: [sensor.1]
  no_failsafe: true
  min_isolation_db: 40
  min_recovered_db: 40
