# @package _global_
# pd_gravity at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.0002017 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/pd_gravity
controller:
  Kp: 24332.26229168692
  Kd: 97.01228586837055
