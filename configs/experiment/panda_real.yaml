# @package _global_
# The Franka Emika Panda on its real drives (plant=panda_real: its URDF's torque limits of 87 N·m on joints
# 1-4 and 12 N·m on 5-7, a slew rate, a 1 ms motor lag, one sample of computation delay, 18-bit encoders
# with a differenced and filtered velocity and band-limited torque noise). 16 seeds. The controller is
# computed torque (its exact model, Kp = 400, Kd = 40): the paper's neuro-SMC gains do not track the Panda
# even on the ideal plant (docs/guide/config-groups.md, the Panda); controller=... tries another, and
# experiment=panda_baselines runs every controller.
#   python experiments/run.py experiment=panda_real
defaults:
  - override /robot: panda
  - override /controller: computed_torque
  - override /network: none
  - override /plant: panda_real

sim:
  num_seeds: 16
