# @package _global_
# Eq. (35), the stability proof's law, at nine gains Gamma in one batch (from too slow to diverging).
defaults:
  - override /learning: lyapunov
grid:
  learning.gamma: [0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0]
