# Gaussian RBF units exp(-|z - c|^2 / 2 sigma^2), z the input scaled to [-1, 1] over the reference's range.
defaults:
  - gaussian_rbf_schema
  - _self_

_target_: neurosmc.networks.GaussianRBFNetwork
_partial_: true
# hidden_units: Gaussian units H; width: initial sigma, in units of sqrt(inputs) / 2 of the scaled input;
# learn_centres: true: centres and widths learn too (else only the output layer).
# Every number not set here is the class's own default; --cfg job prints them.
