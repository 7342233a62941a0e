# @package _global_
# Every controller on the Franka Emika Panda at its default gains (variant=baselines/<controller>: the gains
# chosen for the paper's three-link arm), on the ideal Panda and on its real drives (plant=panda_real: its
# URDF's torque limits, a slew rate, a 1 ms motor lag, one sample of delay, 18-bit encoders, torque noise),
# 16 seeds (1000-1015), the slanted circle resolved for the redundant arm:
#   python experiments/run.py --multirun experiment=panda_baselines
# The sweep directory's pivot.md: a row per controller, a column per plant; summary.csv / .md: all (each
# sliding law's switching band and band number per joint among its columns).
defaults:
  - override /robot: panda
seed: 1000
sim:
  num_seeds: 16
figures: false
hydra:
  sweeper:
    params:
      variant: baselines/pd,baselines/pd_gravity,baselines/computed_torque,baselines/model_smc,baselines/dob_smc,baselines/slotine_li,baselines/smc,baselines/integral_smc,baselines/super_twisting,baselines/tde,baselines/nsmc,baselines/torque_nn,baselines/lewis
      plant: nominal,panda_real
