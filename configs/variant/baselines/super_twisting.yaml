# @package _global_
# super-twisting (Levant 1993; no model) at its default gains.
defaults:
  - override /controller: super_twisting
