# Plane 1, two successive faults: sensor 1 biased at 0.7 s, then sensor 3 at a time drawn in
# [0.9, 1.3] s. After the first isolation two sensors remain, and a miscompare between two
# cannot say which one is wrong. What it shows: the first fault is isolated, and after the
# second the system either stays operative or declares it (plane 1's failed status, or
# fail-passive: zero actuator force), never a silent wrong choice. With the analytical sensor
# the second is located (20.8 ms p50) and the system stays operative (SIMPLEX, 87.3 dB).
name: sensor-two-faults
duration: 2.0
faults:
  - {plane: sensor, channel: 1, kind: bias, at: 0.7, size: 5.0e-5}
  - {plane: sensor, channel: 3, kind: bias, at: 1.1, size: 1.0e-4}
sweep:
  seeds: 200
  random:
    faults.1.at: {uniform: [0.9, 1.3]}
expect:
  isolated: [sensor.1]
  not_isolated: [sensor.2]
