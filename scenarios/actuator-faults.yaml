# Plane 3, single faults: every servo lane fault kind in lane 1 (hardover, a coil current
# drifting 100 mA/s, loss of command, loss of supply, an open coil), onset drawn per run.
# What it shows: mid-value select survives each one and the lane monitor shuts the bad lane
# down. An open coil is shut down too: the in-lane current check (1 % of the rated current)
# sees its lane's zero current against its demand (at the flows' 1 mA threshold it stayed
# latent at this demand: detection probability 0 before). The expect asks that no healthy lane
# is shut down.
name: actuator-faults
duration: 1.5
faults:
  - {plane: actuator, channel: 1, kind: hardover, at: 0.9, polarity: 1}
sweep:
  seeds: 100
  grid:
    faults.0:
      - {plane: actuator, channel: 1, kind: hardover, at: 0.9, polarity: 1}
      - {plane: actuator, channel: 1, kind: hardover, at: 0.9, polarity: -1}
      - {plane: actuator, channel: 1, kind: drift, at: 0.9, rate: 100.0}
      - {plane: actuator, channel: 1, kind: loss_of_command, at: 0.9}
      - {plane: actuator, channel: 1, kind: loss_of_supply, at: 0.9}
      - {plane: actuator, channel: 1, kind: open_coil, at: 0.9}
  random:
    faults.0.at: {uniform: [0.8, 1.0]}
expect:
  not_isolated: [actuator.2, actuator.3]
  no_failsafe: true
  min_isolation_db: 30
