# @package _global_
# pd_gravity: Kp and Kd, tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/pd_gravity
defaults:
  - /experiment/tuning/search_gains
  - override /controller: pd_gravity
hydra:
  sweeper:
    study_name: pd_gravity
    params:
      controller.Kp: tag(log, interval(10, 50000))
      controller.Kd: tag(log, interval(1, 2000))
