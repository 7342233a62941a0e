# @package _global_
# The Franka Emika Panda at its own URDF's torque limits (87 N·m on joints 1-4, 12 N·m on 5-7), with
# a slew rate, a 1 ms motor lag, one sample of computation delay, 18-bit encoders with a differenced
# and filtered velocity and band-limited torque noise. 16 seeds. The controller is computed torque
# (its exact model, Kp = 400, Kd = 40): the paper's neuro-SMC gains do not track the Panda even on
# the ideal plant (docs/guide/config-groups.md, the Panda); controller=... tries another.
#   python experiments/run.py experiment=panda_real
defaults:
  - override /robot: panda
  - override /controller: computed_torque
  - override /network: none

sim:
  num_seeds: 16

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
