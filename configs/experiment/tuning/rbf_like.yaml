# @package _global_
# The paper's RBF-like network: eta', alpha and the hidden width tuned by Optuna on 8 tuning seeds:
#   python experiments/run.py --multirun experiment=tuning/rbf_like
defaults:
  - tuning/search
  - override /network: rbf_like
hydra:
  sweeper:
    study_name: rbf_like
    params:
      learning.learning_rate: tag(log, interval(0.0001, 0.02))
      learning.momentum: interval(0.0, 0.95)
      network.hidden_units: int(interval(2, 32))
