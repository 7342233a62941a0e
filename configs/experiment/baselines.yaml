# @package _global_
# Every controller at its default gains and at the gains its tuning study found (variant=baselines/<controller>
# and baselines/<controller>_tuned; the tuned files are written by
#   python experiments/tune.py 'studies=[<the controllers>]' tuned_variants=baselines
# on the tuning seeds 0-7, each its own arm), on 32 held-out seeds (1000-1031) and three plants: nominal,
# model error (each seed its own arm) and the real arm (limits, delay, encoders, noise, a load step, starting
# offsets):
#   python experiments/run.py --multirun experiment=baselines
# The sweep directory's pivot.md: a row per controller and gains, a column per plant; summary.csv / .md: all.
seed: 1000
sim:
  num_seeds: 32
hydra:
  sweeper:
    params:
      variant: baselines/pd,baselines/pd_tuned,baselines/pd_gravity,baselines/pd_gravity_tuned,baselines/computed_torque,baselines/computed_torque_tuned,baselines/model_smc,baselines/model_smc_tuned,baselines/dob_smc,baselines/dob_smc_tuned,baselines/slotine_li,baselines/slotine_li_tuned,baselines/smc,baselines/smc_tuned,baselines/integral_smc,baselines/integral_smc_tuned,baselines/super_twisting,baselines/super_twisting_tuned,baselines/tde,baselines/tde_tuned,baselines/nsmc,baselines/nsmc_tuned,baselines/torque_nn,baselines/torque_nn_tuned,baselines/lewis,baselines/lewis_tuned
      plant: nominal,model_error,real_arm
