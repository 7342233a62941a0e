"""A Gaussian radial-basis-function network, one independent copy per seed.

φ_j(u) = exp(−‖z − c_j‖² / 2σ_j²),  z the input scaled to [−1, 1] over its range (inputs.py)
q_n,k = Σ_j φ_j w_jk + b_k

The centres c_j are drawn uniformly over the scaled input's range from each seed; σ_j starts at
``width`` · √I / 2 (I inputs: about the distance between neighbouring centres). The output layer
(w, b) learns and starts at zero, so q_n(0) = 0; with ``learn_centres`` the centres and widths learn
too (the "inside weights" the paper calls sensitive), the widths as log σ so they stay positive.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

from neurosmc.networks.inputs import input_scaling, scaled


class GaussianRBFNetwork(nn.Module):
    """B independent Gaussian RBF networks stepped as one.

    Args:
        seeds: one integer seed per network; seed b draws network b's centres.
        n_inputs, n_outputs: sizes of u and q_n.
        hidden_units: the number of Gaussian units H.
        width: the initial σ in units of √I / 2 of the scaled input.
        learn_centres: also learn the centres and widths (else they are fixed buffers).
        input_range: (2, I) low and high value of each input (else [−1, 1]).
        dtype, device: of the tensors.

    Parameters: ``weight`` (B, H, K), ``bias`` (B, K), and with ``learn_centres`` ``centres``
    (B, H, I), ``log_width`` (B, H); otherwise those two are buffers. Buffers: ``input_centre``,
    ``input_half_width`` (B, I).
    """

    def __init__(self, seeds: Sequence[int], n_inputs: int, n_outputs: int, hidden_units: int = 32,
                 width: float = 1.0, learn_centres: bool = False, input_range=None,
                 dtype: torch.dtype = torch.float64, device: str | torch.device = "cpu"):
        super().__init__()
        if hidden_units < 1:
            raise ValueError(f"hidden_units must be at least 1, got {hidden_units}")
        if not (math.isfinite(width) and width > 0):
            raise ValueError(f"width must be a positive number, got {width}")
        seeds = [int(s) for s in seeds]
        batch = len(seeds)
        factory = {"dtype": dtype, "device": device}
        centre, half = input_scaling(input_range, n_inputs, batch, dtype)
        self.register_buffer("input_centre", centre.to(device))
        self.register_buffer("input_half_width", half.to(device))
        draws = [2.0 * torch.rand(hidden_units, n_inputs, generator=torch.Generator().manual_seed(s),
                                  dtype=torch.float64) - 1.0 for s in seeds]  # per seed: b depends on seeds[b]
        centres = torch.stack(draws).to(**factory)
        log_width = torch.full((batch, hidden_units), math.log(width * math.sqrt(n_inputs) / 2.0), **factory)
        self.learn_centres = bool(learn_centres)
        if self.learn_centres:
            self.centres = nn.Parameter(centres)
            self.log_width = nn.Parameter(log_width)
        else:
            self.register_buffer("centres", centres)
            self.register_buffer("log_width", log_width)
        self.weight = nn.Parameter(torch.zeros(batch, hidden_units, n_outputs, **factory))
        self.bias = nn.Parameter(torch.zeros(batch, n_outputs, **factory))

    def hidden(self, u: torch.Tensor) -> torch.Tensor:
        """u: (B, I) -> the units' outputs φ: (B, H)."""
        z = scaled(u, self.input_centre, self.input_half_width)
        squared = (z[:, None, :] - self.centres).square().sum(-1)  # ‖z − c_j‖²: (B, H)
        return torch.exp(-0.5 * squared * torch.exp(-2.0 * self.log_width))

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        """u: (B, I) -> q_n: (B, K)."""
        return torch.einsum("bh,bhk->bk", self.hidden(u), self.weight) + self.bias

    def extra_repr(self) -> str:
        b, h, k = self.weight.shape
        inputs = self.centres.shape[-1]
        return f"seeds={b}, inputs={inputs}, hidden={h}, outputs={k}, learn_centres={self.learn_centres}"
