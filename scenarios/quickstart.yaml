# Quickstart: one fault in each plane of the paper's system, 300 Monte Carlo runs.
# Sensor 1 reads 50 um high (10 sigma), processor 2's gain words go 200 LSB high and servo
# lane 3 goes hardover, each at its own random onset. The claim it checks: each plane
# isolates its own faulty channel within 50 ms, and no healthy one, with no false alarm, and
# the system stays active (never fail-passive).
#   triplex run scenarios/quickstart.yaml
name: quickstart
system: paper
duration: 1.5              # s
disturbance:
  - {kind: harmonic, amplitude: 1000.0, omega: 135.72}   # the paper's 1000 sin(135.72 t) N
faults:
  - {plane: sensor, channel: 1, kind: bias, at: 0.6, size: 5.0e-5}
  - {plane: controller, channel: 2, kind: offset, at: 0.8, size: 200}
  - {plane: actuator, channel: 3, kind: hardover, at: 1.0, polarity: 1}
sweep:
  seeds: 300
  random:
    faults.0.at: {uniform: [0.5, 0.7]}
    faults.1.at: {uniform: [0.75, 0.85]}
    faults.2.at: {uniform: [0.95, 1.05]}
expect:
  isolated: [sensor.1, controller.2, actuator.3]
  not_isolated: [sensor.2, sensor.3, controller.1, controller.3, actuator.1, actuator.2]
  max_detection_delay: 0.05   # s
  max_false_alarms: 0
  no_failsafe: true
