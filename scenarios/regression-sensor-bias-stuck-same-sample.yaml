# A counterexample to the claim 'two-fail-operative-sensor', found and shrunk by
# `triplex claims` on the code before this fix.
# What failed: system fail-passive at 0.4405 s
# Kept as a regression: the bias isolated by comparison at onset, the stuck sensor by its flat line
# 9.5 ms later; comparison alone could not let the first verdict stand (it counted on the stuck
# sensor): FAILED, fail-passive at 0.4405 s. Now the model sees the biased sensor off and the third
# quiet: the isolation stands, SIMPLEX on the healthy sensor.
# Replay: triplex run THIS_FILE (run 0 of case 0 has the search's seed).
name: regression-sensor-bias-stuck-same-sample
duration: 3.0
disturbance:
- {kind: harmonic, amplitude: 1675.0611725222495, omega: 135.64195138615264, phase: 6.255561551010892}
- {kind: manoeuvre, g: 1.965616123362417, ramp: 0.9267423656961993, start: 2.0171872362140038}
faults:
- {plane: sensor, channel: 2, kind: bias, at: 0.431, size: -0.00043426612561819173}
- {plane: sensor, channel: 1, kind: stuck, at: 0.431}
sweep: {seeds: 1, entropy: 2302733924425939389}
expect:
  isolated: [sensor.1, sensor.2]
  not_isolated: [sensor.3]
  no_failsafe: true
  min_isolation_db: 40
  min_recovered_db: 40
