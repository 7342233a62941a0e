# @package _global_
# nsmc (neuro-SMC, eq. 20) on the Franka Emika Panda's real drives (robot=panda, plant=panda_real), its
# torque gains shaped per joint by the arm's inertia (gain_scaling: Kc and Ks are the heaviest joint's;
# effective_inertia or inertia, searched): lambda, Kc, Ks and eta' tuned by Optuna on 8 tuning seeds
# (each its own torque noise):
#   python experiments/tune.py 'studies=[panda_smc,panda_nsmc]' findings=docs/findings/real_arm/panda/tuning
defaults:
  - /experiment/tuning/search
  - override /robot: panda
  - override /plant: panda_real
  - override /controller: nsmc
gain_scaling: effective_inertia   # the held-out default run's
hydra:
  sweeper:
    study_name: panda_nsmc
    params:
      gain_scaling: choice(effective_inertia, inertia)
      controller.lam: tag(log, interval(2, 200))
      controller.Kc: tag(log, interval(0.1, 1000))
      controller.Ks: tag(log, interval(5, 5000))
      learning.learning_rate: tag(log, interval(0.00001, 0.02))
