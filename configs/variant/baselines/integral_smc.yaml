# @package _global_
# integral sliding mode (Slotine & Li 1991 eq. 7.4; no model) at its default gains.
defaults:
  - override /controller: integral_smc
