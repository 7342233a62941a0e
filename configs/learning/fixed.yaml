# No learning: the network stays at its initial weights.
defaults:
  - fixed_schema
  - _self_

_target_: null
