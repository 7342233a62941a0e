# @package _global_
# Steady state and long runs: SMC against neuro-SMC (the reproduction's paired comparison, the paper's gains) over
# 10 s and 100 s on the same 16 seeds, nominal and with model error (each seed its own arm, sensor noise on q and
# q-dot): the last lap's error beside the whole run's, and the learned weights' norm where the last lap starts, at
# the end and its max (does the weight vector drift?):
#   python experiments/reproduce.py --multirun experiment=long_run
# compare_<plant>_nsmc_100s_vs_10s.md: neuro-SMC over 100 s against over 10 s on the same seeds (the last lap's
# error among the rows: does it improve with more learning?).
sim:
  num_seeds: 16
figures: false
comparisons:
  - {name: nominal_nsmc_100s_vs_10s, a: "sim.duration=10,plant=nominal,half=nsmc",
     b: "sim.duration=100,plant=nominal,half=nsmc", names: ["neuro-SMC, 10 s", "neuro-SMC, 100 s"]}
  - {name: model_error_nsmc_100s_vs_10s, a: "sim.duration=10,plant=model_error,half=nsmc",
     b: "sim.duration=100,plant=model_error,half=nsmc", names: ["neuro-SMC, 10 s", "neuro-SMC, 100 s"]}
hydra:
  sweeper:
    params:
      sim.duration: 10,100
      plant: nominal,model_error
