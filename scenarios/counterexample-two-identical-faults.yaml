# Counterexample to the claim 'two-identical-faults', found and shrunk by `triplex claims`.
# What failed: healthy sensor 3 isolated at 0.5000 s while faulty sensor 1 stays in use, status 2
# Replay: triplex run THIS_FILE (one run: run 0 of case 0 has the search's seed)
name: counterexample-two-identical-faults
duration: 3.0
disturbance:
- {kind: harmonic, amplitude: 1000.0, omega: 135.72, phase: 0.0}
faults:
- {plane: sensor, channel: 1, kind: bias, at: 0.5, size: 0.0004}
- {plane: sensor, channel: 2, kind: bias, at: 0.5, size: 0.0004}
sweep: {seeds: 1, entropy: 1161924827178429386}
