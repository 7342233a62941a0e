# @package _global_
# A tanh MLP, one hidden layer of 64, every layer learning; eta' = 0.0005.
defaults:
  - override /network: mlp
network:
  hidden: [64]
learning:
  learning_rate: 0.0005
