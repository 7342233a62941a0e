# @package _global_
# Eqs. (25)-(26): eta' x alpha in one batch, the paper's literal eta' = 0.0002 and alpha = 0 among them.
defaults:
  - override /learning: momentum
grid:
  learning.learning_rate: [0.0002, 0.002, 0.02]
  learning.momentum: [0.0, 0.5, 0.9]
