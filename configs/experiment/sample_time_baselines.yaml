# @package _global_
# The sample time for the baselines without a model of the arm and model-based SMC, at their default gains and
# their tuned ones (tuned at 1 ms, docs/findings/baselines.md), neuro-SMC also with its rate per second, on
# the held-out seeds 1000-1031, nominal plant, at sim.dt = 0.1, 0.2, 0.5, 1 and 2 ms:
#   python experiments/run.py --multirun experiment=sample_time_baselines
# The sweep directory's pivot.md / pivot.png: a row per controller and gains, a column per dt.
seed: 1000
sim:
  num_seeds: 32
figures: false
hydra:
  sweeper:
    params:
      variant: >-
        baselines/smc,baselines/smc_tuned,baselines/nsmc,baselines/nsmc_tuned,sample_time/nsmc_per_second,
        baselines/torque_nn,baselines/torque_nn_tuned,baselines/integral_smc,baselines/integral_smc_tuned,
        baselines/super_twisting,baselines/super_twisting_tuned,baselines/tde,baselines/tde_tuned,
        baselines/model_smc,baselines/model_smc_tuned,baselines/lewis,baselines/lewis_tuned
      sim.dt: 0.0001,0.0002,0.0005,0.001,0.002
