# @package _global_
# Eq. (27)'s network inputs, the errors (e, e-dot), instead of Fig. 3's desired trajectory.
controller:
  network_inputs: error
