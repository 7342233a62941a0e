# @package _global_
# slotine_li: lambda, K_D and Gamma, tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/slotine_li
defaults:
  - /experiment/tuning/search_gains
  - override /controller: slotine_li
hydra:
  sweeper:
    study_name: slotine_li
    params:
      controller.lam: tag(log, interval(2, 50))
      controller.Kd: tag(log, interval(2, 500))
      controller.gamma: tag(log, interval(0.01, 100))
