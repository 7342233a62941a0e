# @package _global_
# Gaussian RBF units, 6 of them (the RBF-like network's size).
defaults:
  - override /network: gaussian_rbf
network:
  hidden_units: 6
