# @package _global_
# lewis: lambda, K_v, F, G and kappa, tuned by Optuna on 8 tuning seeds, each its own arm:
#   python experiments/run.py --multirun experiment=tuning/lewis
defaults:
  - /experiment/tuning/search_gains
  - override /controller: lewis
  - override /learning: lewis
  - override /network: mlp
hydra:
  sweeper:
    study_name: lewis
    params:
      controller.lam: tag(log, interval(2, 50))
      controller.Kv: tag(log, interval(10, 1000))
      learning.output_rate: tag(log, interval(10, 10000))
      learning.hidden_rate: tag(log, interval(1, 1000))
      learning.kappa: tag(log, interval(0.001, 1))
