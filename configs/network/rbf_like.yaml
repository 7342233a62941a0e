# The paper's RBF-like network, eqs. (6)-(7); seeds, sizes, dtype and device are filled in at run time.
defaults:
  - rbf_like_schema
  - _self_

_target_: neurosmc.networks.RBFLikeNetwork
_partial_: true
# hidden_units: the paper's 6; hidden_map: random (V, c ~ N(0,1) per seed) | offset (c spread over
# [-2, 2]) | identical (the literal reading).
# Every number not set here is the class's own default (the paper's: neurosmc.paper); --cfg job prints them.
