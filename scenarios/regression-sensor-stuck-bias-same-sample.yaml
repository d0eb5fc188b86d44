# A counterexample to the claim 'two-fail-operative-sensor', found and shrunk by
# `triplex claims` on the code before this fix.
# What failed: system fail-passive at 0.8285 s
# Kept as a regression: the same class, the other order (FAILED, fail-passive at 0.8285 s before).
# Replay: triplex run THIS_FILE (run 0 of case 0 has the search's seed).
name: regression-sensor-stuck-bias-same-sample
duration: 3.0
disturbance:
- {kind: harmonic, amplitude: 1675.0611725222495, omega: 135.64195138615264, phase: 6.255561551010892}
- {kind: manoeuvre, g: 1.965616123362417, ramp: 0.9267423656961993, start: 2.0171872362140038}
faults:
- {plane: sensor, channel: 3, kind: stuck, at: 0.819}
- {plane: sensor, channel: 1, kind: bias, at: 0.819, size: -0.00029385792001813325}
sweep: {seeds: 1, entropy: 4564320910286091652}
expect:
  isolated: [sensor.1, sensor.3]
  not_isolated: [sensor.2]
  no_failsafe: true
  min_isolation_db: 40
  min_recovered_db: 40
