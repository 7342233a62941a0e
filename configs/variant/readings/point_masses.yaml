# @package _global_
# Each link's mass at its far end (point masses) instead of a uniform slender rod.
defaults:
  - override /robot: three_link_point_masses
