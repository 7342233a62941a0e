# @package _global_
# computed torque (the URDF's rigid-body model, friction left out) at its default gains.
defaults:
  - override /controller: computed_torque
