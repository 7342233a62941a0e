# @package _global_
# eq. (9) with Chen et al. 2000's disturbance observer (the same model) at its default gains.
defaults:
  - override /controller: dob_smc
