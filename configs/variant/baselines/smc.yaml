# @package _global_
# the paper's SMC, eq. (17) (no model) at its default gains.
defaults:
  - override /controller: smc
