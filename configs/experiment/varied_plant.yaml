# @package _global_
# The paper's loop where each seed is its own arm, start and disturbance (plant=varied: the model-error mix with
# each link off on its own, a start off the path, torque noise), 16 seeds.
#   python experiments/run.py experiment=varied_plant
defaults:
  - override /plant: varied

sim:
  num_seeds: 16
