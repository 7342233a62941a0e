# @package _global_
# The learning rate per control sample (the paper's eta: a step each sample whatever sim.dt).
learning:
  rate_per: sample
