# A Byzantine sensor interface: sensor 1's word sent 1, 6 or 1000 LSB off to receiver 3, to it
# alone or with 6 LSB the other way to receiver 2 (one case each), from 0.6 s; then processor
# 2's gain words 200 LSB off at 1.2 s. Without the agreement, 6 LSB to receiver 3 isolated
# healthy processor 3 in plane 2 (channel 3's monitor saw other values, its processor identified
# other gains) and the later controller fault made plane 2 FAILED (67.6 dB). With signed sensor
# words (SM(1)) every channel holds the same copies of sensor 1's words, proves it two-faced in
# its onset frame and isolates it. What it shows: sensor 1 and processor 2 isolated, nothing
# healthy isolated in any plane, no fail-passive, 40 dB at the end.
name: byzantine
duration: 2.5
disturbance:
  - {kind: harmonic, amplitude: 600.0, omega: 136.3986}
faults:
  - {plane: sensor, channel: 1, kind: asymmetric, at: 0.6, to2: 0, to3: 6}
  - {plane: controller, channel: 2, kind: offset, at: 1.2, size: 200}
sweep:
  seeds: 20
  grid:
    faults.0.to3: [1, 6, 1000]
    faults.0.to2: [0, -6]
expect:
  isolated: [sensor.1, controller.2]
  not_isolated: [sensor.2, sensor.3, controller.1, controller.3, actuator.1, actuator.2,
                 actuator.3]
  no_failsafe: true
  min_isolation_db: 40
