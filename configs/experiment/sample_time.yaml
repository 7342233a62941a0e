# @package _global_
# The sample time: SMC against neuro-SMC on the same 32 seeds (the reproduction's paired comparison) at
# sim.dt = 0.1, 0.2, 0.5, 1 and 2 ms, the paper's gains, the learning rate per sample (the paper's eta) or per
# second (2.0: the same at 1 ms):
#   python experiments/reproduce.py --multirun experiment=sample_time
# The sweep directory's paired_summary.csv / .md: a row per (dt, rate), the neuro-SMC / SMC ratios with CIs.
sim:
  num_seeds: 32
figures: false
hydra:
  sweeper:
    params:
      sim.dt: 0.0001,0.0002,0.0005,0.001,0.002
      variant: sample_time/per_sample,sample_time/per_second
