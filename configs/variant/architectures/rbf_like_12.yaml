# @package _global_
# The RBF-like network with 12 hidden units.
defaults:
  - override /network: rbf_like
network:
  hidden_units: 12
