# @package _global_
# The momentum constant alpha (not given) at 0: the plain gradient step of eq. (25).
learning:
  momentum: 0.0
