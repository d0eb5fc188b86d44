# Counterexample to the claim 'two-fail-operative-actuator', found and shrunk by `triplex claims`.
# What failed: healthy controller 1 isolated at 1.1845 s
# Replay: triplex run THIS_FILE (one run: run 0 of case 0 has the search's seed)
name: limit-actuator-drift-hardover-same-sample-silent
duration: 3.0
disturbance:
- {kind: harmonic, amplitude: 473.8494201151572, omega: 136.3238754310209, phase: 1.7258245036809325}
- {kind: harmonic, amplitude: 162.24823117235303, omega: 272.6477508620418, phase: 0.0}
- {kind: manoeuvre, g: -1.3473177419790594, ramp: 0.9684845708220673, start: 0.7235909175404145}
faults:
- {plane: actuator, channel: 1, kind: drift, at: 0.741, rate: 2552.020749980556}
- {plane: actuator, channel: 3, kind: hardover, at: 0.741, polarity: 1}
sweep: {seeds: 1, entropy: 3688278195203822678}
