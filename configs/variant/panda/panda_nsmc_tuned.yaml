# @package _global_
# panda_nsmc at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.01121 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - panda/panda_nsmc
gain_scaling: effective_inertia
controller:
  lam: 40.480572562665614
  Kc: 1.0307810128023638
  Ks: 125.28593628738832
learning:
  learning_rate: 6.409973158100641e-05
