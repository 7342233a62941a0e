# @package _global_
# Every network option at two or three sizes (sequential, a layer list, at one), under reference compensation (controller=nsmc, eq. 20)
# and at the torque level (controller=torque_nn), on the same 32 seeds, on the nominal plant and with
# model error (perturbation=uncertain):
#   python experiments/run.py --multirun experiment=architectures
# The sweep directory's summary.csv / summary.md: a row per (controller, network, plant), with the parameters one
# seed's network learns, errors, chattering and |q_n| at the end of the run (final_abs_compensation).
sim:
  num_seeds: 32
figures: false     # each job's figures off: the study's table is the sweep's
hydra:
  sweeper:
    params:
      controller: nsmc,torque_nn
      variant: architectures/rbf_like_6,architectures/rbf_like_12,architectures/rbf_like_24,architectures/gaussian_rbf_6,architectures/gaussian_rbf_12,architectures/gaussian_rbf_32,architectures/mlp_16,architectures/mlp_64,architectures/mlp_16x16,architectures/sequential_16
      perturbation: none,uncertain
