# @package _global_
# the network at the torque level, trained by the same v (no model) at its default gains.
defaults:
  - override /controller: torque_nn
