# One fault in each plane, in random channels' order of onset: sensor 3 drifts, processor 1
# flips a bit of its gain words, servo lane 2 loses its command, each at a random time.
# What it shows: each plane handles its own fault as if it were alone (the faults of one
# plane do not trigger another plane's monitor, and the system stays active).
name: one-per-plane
duration: 2.0
faults:
  - {plane: sensor, channel: 3, kind: drift, at: 0.8, rate: 0.02}
  - {plane: controller, channel: 1, kind: bitflip, at: 1.0, bit: 9}
  - {plane: actuator, channel: 2, kind: loss_of_command, at: 1.2}
sweep:
  seeds: 200
  random:
    faults.0.at: {uniform: [0.6, 1.4]}
    faults.1.at: {uniform: [0.6, 1.4]}
    faults.2.at: {uniform: [0.6, 1.4]}
expect:
  isolated: [sensor.3, controller.1, actuator.2]
  not_isolated: [sensor.1, sensor.2, controller.2, controller.3, actuator.1, actuator.3]
  max_detection_delay: 0.1
  no_failsafe: true
