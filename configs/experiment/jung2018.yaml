# @package _global_
# The paper's setting (Jung, IJCAS, Section 6): the rod arm on the slanted circle, neuro-SMC with
# lambda = 10, Kc = diag(1,1,1), Ks = diag(100,100,100), 6 hidden units, 10 s at 1 ms.
#   python experiments/run.py experiment=jung2018
defaults:
  - override /robot: three_link_rods
  - override /trajectory: slanted_circle
  - override /controller: nsmc
  - override /network: rbf_like
  - override /learning: momentum

controller:
  lam: 10.0
  Kc: 1.0
  Ks: 100.0
network:
  hidden_units: 6
sim:
  dt: 0.001
  duration: 10.0
  num_seeds: 32
