# A counterexample to the claim 'two-fail-operative-actuator', found and shrunk by
# `triplex claims` on the code before this fix.
# What failed: healthy controller 1 isolated at 1.1845 s
# Kept as a regression: lanes 1 and 3 shut down at 0.7505 s; at the first update after the
# identification hold, 0.43 s later, the rounding of the gain words judged at the one-lane plant
# (1.12e-3 > 1e-3) made all three healthy processors withhold their frames: plane 2 FAILED at
# 1.1845 s. Now a word within 1 LSB of the law's is its rounding: nothing withheld.
# min_recovered_db 20: a manoeuvre ramps in its recovery window (the matrix's bound there).
# Replay: triplex run THIS_FILE (run 0 of case 0 has the search's seed).
name: regression-actuator-drift-hardover-same-sample
duration: 3.0
disturbance:
- {kind: harmonic, amplitude: 473.8494201151572, omega: 136.3238754310209, phase: 1.7258245036809325}
- {kind: harmonic, amplitude: 162.24823117235303, omega: 272.6477508620418, phase: 0.0}
- {kind: manoeuvre, g: -1.3473177419790594, ramp: 0.9684845708220673, start: 0.7235909175404145}
faults:
- {plane: actuator, channel: 1, kind: drift, at: 0.741, rate: 2552.020749980556}
- {plane: actuator, channel: 3, kind: hardover, at: 0.741, polarity: 1}
sweep: {seeds: 1, entropy: 3688278195203822678}
expect:
  isolated: [actuator.1, actuator.3]
  not_isolated: [actuator.2, controller.1, controller.2, controller.3]
  no_failsafe: true
  min_isolation_db: 40
  min_recovered_db: 20
