# @package _global_
# Gaussian RBF units, 32 of them (the option's default).
defaults:
  - override /network: gaussian_rbf
network:
  hidden_units: 32
