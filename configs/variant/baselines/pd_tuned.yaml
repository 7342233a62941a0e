# @package _global_
# pd at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.001178 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/pd
controller:
  Kp: 36691.00818920995
  Kd: 18.43961950199314
