# @package _global_
# A tanh MLP, one hidden layer of 16, every layer learning; eta' = 0.0005 (at 0.002 larger MLPs diverge).
defaults:
  - override /network: mlp
network:
  hidden: [16]
learning:
  learning_rate: 0.0005
