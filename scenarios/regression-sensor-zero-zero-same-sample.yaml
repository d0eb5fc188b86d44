# A counterexample to the claim 'two-fail-operative-sensor', found and shrunk by
# `triplex claims` on the code before this fix.
# What failed: healthy sensor 3 isolated at 0.9760 s
# Kept as a regression: two zeros outvoted the healthy sensor at onset; the outvoted one's residual
# was no longer quiet by the flat-line check (the loop ran on the zeros): FAILED, fail-passive at
# 0.9855 s. Now the two zeros' residuals alarm with jumps at that isolation while it is quiet:
# comparison revised within 1 ms, SIMPLEX on the healthy sensor.
# Replay: triplex run THIS_FILE (run 0 of case 0 has the search's seed).
name: regression-sensor-zero-zero-same-sample
duration: 3.0
disturbance:
- {kind: harmonic, amplitude: 1675.0611725222495, omega: 135.64195138615264, phase: 6.255561551010892}
- {kind: manoeuvre, g: 1.965616123362417, ramp: 0.9267423656961993, start: 2.0171872362140038}
faults:
- {plane: sensor, channel: 1, kind: zero, at: 0.976}
- {plane: sensor, channel: 2, kind: zero, at: 0.976}
sweep: {seeds: 1, entropy: 3550878471428874938}
expect:
  isolated: [sensor.1, sensor.2]
  not_isolated: [sensor.3]
  no_failsafe: true
  min_isolation_db: 40
  min_recovered_db: 40
