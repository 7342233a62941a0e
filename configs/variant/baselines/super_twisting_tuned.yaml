# @package _global_
# super_twisting at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.0001044 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/super_twisting
controller:
  lam: 35.703227021565176
  Kc: 0.13798642307251668
  k1: 116.85904482007979
  k2: 5855.474172364991
