# @package _global_
# The paper's loop on a plant that is not the controller's: perturbation=uncertain (masses off by
# ~10%, payloads, friction off by ~20%, sensor noise; each seed its own), 16 seeds.
#   python experiments/run.py experiment=uncertain_plant
defaults:
  - override /perturbation: uncertain

sim:
  num_seeds: 16
