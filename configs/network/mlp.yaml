# A multilayer perceptron with every layer trained; its output layer starts at zero (q_n(0) = 0).
defaults:
  - mlp_schema
  - _self_

_target_: neurosmc.networks.MLPNetwork
_partial_: true
hidden: [16]        # one or two hidden layer widths, e.g. [16, 16]
activation: tanh    # tanh | relu
init_scale: 1.0     # hidden weights ~ N(0, init_scale^2 / fan-in)
