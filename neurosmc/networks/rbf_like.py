"""The paper's "RBF-like" one-hidden-layer network (eqs. 6–7), one independent copy per seed.

ψ_j = (1 − exp(−x_j)) / (1 + exp(−x_j)) = tanh(x_j / 2)    (eq. 6, computed as tanh: no overflow)
q_n,k = Σ_j ψ_j w_jk + b_k                                   (eq. 7)

The output weights w and biases b learn; the input-to-hidden map x_j = V_j·u + c_j is fixed. The
paper's Fig. 1 has no input weights, which would make every hidden unit identical, so the map is
an option: ``random`` (V, c ~ N(0, 1) drawn from each seed; default), ``offset`` (V = 1, c evenly
spaced in [−2, 2]), ``identical`` (V = 1, c = 0: the literal reading).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from neurosmc import paper

HIDDEN_MAPS = ("random", "offset", "identical")


def rbf_like_activation(x: torch.Tensor) -> torch.Tensor:
    """Eq. (6): (1 − e^{−x}) / (1 + e^{−x}), evaluated as tanh(x/2), finite for any finite x."""
    return torch.tanh(0.5 * x)


class RBFLikeNetwork(nn.Module):
    """B independent networks stepped as one. Output weights start at zero, so q_n(0) = 0.

    Args:
        seeds: one integer seed per network (B of them); seed b draws network b's hidden map.
        n_inputs: size of the input u.
        n_outputs: size of the output q_n (the number of joints).
        hidden_units: N_H (6 in the paper).
        hidden_map: ``random``, ``offset`` or ``identical`` (see the module docstring).
        dtype, device: of the parameters.

    Parameters: ``weight`` (B, H, K), ``bias`` (B, K). Buffers: ``input_weight`` (B, H, I),
    ``input_offset`` (B, H).
    """

    def __init__(
        self,
        seeds: Sequence[int],
        n_inputs: int,
        n_outputs: int,
        hidden_units: int = paper.HIDDEN_UNITS,
        hidden_map: str = "random",
        dtype: torch.dtype = torch.float64,
        device: str | torch.device = "cpu",
    ):
        super().__init__()
        if hidden_map not in HIDDEN_MAPS:
            raise ValueError(f"hidden_map must be one of {HIDDEN_MAPS}, got {hidden_map!r}")
        if hidden_units < 1:
            raise ValueError(f"hidden_units must be at least 1, got {hidden_units}")
        seeds = [int(s) for s in seeds]
        batch = len(seeds)
        self.hidden_map = hidden_map
        if hidden_map == "random":
            draws = []
            for seed in seeds:  # per-seed generator: network b depends on seeds[b] only
                gen = torch.Generator().manual_seed(seed)
                draws.append(torch.randn(hidden_units, n_inputs + 1, generator=gen, dtype=torch.float64))
            drawn = torch.stack(draws)  # (B, H, I + 1)
            input_weight, input_offset = drawn[..., :n_inputs], drawn[..., n_inputs]
        else:
            input_weight = torch.ones(batch, hidden_units, n_inputs, dtype=torch.float64)
            if hidden_map == "offset":
                input_offset = torch.linspace(-2.0, 2.0, hidden_units, dtype=torch.float64).expand(batch, -1)
            else:
                input_offset = torch.zeros(batch, hidden_units, dtype=torch.float64)
        factory = {"dtype": dtype, "device": device}
        self.register_buffer("input_weight", input_weight.to(**factory).contiguous())
        self.register_buffer("input_offset", input_offset.to(**factory).contiguous())
        self.weight = nn.Parameter(torch.zeros(batch, hidden_units, n_outputs, **factory))
        self.bias = nn.Parameter(torch.zeros(batch, n_outputs, **factory))

    def hidden(self, u: torch.Tensor) -> torch.Tensor:
        """u: (B, I) -> hidden outputs ψ: (B, H)."""
        x = torch.einsum("bhi,bi->bh", self.input_weight, u) + self.input_offset
        return rbf_like_activation(x)

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        """u: (B, I) -> q_n: (B, K)."""
        return torch.einsum("bh,bhk->bk", self.hidden(u), self.weight) + self.bias

    def extra_repr(self) -> str:
        b, h, k = self.weight.shape
        return f"seeds={b}, inputs={self.input_weight.shape[-1]}, hidden={h}, outputs={k}, map={self.hidden_map}"
