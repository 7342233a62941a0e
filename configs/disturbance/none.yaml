# No external torque on the arm (disturbance.<key>=... sets a term; they add up).
defaults:
  - disturbance_schema
  - _self_

# Every term off (neurosmc.simulation.disturbances.Disturbance's defaults), each held over a control sample:
#   step_amplitude, step_time           N·m per joint from the first sample at or after step_time (s) on
#   impulse, impulse_time               N·m·s per joint over the one sample at or after impulse_time (s)
#   sine_amplitude, sine_frequency      N·m per joint, Hz: A sin(2π f t + φ)
#   sine_random_phase                   true: φ per seed, U(0, 2π) from its own stream; false: 0
#   noise_std, noise_bandwidth          N·m per joint, Hz: white noise of the seed's own stream through a
#                                       first-order low-pass, noise_std its stationary standard deviation
