# @package _global_
# "0.0002" read as eta' itself (the default reads it as eta, so eta' = eta lambda = 0.002).
learning:
  learning_rate: 0.0002
