# @package _global_
# the paper's neuro-SMC, eq. (20), with its torque gains shaped per joint by the arm's effective inertia
# (gain_scaling=effective_inertia; with robot=panda: experiment=panda_tuned), at the paper's gains.
defaults:
  - override /controller: nsmc
gain_scaling: effective_inertia
