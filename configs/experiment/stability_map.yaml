# @package _global_
# The stability map (the paper's central claim: the network relieves Ks). Every Ks in one batch per
# job (grid), the jobs the four controllers on the nominal plant (a seed redraws only the hidden layer), with
# model error (plant=model_error: each seed its own arm) and on plant=varied (each seed its own arm, with each
# link off on its own, its own start off the path and torque noise):
#   python experiments/run.py --multirun experiment=stability_map
# The sweep directory's summary.csv / summary.md has a row per (controller, plant, Ks): seeds on track,
# Cartesian and joint RMS errors with 95% CIs; sweep_controller.Ks.png the error against Ks, a line each.
grid:
  controller.Ks: [2, 5, 10, 20, 50, 100, 200]
sim:
  num_seeds: 32
hydra:
  sweeper:
    params:
      controller: smc,nsmc,torque_nn,model_smc
      plant: nominal,model_error,varied
