# @package _global_
# The hidden layer's map x = u + c with c spread evenly over [-2, 2] (no random input weights).
network:
  hidden_map: offset
