# Counterexample to the claim 'faults-in-different-planes', found and shrunk by `triplex claims`.
# What failed: isolation 24.5 dB at the end (< 40)
# Replay: triplex run THIS_FILE (one run: run 0 of case 0 has the search's seed)
name: counterexample-faults-in-different-planes
duration: 3.0
disturbance:
- {kind: harmonic, amplitude: 408.4372093991294, omega: 135.37323827343045, phase: 0.0}
faults:
- {plane: actuator, channel: 1, kind: loss_of_command, at: 1.0}
- {plane: controller, channel: 1, kind: offset, at: 0.9315, size: 200}
sweep: {seeds: 1, entropy: 2149370457517256796}
