# @package _global_
# model_smc at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.0002388 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/model_smc
controller:
  lam: 38.532028615358286
  Ks: 20.976732024859885
