# @package _global_
# Eq. (41) as printed: friction sign(q)(k1|q| + k2) of the joint position, not the velocity.
robot:
  friction:
    argument: position
