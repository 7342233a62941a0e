# @package _global_
# super_twisting: lambda, Kc, k1 and k2 (the box inside the conditions for perturbation_rate 100), tuned by
# Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/super_twisting
defaults:
  - /experiment/tuning/search_gains
  - override /controller: super_twisting
hydra:
  sweeper:
    study_name: super_twisting
    params:
      controller.lam: tag(log, interval(2, 50))
      controller.Kc: tag(log, interval(0.1, 100))
      controller.k1: tag(log, interval(10, 300))
      controller.k2: tag(log, interval(600, 20000))
