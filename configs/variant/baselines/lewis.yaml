# @package _global_
# Lewis, Yesildirek & Liu 1996 as they wrote it: their controller, their tuning laws, a two-layer tanh network.
defaults:
  - override /controller: lewis
  - override /learning: lewis
  - override /network: mlp
