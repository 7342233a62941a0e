"""A Gaussian radial-basis-function network, one seed's (the framework stacks one per seed).

φ_j(u) = exp(−‖z − c_j‖² / 2σ_j²),  z the input scaled to [−1, 1] over its range (inputs.py)
q_n,k = Σ_j φ_j w_jk + b_k

The centres c_j are drawn uniformly over the scaled input's range from each seed; σ_j starts at
``width`` · √I / 2 (I inputs: about the distance between neighbouring centres). The output layer
(w, b) learns and starts at zero, so q_n(0) = 0; with ``learn_centres`` the centres and widths learn
too (the "inside weights" the paper calls sensitive), the widths as log σ so they stay positive.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from neurosmc.networks.inputs import input_scaling, scaled


class GaussianRBFNetwork(nn.Module):
    """One seed's Gaussian RBF network (built per seed and stacked by the framework:
    :mod:`neurosmc.networks.stacked`).

    Args:
        n_inputs, n_outputs: sizes of u and q_n.
        hidden_units: the number of Gaussian units H.
        width: the initial σ in units of √I / 2 of the scaled input.
        learn_centres: also learn the centres and widths (else they are fixed buffers).
        input_range: (2, I) low and high value of each input (else [−1, 1]).

    Parameters: ``weight`` (H, K), ``bias`` (K,), and with ``learn_centres`` ``centres`` (H, I),
    ``log_width`` (H,); otherwise those two are buffers. Buffers: ``input_centre``,
    ``input_half_width`` (I,).
    """

    OUTPUT_LAYER = ("weight", "bias")  # q_n is linear in these (learning=lewis tunes them with F)

    def __init__(self, n_inputs: int, n_outputs: int, hidden_units: int = 32, width: float = 1.0,
                 learn_centres: bool = False, input_range=None):
        super().__init__()
        if hidden_units < 1:
            raise ValueError(f"hidden_units must be at least 1, got {hidden_units}")
        if not (math.isfinite(width) and width > 0):
            raise ValueError(f"width must be a positive number, got {width}")
        centre, half = input_scaling(input_range, n_inputs)
        self.register_buffer("input_centre", centre)
        self.register_buffer("input_half_width", half)
        centres = 2.0 * torch.rand(hidden_units, n_inputs, dtype=torch.float64) - 1.0  # this seed's draw
        log_width = torch.full((hidden_units,), math.log(width * math.sqrt(n_inputs) / 2.0), dtype=torch.float64)
        self.learn_centres = bool(learn_centres)
        if self.learn_centres:
            self.centres = nn.Parameter(centres)
            self.log_width = nn.Parameter(log_width)
        else:
            self.register_buffer("centres", centres)
            self.register_buffer("log_width", log_width)
        self.weight = nn.Parameter(torch.zeros(hidden_units, n_outputs, dtype=torch.float64))
        self.bias = nn.Parameter(torch.zeros(n_outputs, dtype=torch.float64))

    def hidden(self, u: torch.Tensor) -> torch.Tensor:
        """u: (I,) -> the units' outputs φ: (H,)."""
        z = scaled(u, self.input_centre, self.input_half_width)
        squared = (z[None, :] - self.centres).square().sum(-1)  # ‖z − c_j‖²: (H,)
        return torch.exp(-0.5 * squared * torch.exp(-2.0 * self.log_width))

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        """u: (I,) -> q_n: (K,)."""
        return self.hidden(u) @ self.weight + self.bias

    def extra_repr(self) -> str:
        h, k = self.weight.shape
        return f"inputs={self.centres.shape[-1]}, hidden={h}, outputs={k}, learn_centres={self.learn_centres}"
