# @package _global_
# smc at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.001098 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/smc
controller:
  lam: 49.27615253303979
  Kc: 0.6725490791943715
  Ks: 89.77575580414404
