# @package _global_
# torque_nn: lambda, Kc, Ks and eta', tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/torque_nn
defaults:
  - /experiment/tuning/search_gains
  - override /controller: torque_nn
hydra:
  sweeper:
    study_name: torque_nn
    params:
      controller.lam: tag(log, interval(2, 50))
      controller.Kc: tag(log, interval(0.1, 100))
      controller.Ks: tag(log, interval(5, 500))
      learning.learning_rate: tag(log, interval(0.0001, 0.02))
