"""The paper's "RBF-like" one-hidden-layer network (eqs. 6–7), one independent copy per seed.

ψ_j = (1 − exp(−x_j)) / (1 + exp(−x_j)) = tanh(x_j / 2)    (eq. 6, computed as tanh: no overflow)
q_n,k = Σ_j ψ_j w_jk + b_k                                   (eq. 7)

The output weights w and biases b learn; the input-to-hidden map x_j = V_j·u + c_j is fixed. The
paper's Fig. 1 has no input weights, which would make every hidden unit identical, so the map is
an option: ``random`` (V, c ~ N(0, 1) drawn from each seed; default), ``offset`` (V = 1, c evenly
spaced in [−2, 2]), ``identical`` (V = 1, c = 0: the literal reading).
"""

from __future__ import annotations

import torch
from torch import nn

from neurosmc import paper

HIDDEN_MAPS = ("random", "offset", "identical")


def rbf_like_activation(x: torch.Tensor) -> torch.Tensor:
    """Eq. (6): (1 − e^{−x}) / (1 + e^{−x}), evaluated as tanh(x/2), finite for any finite x."""
    return torch.tanh(0.5 * x)


class RBFLikeNetwork(nn.Module):
    """One seed's network, an ordinary module the framework builds once per seed under that seed's
    random state and stacks (:mod:`neurosmc.networks.stacked`). Output weights start at zero, so
    q_n(0) = 0.

    Args:
        n_inputs: size of the input u.
        n_outputs: size of the output q_n (the number of joints).
        hidden_units: N_H (6 in the paper).
        hidden_map: ``random``, ``offset`` or ``identical`` (see the module docstring).

    Parameters: ``weight`` (H, K), ``bias`` (K,). Buffers: ``input_weight`` (H, I),
    ``input_offset`` (H,).
    """

    OUTPUT_LAYER = ("weight", "bias")  # q_n is linear in these (learning=lewis tunes them with F)

    def __init__(self, n_inputs: int, n_outputs: int, hidden_units: int = paper.HIDDEN_UNITS,
                 hidden_map: str = "random"):
        super().__init__()
        if hidden_map not in HIDDEN_MAPS:
            raise ValueError(f"hidden_map must be one of {HIDDEN_MAPS}, got {hidden_map!r}")
        if hidden_units < 1:
            raise ValueError(f"hidden_units must be at least 1, got {hidden_units}")
        self.hidden_map = hidden_map
        if hidden_map == "random":  # this seed's draw: V and c ~ N(0, 1)
            drawn = torch.randn(hidden_units, n_inputs + 1, dtype=torch.float64)  # (H, I + 1)
            input_weight, input_offset = drawn[:, :n_inputs], drawn[:, n_inputs]
        else:
            input_weight = torch.ones(hidden_units, n_inputs, dtype=torch.float64)
            input_offset = (torch.linspace(-2.0, 2.0, hidden_units, dtype=torch.float64) if hidden_map == "offset"
                            else torch.zeros(hidden_units, dtype=torch.float64))
        self.register_buffer("input_weight", input_weight.contiguous())
        self.register_buffer("input_offset", input_offset.contiguous())
        self.weight = nn.Parameter(torch.zeros(hidden_units, n_outputs, dtype=torch.float64))
        self.bias = nn.Parameter(torch.zeros(n_outputs, dtype=torch.float64))

    def hidden(self, u: torch.Tensor) -> torch.Tensor:
        """u: (I,) -> the hidden outputs ψ: (H,) (eq. 6)."""
        return rbf_like_activation(self.input_weight @ u + self.input_offset)

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        """u: (I,) -> q_n: (K,) (eq. 7)."""
        return self.hidden(u) @ self.weight + self.bias

    def extra_repr(self) -> str:
        h, k = self.weight.shape
        return f"inputs={self.input_weight.shape[-1]}, hidden={h}, outputs={k}, map={self.hidden_map}"
