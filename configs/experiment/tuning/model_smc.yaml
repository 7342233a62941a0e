# @package _global_
# model_smc: lambda and Ks, tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/model_smc
defaults:
  - /experiment/tuning/search_gains
  - override /controller: model_smc
hydra:
  sweeper:
    study_name: model_smc
    params:
      controller.lam: tag(log, interval(2, 50))
      controller.Ks: tag(log, interval(1, 300))
