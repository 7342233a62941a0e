# @package _global_
# integral_smc at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.0004972 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/integral_smc
controller:
  lam: 49.626656495803296
  Kc: 0.1730959468927113
  Ks: 133.94133934251496
  ki: 114.70199384144188
