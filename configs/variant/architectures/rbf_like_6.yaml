# @package _global_
# The paper's RBF-like network (eqs. 6-7) at the paper's size, 6 hidden units.
defaults:
  - override /network: rbf_like
network:
  hidden_units: 6
