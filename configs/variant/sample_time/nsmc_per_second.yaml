# @package _global_
# The paper's neuro-SMC at its default gains with the learning rate per second (2.0: 0.002 a sample at 1 ms).
defaults:
  - /variant/baselines/nsmc
  - /variant/sample_time/per_second
