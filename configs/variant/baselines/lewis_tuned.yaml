# @package _global_
# lewis at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.0001046 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/lewis
controller:
  lam: 30.949281985033746
  Kv: 276.8697704456994
learning:
  output_rate: 9408.755898070938
  hidden_rate: 61.19289302821947
  kappa: 0.003202573294732383
