# @package _global_
# A tanh MLP, two hidden layers of 16, every layer learning; eta' = 0.0005.
defaults:
  - override /network: mlp
network:
  hidden: [16, 16]
learning:
  learning_rate: 0.0005
