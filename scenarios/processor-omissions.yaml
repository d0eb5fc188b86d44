# Plane 2, two self-announcing faults: processors 1 and 2 stop sending (omission) 0 to 50 ms
# apart. What it shows: an omission announces itself (the bus knows what did not arrive), so
# it is never voted as a 0x000 value: both silent processors are isolated as omitted and the
# third, still sending, runs alone (VoterStatus.SIMPLEX) with active isolation kept. (The
# paper's comparison alone would isolate the one processor still sending.)
name: processor-omissions
duration: 1.5
faults:
  - {plane: controller, channel: 1, kind: omission, at: 0.8}
  - {plane: controller, channel: 2, kind: omission, at: 0.82}
sweep:
  seeds: 100
  random:
    faults.1.at: {uniform: [0.8, 0.85]}
expect:
  isolated: [controller.1, controller.2]
  not_isolated: [controller.3]
  max_detection_delay: 0.01
  no_failsafe: true
  min_isolation_db: 60
