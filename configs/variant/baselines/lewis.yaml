# @package _global_
# Lewis, Yesildirek & Liu 1996 as they wrote it (no model): their controller, their tuning laws, a two-layer
# tanh network, at its default gains.
defaults:
  - override /controller: lewis
  - override /learning: lewis
  - override /network: mlp
