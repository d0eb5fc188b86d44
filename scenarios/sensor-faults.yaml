# Plane 1, single faults: every sensor fault kind in sensor 2, at the catalogue's reference size
# (faults.REFERENCE_SIZES: a bias of 10 sigma, a drift of 20 mm/s, ...), onset drawn per run.
# What it shows: detection and isolation probability with exact bounds and the delay
# percentiles of each kind, and whether a single sensor fault ever costs active isolation
# (no_failsafe: with one faulty sensor the mid value of three is still good).
name: sensor-faults
duration: 1.5
faults:
  - {plane: sensor, channel: 2, kind: bias, at: 0.8, size: 5.0e-5}
sweep:
  seeds: 100
  grid:
    faults.0:
      - {plane: sensor, channel: 2, kind: bias, at: 0.8, size: 5.0e-5}
      - {plane: sensor, channel: 2, kind: zero, at: 0.8}
      - {plane: sensor, channel: 2, kind: stuck, at: 0.8}
      - {plane: sensor, channel: 2, kind: drift, at: 0.8, rate: 0.02}
      - {plane: sensor, channel: 2, kind: noise, at: 0.8, std: 5.0e-5}
      - {plane: sensor, channel: 2, kind: intermittent, at: 0.8, size: 1.0e-4, period: 0.1}
  random:
    faults.0.at: {uniform: [0.7, 0.9]}
expect:
  isolated: [sensor.2]
  not_isolated: [sensor.1, sensor.3]
  max_detection_delay: 0.1
  no_failsafe: true
