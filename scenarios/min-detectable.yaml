# Size sweep: the minimum detectable size of each sized fault kind (sensor bias, drift and
# noise; a processor's word offset; a servo coil's current drift), each size a case. The
# summary's "minimum detectable" is the smallest swept size at which detection's lower 95 %
# bound is at least 0.9, at that size and every larger one.
name: min-detectable
duration: 1.5
faults:
  - {plane: sensor, channel: 1, kind: bias, at: 0.8, size: 1.0e-5}
sweep:
  seeds: 60
  grid:
    faults.0:
      - {plane: sensor, channel: 1, kind: bias, at: 0.8, size: 1.0e-6}
      - {plane: sensor, channel: 1, kind: bias, at: 0.8, size: 2.5e-6}
      - {plane: sensor, channel: 1, kind: bias, at: 0.8, size: 5.0e-6}
      - {plane: sensor, channel: 1, kind: bias, at: 0.8, size: 1.0e-5}
      - {plane: sensor, channel: 1, kind: bias, at: 0.8, size: 2.0e-5}
      - {plane: sensor, channel: 1, kind: drift, at: 0.8, rate: 1.0e-4}
      - {plane: sensor, channel: 1, kind: drift, at: 0.8, rate: 3.0e-4}
      - {plane: sensor, channel: 1, kind: drift, at: 0.8, rate: 1.0e-3}
      - {plane: sensor, channel: 1, kind: drift, at: 0.8, rate: 3.0e-3}
      - {plane: sensor, channel: 1, kind: noise, at: 0.8, std: 5.0e-6}
      - {plane: sensor, channel: 1, kind: noise, at: 0.8, std: 1.0e-5}
      - {plane: sensor, channel: 1, kind: noise, at: 0.8, std: 2.0e-5}
      - {plane: controller, channel: 1, kind: offset, at: 0.8, size: 12}
      - {plane: controller, channel: 1, kind: offset, at: 0.8, size: 25}
      - {plane: controller, channel: 1, kind: offset, at: 0.8, size: 50}
      - {plane: actuator, channel: 1, kind: drift, at: 0.8, rate: 1.0}
      - {plane: actuator, channel: 1, kind: drift, at: 0.8, rate: 3.0}
      - {plane: actuator, channel: 1, kind: drift, at: 0.8, rate: 10.0}
      - {plane: actuator, channel: 1, kind: drift, at: 0.8, rate: 30.0}
