# @package _global_
# A tanh MLP with one hidden layer, every layer learning: eta', alpha and the width tuned by Optuna on 8
# tuning seeds:
#   python experiments/run.py --multirun experiment=tuning/mlp
defaults:
  - tuning/search
  - override /network: mlp
hydra:
  sweeper:
    study_name: mlp
    params:
      learning.learning_rate: tag(log, interval(0.0001, 0.02))
      learning.momentum: interval(0.0, 0.95)
      network.hidden.0: choice(8, 16, 32, 64)
