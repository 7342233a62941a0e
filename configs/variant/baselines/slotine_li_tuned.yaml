# @package _global_
# slotine_li at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.0001777 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/slotine_li
controller:
  lam: 33.46518317688298
  Kd: 172.55194924215994
  gamma: 30.970739260528113
