# @package _global_
# computed_torque at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.0001932 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/computed_torque
controller:
  Kp: 23930.551997633018
  Kd: 32.81559365373904
