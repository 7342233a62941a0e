# @package _global_
# tde: Kp, Kd and the inertia estimate, tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/tde
defaults:
  - /experiment/tuning/search_gains
  - override /controller: tde
hydra:
  sweeper:
    study_name: tde
    params:
      controller.Kp: tag(log, interval(10, 50000))
      controller.Kd: tag(log, interval(1, 2000))
      controller.inertia: tag(log, interval(0.01, 2))
