# @package _global_
# model-based SMC, eq. (9) (the URDF's rigid-body model, friction left out) at its default gains.
defaults:
  - override /controller: model_smc
