# @package _global_
# panda_smc at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.009215 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - panda/panda_smc
gain_scaling: effective_inertia
controller:
  lam: 198.91346462927055
  Kc: 44.117154790189566
  Ks: 10.79266028084712
