"""Compensator networks: ordinary single-seed modules, one built per seed and stacked.

The protocol: a factory (a module class, or a function) is called as
``factory(n_inputs=, n_outputs=)`` once per seed under that seed's random state, and returns an
ordinary ``nn.Module`` with ``forward(u: (I,)) -> (K,)``; it is also given ``input_range=`` when it
names it (:mod:`neurosmc.networks.inputs`). What has ``requires_grad`` learns; the rest is fixed
per seed. :mod:`neurosmc.networks.stacked` holds the copies' tensors seed first (B, ...): the
eager loop runs every seed at once through ``torch.func.vmap``, the fused kernel one seed's module
as written. The shipped networks (the paper's RBF-like network, a Gaussian RBF, an MLP) are such
modules too.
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
