# @package _global_
# nsmc: lambda, Kc, Ks and eta', tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/nsmc
defaults:
  - /experiment/tuning/search_gains
  - override /controller: nsmc
hydra:
  sweeper:
    study_name: nsmc
    params:
      controller.lam: tag(log, interval(2, 50))
      controller.Kc: tag(log, interval(0.1, 100))
      controller.Ks: tag(log, interval(5, 500))
      learning.learning_rate: tag(log, interval(0.0001, 0.02))
