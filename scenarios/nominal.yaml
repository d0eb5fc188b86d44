# Nominal flight: no fault at all, 1000 runs of 2 s (about 33 minutes of simulated time).
# What it shows: the false-alarm rate of every plane, as an exact 95 % bound (zero alarms in
# 1000 runs reads as P(false alarm per run) <= 0.0037, not as zero), and the isolation the
# healthy system achieves at the blade passing frequency.
name: nominal
system: paper
duration: 2.0
disturbance:
  - {kind: harmonic, amplitude: 1000.0, omega: 135.72}
faults: []
sweep:
  seeds: 1000
expect:
  max_false_alarms: 0
  not_isolated: [sensor.1, sensor.2, sensor.3, controller.1, controller.2, controller.3,
                 actuator.1, actuator.2, actuator.3]
  no_failsafe: true
  min_isolation_db: 60
