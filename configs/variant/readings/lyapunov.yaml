# @package _global_
# The stability proof's law, eq. (35), instead of the simulations' momentum rule (eqs. 25-26).
defaults:
  - override /learning: lyapunov
