# @package _global_
# The learning rule: eqs. (25)-(26)'s eta' x alpha (the paper's literal eta' = 0.0002 and alpha = 0 among
# them) in one batch, and eq. (35)'s law at nine gains Gamma in another, 32 seeds a cell:
#   python experiments/run.py --multirun experiment=learning_rule
# The sweep directory's summary.csv / summary.md: a row per (rule, cell).
sim:
  num_seeds: 32
hydra:
  sweeper:
    params:
      variant: learning_rule/momentum,learning_rule/lyapunov
