# @package _global_
# The learning rate per second: each sample's step is 2.0 * sim.dt (the paper's 0.002 a sample at 1 ms), so the
# learning a second does not change with sim.dt.
learning:
  rate_per: second
  learning_rate: 2.0
