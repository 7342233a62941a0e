# @package _global_
# Beyond the paper: the figure-eight path with a per-seed payload of up to 2 kg and +-20% friction.
#   python experiments/run.py experiment=figure_eight_payload
defaults:
  - override /trajectory: figure_eight
  - override /controller: nsmc

perturbation:
  friction_scale_std: 0.2
  payload_mass_max: 2.0
sim:
  num_seeds: 16
