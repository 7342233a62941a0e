# @package _global_
# The Franka Emika Panda's drives as a real one has them (with robot=panda): its URDF's torque limits
# (87 N·m on joints 1-4, 12 N·m on 5-7), a slew rate, a 1 ms motor lag and one sample of computation
# delay; 18-bit encoders with a differenced and filtered velocity; band-limited torque noise.
actuator:
  effort: urdf                      # the URDF's effort limits
  rate_limit: 20000.0               # N·m/s
  time_constant: 0.001              # s
  delay: 1

sensor:
  counts_per_revolution: 262144     # 18-bit encoders
  velocity: differenced
  velocity_cutoff: 200.0            # Hz

disturbance:
  noise_std: 0.5                    # N·m per joint
  noise_bandwidth: 20.0             # Hz
