# Plane 2, single faults: every processor fault kind in processor 3 (the 12-bit gain words it
# sends: 200 LSB offset, stuck word, bit 10 flipped, omission). A stuck word is only visible
# while the on-line identification moves the gains, so it starts at 0.35 s (identification
# from 0.3 s on, adapting from its first steady window: 0.438 s in these runs, so it is seen
# 89 ms after the onset); the others at 0.9 s.
# What it shows: the voting node isolates the faulty processor and only it (eq. 12-18).
name: controller-faults
duration: 1.5
faults:
  - {plane: controller, channel: 3, kind: offset, at: 0.9, size: 200}
sweep:
  seeds: 100
  grid:
    faults.0:
      - {plane: controller, channel: 3, kind: offset, at: 0.9, size: 200}
      - {plane: controller, channel: 3, kind: stuck, at: 0.35}
      - {plane: controller, channel: 3, kind: bitflip, at: 0.9, bit: 10}
      - {plane: controller, channel: 3, kind: omission, at: 0.9}
expect:
  isolated: [controller.3]
  not_isolated: [controller.1, controller.2]
  max_detection_delay: 0.1
  no_failsafe: true
