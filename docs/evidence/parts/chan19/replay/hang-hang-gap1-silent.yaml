# Counterexample to the claim 'two-fail-operative-channel', found and shrunk by `triplex claims`.
# What failed: isolation 34.6 dB 1 s after the last isolation at 0.8090 s
# Replay: triplex run THIS_FILE (one run: run 0 of case 0 has the search's seed)
name: counterexample-two-fail-operative-channel
duration: 3.0
disturbance:
- {kind: harmonic, amplitude: 268.8443608523137, omega: 135.36307315478658, phase: 0.5495001932294405}
- {kind: harmonic, amplitude: 66.25535150876192, omega: 270.72614630957315, phase: 0.0}
- {kind: manoeuvre, g: -2.17675435120895, ramp: 0.2263978127816813, start: 0.42806304072400414}
faults:
- {plane: channel, channel: 1, kind: hang, at: 0.783}
- {plane: channel, channel: 2, kind: hang, at: 0.7945}
sweep: {seeds: 1, entropy: 2113120282748374914}
