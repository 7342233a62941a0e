# @package _global_
# dob_smc at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.0001416 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/dob_smc
controller:
  lam: 41.842774100638685
  Ks: 19.619212427601315
  observer_gain: 13.500625043191844
