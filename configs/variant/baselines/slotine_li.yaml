# @package _global_
# Slotine-Li adaptive control (1987; its parameters from the URDF's model, adapted) at its default gains.
defaults:
  - override /controller: slotine_li
