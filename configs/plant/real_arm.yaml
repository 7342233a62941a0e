# @package _global_
# The paper's arm as a real one would be: drives with a torque limit, a slew rate, a 0.5 ms motor lag
# and one sample of computation delay; 16-bit encoders whose velocity is differenced and filtered;
# band-limited torque noise and a load step; every seed starting a little off the path.
actuator:
  effort: [200.0, 150.0, 60.0]      # N·m per joint: the paper's neuro-SMC peaks at 122-183 N·m at Ks = 100
  rate_limit: 50000.0               # N·m/s: 50 N·m a sample at 1 ms
  time_constant: 0.0005             # s: the motors' first-order lag (a 320 Hz torque loop)
  delay: 1                          # the torque computed at sample k acts from k + 1

sensor:
  counts_per_revolution: 65536      # 16-bit encoders: 9.6e-5 rad a count
  velocity: differenced             # q̇ from the counts, not measured
  velocity_cutoff: 200.0            # Hz: its first-order low-pass

disturbance:
  noise_std: 2.0                    # N·m per joint: band-limited torque noise
  noise_bandwidth: 20.0             # Hz
  step_amplitude: [0.0, 10.0, 5.0]  # N·m: a load step on joints 2 and 3
  step_time: 5.0                    # s

perturbation:
  start_offset_std: 0.01            # rad: each seed starts off the path
