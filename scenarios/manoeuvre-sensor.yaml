# The paper's 3 g manoeuvre (a load ramped over 1 s from 0.5 s, on top of the 1000 N
# vibration) with a sensor bias in sensor 2 during the ramp. What it shows: the constant
# disturbance compensator (the integrator on Delta) carries the manoeuvre while plane 1
# isolates the biased sensor, with no false alarm from the ramp in the healthy sensors.
name: manoeuvre-sensor
duration: 2.5
disturbance:
  - {kind: harmonic, amplitude: 1000.0, omega: 135.72}
  - {kind: manoeuvre, g: 3.0, ramp: 1.0, start: 0.5}
faults:
  - {plane: sensor, channel: 2, kind: bias, at: 1.0, size: 5.0e-5}
sweep:
  seeds: 100
  random:
    faults.0.at: {uniform: [0.7, 1.3]}
expect:
  isolated: [sensor.2]
  not_isolated: [sensor.1, sensor.3]
  max_detection_delay: 0.1
