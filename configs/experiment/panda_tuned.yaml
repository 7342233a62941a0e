# @package _global_
# The paper's comparison on the Franka Emika Panda at the gains tune.py found for it on the Panda's drives
# (lambda, Kc, Ks, and eta' for neuro-SMC, the gains shaped per joint by the arm's inertia, gain_scaling
# searched): for each tuned law, its SMC half (learning rate 0) beside its learning half at the same gains,
# on the ideal Panda and on its drives (plant=panda_real), 32 held-out seeds (1000-1031):
#   python experiments/reproduce.py --multirun experiment=panda_tuned
# variant=panda/panda_smc_tuned with controller=nsmc: the network added to the gains tuned for SMC (the
# paper's claim); variant=panda/panda_nsmc_tuned: the gains tuned for neuro-SMC. The sweep's paired_summary:
# neuro-SMC / SMC per job; compare_*: each law at its own tuned gains, seed by seed. The tuned variants:
#   python experiments/tune.py trials=30 'studies=[panda_smc,panda_nsmc]' tuned_variants=panda \
#     findings=docs/findings/real_arm/panda/tuning
defaults:
  - override /robot: panda
seed: 1000
sim:
  num_seeds: 32
figures: false
animation: false
comparisons:
  - {name: ideal_tuned_nsmc_vs_tuned_smc, a: "variant=panda/panda_smc_tuned,plant=nominal,half=smc",
     b: "variant=panda/panda_nsmc_tuned,plant=nominal,half=nsmc", names: ["SMC, tuned", "neuro-SMC, tuned"]}
  - {name: drives_tuned_nsmc_vs_tuned_smc, a: "variant=panda/panda_smc_tuned,plant=panda_real,half=smc",
     b: "variant=panda/panda_nsmc_tuned,plant=panda_real,half=nsmc", names: ["SMC, tuned", "neuro-SMC, tuned"]}
hydra:
  sweeper:
    params:
      controller: nsmc
      variant: panda/panda_smc_tuned,panda/panda_nsmc_tuned
      plant: nominal,panda_real
