# @package _global_
# torque_nn at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.0001252 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/torque_nn
controller:
  lam: 39.62334124446478
  Kc: 49.61795211779831
  Ks: 29.041870485539807
learning:
  learning_rate: 0.011508975445633776
