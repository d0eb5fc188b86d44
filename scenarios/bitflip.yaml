# 12-bit bit flips: processor 2 inverts one bit of every gain word it sends, each of the 12
# bits a case. What it shows: the processor's own wrap-around (every word sent read back
# against the word intended) withholds its frame at the flip's onset whatever the bit, and the
# node isolates it by omission; by comparison alone the node would see only flips larger than
# its threshold of 24 LSB (bits 5 to 11).
name: bitflip
duration: 1.5
faults:
  - {plane: controller, channel: 2, kind: bitflip, at: 0.8, bit: 0}
sweep:
  seeds: 50
  grid:
    faults.0.bit: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
  random:
    faults.0.at: {uniform: [0.7, 0.9]}
expect:
  not_isolated: [controller.1, controller.3]
  no_failsafe: true
