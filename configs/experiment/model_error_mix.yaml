# @package _global_
# Why the model-error mix lowers the model-free controllers' error (SMC 6.30 -> 5.7 mm, neuro-SMC 2.0 -> 1.7):
# the mix's mass parts switched off and on in one batch per job (the links' mass scale, the payload held from the
# start, the one picked up at 5 s; friction and sensor noise on in every cell), SMC and neuro-SMC at the paper's
# gains, 32 seeds (1000-1031):
#   python experiments/run.py --multirun experiment=model_error_mix
# summary.md: a row per (controller, cell) with the errors and the switching band Ks dt / min M_ii per joint.
defaults:
  - override /plant: model_error
seed: 1000
grid:
  perturbation.mass_scale_std: [0.0, 0.1]
  perturbation.payload_mass_max: [0.0, 0.5]
  perturbation.payload_step_mass_max: [0.0, 1.0]
sim:
  num_seeds: 32
figures: false
hydra:
  sweeper:
    params:
      controller: smc,nsmc
