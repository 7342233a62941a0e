# @package _global_
# Windup on the real arm: its torque limits cut what neuro-SMC commands, and the network learns from the
# commanded feedback v (eqs. 22-26, learning.torque=commanded, the paper's) or from the part of v the limits let
# through (learning.torque=applied); Ks = 10, 20, 50, 100 in one batch per job, 32 seeds (1000-1031):
#   python experiments/run.py --multirun experiment=real_arm_windup
# compare_ks<Ks>.md: applied against commanded, seed by seed.
defaults:
  - override /plant: real_arm
  - override /controller: nsmc
seed: 1000
grid:
  controller.Ks: [10, 20, 50, 100]
sim:
  num_seeds: 32
figures: false
comparisons:
  - {name: ks20, a: "learning.torque=commanded,controller.Ks=20", b: "learning.torque=applied,controller.Ks=20",
     names: ["commanded v, Ks = 20", "applied v, Ks = 20"]}
  - {name: ks50, a: "learning.torque=commanded,controller.Ks=50", b: "learning.torque=applied,controller.Ks=50",
     names: ["commanded v, Ks = 50", "applied v, Ks = 50"]}
  - {name: ks100, a: "learning.torque=commanded,controller.Ks=100", b: "learning.torque=applied,controller.Ks=100",
     names: ["commanded v, Ks = 100", "applied v, Ks = 100"]}
hydra:
  sweeper:
    params:
      learning.torque: commanded,applied
