# @package _global_
# computed_torque: Kp and Kd, tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/computed_torque
defaults:
  - /experiment/tuning/search_gains
  - override /controller: computed_torque
hydra:
  sweeper:
    study_name: computed_torque
    params:
      controller.Kp: tag(log, interval(10, 50000))
      controller.Kd: tag(log, interval(1, 2000))
