# Counterexample to the claim 'two-identical-faults', found and shrunk by `triplex claims` when
# comparison alone decided: healthy sensor 3 isolated at 0.5000 s while faulty sensor 1 stayed
# in use. Kept as a regression: the analytical sensor now breaks the tie (sensors 1 and 2
# isolated, SIMPLEX on sensor 3). Replay: triplex run THIS_FILE (run 0 of case 0 has the
# search's seed).
name: counterexample-two-identical-faults
duration: 3.0
disturbance:
- {kind: harmonic, amplitude: 1000.0, omega: 135.72, phase: 0.0}
faults:
- {plane: sensor, channel: 1, kind: bias, at: 0.5, size: 0.0004}
- {plane: sensor, channel: 2, kind: bias, at: 0.5, size: 0.0004}
sweep: {seeds: 1, entropy: 1161924827178429386}
expect:
  isolated: [sensor.1, sensor.2]
  not_isolated: [sensor.3]
  no_failsafe: true
  min_isolation_db: 40
