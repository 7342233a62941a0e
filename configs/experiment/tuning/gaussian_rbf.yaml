# @package _global_
# Gaussian RBF units: eta', alpha and the number of units tuned by Optuna on 8 tuning seeds:
#   python experiments/run.py --multirun experiment=tuning/gaussian_rbf
defaults:
  - tuning/search
  - override /network: gaussian_rbf
hydra:
  sweeper:
    study_name: gaussian_rbf
    params:
      learning.learning_rate: tag(log, interval(0.0001, 0.02))
      learning.momentum: interval(0.0, 0.95)
      network.hidden_units: int(interval(2, 64))
