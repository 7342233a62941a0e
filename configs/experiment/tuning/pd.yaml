# @package _global_
# pd: Kp and Kd, tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/pd
defaults:
  - /experiment/tuning/search_gains
  - override /controller: pd
hydra:
  sweeper:
    study_name: pd
    params:
      controller.Kp: tag(log, interval(10, 50000))
      controller.Kd: tag(log, interval(1, 2000))
