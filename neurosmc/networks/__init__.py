"""Compensator networks with per-seed weights (leading dimension B).

Two forms of the protocol (any ``nn.Module`` the loop can run, eagerly or fused):

- an ordinary single-seed module, built as ``factory(n_inputs=, n_outputs=)`` once per seed under
  that seed's random state, ``forward(u: (I,)) -> (K,)``; what has ``requires_grad`` learns
  (:mod:`neurosmc.networks.stacked` stacks the copies);
- the batched form, built as ``factory(seeds=, n_inputs=, n_outputs=, dtype=, device=)``: every
  parameter and buffer has the seed dimension B first; ``forward(u: (B, I)) -> (B, K)``;
  parameters learn, buffers are fixed per-seed constants.

Either factory is also given ``input_range=`` when it takes it (:mod:`neurosmc.networks.inputs`).
"""

from neurosmc.networks.gaussian_rbf import GaussianRBFNetwork
from neurosmc.networks.inputs import input_scaling
from neurosmc.networks.mlp import ACTIVATIONS, MLPNetwork
from neurosmc.networks.rbf_like import HIDDEN_MAPS, RBFLikeNetwork, rbf_like_activation
from neurosmc.networks.stacked import StackedNetwork, sequential

__all__ = ["ACTIVATIONS", "HIDDEN_MAPS", "GaussianRBFNetwork", "MLPNetwork", "RBFLikeNetwork", "input_scaling",
           "StackedNetwork", "learned_parameters", "rbf_like_activation", "sequential"]


def learned_parameters(network) -> int:
    """The parameters one seed's network learns (its ``nn.Parameter`` entries, per seed); 0 for none."""
    if network is None:
        return 0
    return sum(p[0].numel() for p in network.parameters())
