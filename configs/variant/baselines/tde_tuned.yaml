# @package _global_
# tde at the setting experiments/tune.py found: the best of 30 Optuna trials on the tuning seeds 0-7
# (objective 0.000194 m; overrides none). Written by tune.py; rerun it to regenerate.
defaults:
  - baselines/tde
controller:
  Kp: 1071.6295704927552
  Kd: 229.54167740317894
  inertia: 0.24376795198947104
