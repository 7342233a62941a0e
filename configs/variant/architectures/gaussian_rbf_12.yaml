# @package _global_
# Gaussian RBF units, 12 of them.
defaults:
  - override /network: gaussian_rbf
network:
  hidden_units: 12
