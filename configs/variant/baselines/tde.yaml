# @package _global_
# time-delay estimation control (Hsia & Gao 1990; a constant inertia estimate, no model) at its default gains.
defaults:
  - override /controller: tde
