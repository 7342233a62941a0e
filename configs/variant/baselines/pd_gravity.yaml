# @package _global_
# PD with gravity compensation (Takegaki & Arimoto 1981; G from the URDF's model) at its default gains.
defaults:
  - override /controller: pd_gravity
