# @package _global_
# The learning-rule study's best cells confirmed on 32 seeds they were not picked on (1000-1031; the study's
# are 0-31): the same two batches (eqs. 25-26's eta' x alpha, eq. 35's Gamma), and eq. (35) at Gamma = 100
# against the momentum rule at its default, seed by seed:
#   python experiments/run.py --multirun experiment=learning_rule_confirm
# compare_lyapunov_gamma100_vs_momentum.md: the paired table (errors, chattering, Holm-adjusted p-values).
seed: 1000
sim:
  num_seeds: 32
figures: false
comparisons:
  - {name: lyapunov_gamma100_vs_momentum,
     a: "variant=learning_rule/momentum,learning.learning_rate=0.002,learning.momentum=0.9",
     b: "variant=learning_rule/lyapunov,learning.gamma=100",
     names: ["momentum rule, eta' = 0.002, alpha = 0.9", "eq. (35), Gamma = 100"]}
hydra:
  sweeper:
    params:
      variant: learning_rule/momentum,learning_rule/lyapunov
