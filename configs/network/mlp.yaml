# A multilayer perceptron with every layer trained; its output layer starts at zero (q_n(0) = 0).
defaults:
  - mlp_schema
  - _self_

_target_: neurosmc.networks.MLPNetwork
_partial_: true
# hidden: the hidden layers' widths, e.g. [16, 16]; activation: tanh | relu;
# init_scale: hidden weights ~ N(0, init_scale^2 / fan-in).
# Every number not set here is the class's own default; --cfg job prints them.
