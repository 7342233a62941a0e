# @package _global_
# the paper's neuro-SMC, eq. (20) (reference compensation, eqs. 25-26; no model) at its default gains.
defaults:
  - override /controller: nsmc
