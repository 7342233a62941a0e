# @package _global_
# smc: lambda, Kc and Ks, tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/smc
defaults:
  - /experiment/tuning/search_gains
  - override /controller: smc
hydra:
  sweeper:
    study_name: smc
    params:
      controller.lam: tag(log, interval(2, 50))
      controller.Kc: tag(log, interval(0.1, 100))
      controller.Ks: tag(log, interval(5, 500))
