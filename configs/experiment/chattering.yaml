# @package _global_
# Chattering: sgn(s) (the paper) against the boundary layer's saturation and tanh, phi in one batch
# per job (0.001, 0.01, 0.1 rad/s on every joint, and 0.1, 0.1, 0.4: joint 3's band number below 2 too),
# SMC and neuro-SMC, 32 seeds:
#   python experiments/run.py --multirun experiment=chattering
# summary.csv: a row per (controller, switching, phi) with chattering and the band number Ks dt / (phi M_ii) per
# joint; tradeoff_chattering.png:
# the Cartesian RMS error against chattering, a point each (sign's three cells are one run: phi unused).
grid:
  controller.boundary_layer: [0.001, 0.01, 0.1, [0.1, 0.1, 0.4]]
sim:
  num_seeds: 32
hydra:
  sweeper:
    params:
      controller: smc,nsmc
      controller.switching: sign,saturation,tanh
