# triplex reference configuration: the 1/16 scale model of the paper's vibration isolation loop.
# The paper gives no parameters; these are triplex's documented set (see triplex/config.py).
# `system: paper` selects the reference set; every field below overrides it (here, with the
# same values, so the file documents them). Delete a line to fall back to the reference value.
system: paper
plant:
  m_r: 30.0                 # kg, gearbox and raft
  m_f: 90.0                 # kg, fuselage
  k_p: 88826.43960980422    # N/m: sqrt(k_p m / m_r) / 2 pi = 10 Hz, m = 1 + m_r / m_f
  c_p: 141.3716694115407    # N s/m: damping ratio 0.05
  tau: 1.5e-3               # s, servovalve/actuator G11 = G21 = 1 / (tau s + 1)
  measurement_filter_hz: 300.0   # anti-aliasing filter on the measured transmitted force
controller:
  rate_hz: 2000.0
  omega_b: 135.72           # rad/s, blade passing frequency (21.6 Hz)
  harmonics: [1, 2]         # HDC branches at omega_b and 2 omega_b
  bpf_damping: 0.1
  k_u: 8.0e5                # N/(m s), CDC K_u / s on Delta
  c3: 600.0                 # N s/m, G3 relative-velocity feedback
  g3_rolloff_hz: 300.0
  g0: 0.0
  cdc_through_bpf: false    # true: the paper's bracket (loses the integral action)
converters:
  adc_bits: 12
  adc_full_scale: 5.0e-3    # m
  dac_bits: 12
  dac_full_scale: 1000.0    # N
sensors:
  count: 3
  noise_std: 5.0e-6         # m, white, before each ADC
plant_substeps: 10
