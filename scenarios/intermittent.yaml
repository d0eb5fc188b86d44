# Intermittent faults in every plane at once, each in bursts shorter than its plane's
# confirmation: processor 3's gain words 200 LSB off for 1 ms (2 frames, the voter confirms in
# 4), servo lane 1 hardover for 2 ms (the in-lane current check confirms in 2.5 ms), sensor 2
# 10 um off for 20 ms; every 150 ms or 0.5 s (one case each), from 0.35 s, at the issue's
# rotor speed 0.5 % fast and 600 N. Before the accounting, the bursts froze the processors'
# adaptation for good: 34.9-36.0 dB, nothing isolated, every status NOMINAL. What it shows:
# processor 3 and lane 1 isolated by their count of transient events (the third within 2 s),
# nothing healthy isolated, no fail-passive, 40 dB at the end and 1 s after the last isolation.
name: intermittent
duration: 3.0
disturbance:
  - {kind: harmonic, amplitude: 600.0, omega: 136.3986}
faults:
  - {plane: controller, channel: 3, kind: offset, at: 0.35, every: 0.15, width: 0.001, size: 200}
  - {plane: actuator, channel: 1, kind: hardover, at: 0.36, every: 0.15, width: 0.002,
     polarity: 1}
  - {plane: sensor, channel: 2, kind: bias, at: 0.37, every: 0.15, width: 0.02, size: 1.0e-5}
sweep:
  seeds: 20
  grid:
    faults.0.every: [0.15, 0.5]
    faults.1.every: [0.15, 0.5]
    faults.2.every: [0.15, 0.5]
expect:
  isolated: [controller.3, actuator.1]
  not_isolated: [sensor.1, sensor.3, controller.1, controller.2, actuator.2, actuator.3]
  no_failsafe: true
  min_isolation_db: 40
  min_recovered_db: 40
