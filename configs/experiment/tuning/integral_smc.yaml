# @package _global_
# integral_smc: lambda, Kc, Ks and ki, tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/integral_smc
defaults:
  - /experiment/tuning/search_gains
  - override /controller: integral_smc
hydra:
  sweeper:
    study_name: integral_smc
    params:
      controller.lam: tag(log, interval(2, 50))
      controller.Kc: tag(log, interval(0.1, 100))
      controller.Ks: tag(log, interval(5, 500))
      controller.ki: tag(log, interval(1, 1000))
