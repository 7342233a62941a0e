# @package _global_
# Every controller on the same 32 seeds, on the nominal plant and with model error
# (perturbation=uncertain: masses, payloads, one picked up at 5 s, friction, sensor noise):
#   python experiments/run.py --multirun experiment=baselines
# The sweep directory's summary.csv / summary.md: a row per (controller, plant).
sim:
  num_seeds: 32
hydra:
  sweeper:
    params:
      controller: pd,computed_torque,model_smc,smc,nsmc,torque_nn
      perturbation: none,uncertain
