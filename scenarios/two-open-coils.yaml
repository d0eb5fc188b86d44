# Plane 3, two latent faults: open coils in servo lanes 2 and 3, 0 to 50 ms apart. An open
# coil alone is latent at this operating point (the other two lanes carry the flow and its
# demand stays under the 1 mA threshold). What it shows: the in-lane checks (each coil's
# current against its own demand, and a lane that delivers under a quarter of what a healthy
# lane would) shut both faulty lanes down and never the good one, which then drives the
# actuator alone (status TWO_LANES_DOWN). Without them, two open coils made the mid value of
# the flows zero and the good lane was the one shut down.
name: two-open-coils
duration: 1.5
faults:
  - {plane: actuator, channel: 2, kind: open_coil, at: 0.8}
  - {plane: actuator, channel: 3, kind: open_coil, at: 0.82}
sweep:
  seeds: 100
  random:
    faults.1.at: {uniform: [0.8, 0.85]}
expect:
  isolated: [actuator.2, actuator.3]
  not_isolated: [actuator.1]
  no_failsafe: true
