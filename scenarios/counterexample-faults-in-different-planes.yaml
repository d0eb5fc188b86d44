# Counterexample to the claim 'faults-in-different-planes', found and shrunk by `triplex claims`
# (seed 0), now fixed and kept as a regression: processor 1's gain words go 200 LSB off, then servo
# lane 1 loses its command at a 408 N disturbance (a 75 N command). Before the command
# wrap-around the lane's flows miscompared in only 0.5-2 % of the samples, never confirmed, and
# every flag held the identification: isolation 24.5 dB at the end. Now the lane is shut down at
# 1.0095 s and isolation is 87.9 dB.
# Replay: triplex run THIS_FILE (one run: run 0 of case 0 has the search's seed)
name: counterexample-faults-in-different-planes
duration: 3.0
disturbance:
- {kind: harmonic, amplitude: 408.4372093991294, omega: 135.37323827343045, phase: 0.0}
faults:
- {plane: actuator, channel: 1, kind: loss_of_command, at: 1.0}
- {plane: controller, channel: 1, kind: offset, at: 0.9315, size: 200}
sweep: {seeds: 1, entropy: 2149370457517256796}
expect:
  isolated: [controller.1, actuator.1]
  not_isolated: [sensor.1, sensor.2, sensor.3, controller.2, controller.3, actuator.2, actuator.3]
  max_detection_delay: 0.02   # s
  min_isolation_db: 40.0
  max_false_alarms: 0
  no_failsafe: true
