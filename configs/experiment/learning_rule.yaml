# @package _global_
# The learning rule's two numbers (eqs. 25-26): eta' x alpha in one batch, the paper's literal
# eta' = 0.0002 and alpha = 0 among them, 32 seeds a cell:
#   python experiments/run.py experiment=learning_rule
# Its summary.csv / summary.md: a row per (eta', alpha); eq. 35 for comparison: learning=lyapunov.
grid:
  learning.learning_rate: [0.0002, 0.002, 0.02]
  learning.momentum: [0.0, 0.5, 0.9]
sim:
  num_seeds: 32
