# @package _global_
# The docs' "Reading the paper" table (docs/reading-the-paper.md), each open question flipped one at a time from the default,
# SMC against neuro-SMC on the same 32 seeds (the reproduction's paired comparison per reading), on the
# nominal plant and with model error (perturbation=uncertain):
#   python experiments/reproduce.py --multirun experiment=readings
# The sweep directory's paired_summary.csv / paired_summary.md: a row per (reading, plant), the neuro-SMC / SMC
# ratios (per joint and Cartesian) with their CIs and each half's diverged seeds; summary.csv: both halves.
sim:
  num_seeds: 32
figures: false     # each job's Fig. 4-7 and animation off: the study's table is the sweep's (figures=true for them)
hydra:
  sweeper:
    params:
      variant: readings/paper_default,readings/friction_position,readings/point_masses,readings/hidden_offset,readings/hidden_identical,readings/error_inputs,readings/literal_rate,readings/no_momentum,readings/lyapunov,readings/euler
      perturbation: none,uncertain
