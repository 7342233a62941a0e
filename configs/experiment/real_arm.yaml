# @package _global_
# The paper's arm as a real one would be (plant=real_arm: drives with a torque limit, a slew rate, a
# 0.5 ms motor lag and one sample of computation delay; 16-bit encoders whose velocity is differenced
# and filtered; band-limited torque noise and a load step; every seed starting a little off the path).
# 16 seeds.
#   python experiments/run.py experiment=real_arm              (reproduce.py experiment=real_arm: SMC beside it)
defaults:
  - override /plant: real_arm

sim:
  num_seeds: 16
