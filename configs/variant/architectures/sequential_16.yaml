# @package _global_
# torch.nn layers (Linear 16, LayerNorm, Tanh, Linear), one ordinary module per seed; eta' = 0.0002.
defaults:
  - override /network: sequential
learning:
  learning_rate: 0.0002
