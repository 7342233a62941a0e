# @package _global_
# Steady state and long runs: SMC against neuro-SMC (the reproduction's paired comparison, the paper's gains) over
# 10 s and 100 s on the same 16 seeds, nominal and with model error (each seed its own arm, sensor noise on q and
# q-dot): the last lap's error beside the whole run's, and the learned weights' norm where the last lap starts, at
# the end and its max (does the weight vector drift?):
#   python experiments/reproduce.py --multirun experiment=long_run
sim:
  num_seeds: 16
figures: false
hydra:
  sweeper:
    params:
      sim.duration: 10,100
      plant: nominal,model_error
