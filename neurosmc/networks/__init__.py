"""Compensator networks with per-seed weights (leading dimension B)."""

from neurosmc.networks.rbf_like import HIDDEN_MAPS, RBFLikeNetwork, rbf_like_activation

__all__ = ["HIDDEN_MAPS", "RBFLikeNetwork", "rbf_like_activation"]
