# @package _global_
# debug=fast: a one-second run of two seeds with everything else as configured (the edit-run loop)
sim:
  duration: 1.0
  num_seeds: 2
