"""Compensator networks with per-seed weights (leading dimension B).

The protocol (any ``nn.Module`` the loop can run, eagerly or fused): built as
``factory(seeds=, n_inputs=, n_outputs=, dtype=, device=)`` (and ``input_range=`` when the
factory takes it: :mod:`neurosmc.networks.inputs`); every parameter and buffer has the seed
dimension B first; ``forward(u: (B, I)) -> (B, K)``; parameters learn, buffers are fixed per-seed
constants.
"""

from neurosmc.networks.gaussian_rbf import GaussianRBFNetwork
from neurosmc.networks.inputs import input_scaling
from neurosmc.networks.mlp import ACTIVATIONS, MLPNetwork
from neurosmc.networks.rbf_like import HIDDEN_MAPS, RBFLikeNetwork, rbf_like_activation

__all__ = ["ACTIVATIONS", "HIDDEN_MAPS", "GaussianRBFNetwork", "MLPNetwork", "RBFLikeNetwork", "input_scaling",
           "learned_parameters", "rbf_like_activation"]


def learned_parameters(network) -> int:
    """The parameters one seed's network learns (its ``nn.Parameter`` entries, per seed); 0 for none."""
    if network is None:
        return 0
    return sum(p[0].numel() for p in network.parameters())
