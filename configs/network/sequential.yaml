# torch.nn layers in a row, one ordinary single-seed module per seed (each seed its own initialisation);
# the loop fills in the sizes (in_features, normalized_shape, the last out_features = the joints).
defaults:
  - sequential_schema
  - _self_

_target_: neurosmc.networks.sequential
_partial_: true
# zero_last (default true): the last layer starts at zero, so q_n(0) = 0
layers:             # any torch.nn layers; unbounded ones (SiLU, GELU) after LayerNorm want a smaller
  - {_target_: torch.nn.Linear, _partial_: true, out_features: 16}   # learning.learning_rate (2e-4: tested to 10 s)
  - {_target_: torch.nn.LayerNorm, _partial_: true}
  - {_target_: torch.nn.Tanh}
  - {_target_: torch.nn.Linear, _partial_: true}
