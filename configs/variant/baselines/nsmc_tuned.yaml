# @package _global_
# nsmc at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.0002022 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/nsmc
controller:
  lam: 16.76822960653857
  Kc: 3.166401420503166
  Ks: 33.5019208266731
learning:
  learning_rate: 0.0002997159682732525
