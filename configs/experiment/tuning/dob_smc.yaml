# @package _global_
# dob_smc: lambda, Ks and the observer's gain, tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/dob_smc
defaults:
  - /experiment/tuning/search_gains
  - override /controller: dob_smc
hydra:
  sweeper:
    study_name: dob_smc
    params:
      controller.lam: tag(log, interval(2, 50))
      controller.Ks: tag(log, interval(1, 300))
      controller.observer_gain: tag(log, interval(2, 200))
