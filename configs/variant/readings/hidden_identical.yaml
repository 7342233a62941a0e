# @package _global_
# Fig. 1 literally: no input weights and no offsets, so every hidden unit computes the same value.
network:
  hidden_map: identical
