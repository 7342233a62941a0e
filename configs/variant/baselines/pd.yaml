# @package _global_
# PD, tau = Kp e + Kd de (no model) at its default gains.
defaults:
  - override /controller: pd
