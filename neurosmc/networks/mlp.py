"""A multilayer perceptron, one seed's (the framework stacks one per seed): one or two hidden layers, all trained.

z = the input scaled to [−1, 1] over its range (inputs.py); h_1 = act(z W_1 + b_1),
[h_2 = act(h_1 W_2 + b_2)], q_n = h W_out + b_out. Hidden weights are drawn from each seed,
N(0, init_scale² / fan-in); hidden biases start at zero; the output layer starts at zero, so
q_n(0) = 0 (and the hidden layers start learning once it has moved: their gradient passes
through it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

from neurosmc.networks.inputs import input_scaling, scaled

ACTIVATIONS = {"tanh": torch.tanh, "relu": torch.relu}


class MLPNetwork(nn.Module):
    """One seed's MLP (built per seed and stacked by the framework: :mod:`neurosmc.networks.stacked`).

    Args:
        n_inputs, n_outputs: sizes of u and q_n.
        hidden: the widths of the hidden layers, one or two of them, e.g. ``[16]`` or ``[16, 16]``.
        activation: ``tanh`` or ``relu``.
        init_scale: the hidden weights' standard deviation times √fan-in.
        input_range: (2, I) low and high value of each input (else [−1, 1]).

    Parameters: ``weight<l>`` (fan-in, fan-out) and ``bias<l>`` (fan-out,) for l = 1.. the hidden
    layers, ``weight_out`` (H, K), ``bias_out`` (K,). Buffers: ``input_centre``,
    ``input_half_width`` (I,).
    """

    OUTPUT_LAYER = ("weight_out", "bias_out")  # q_n is linear in these (learning=lewis tunes them with F)

    def __init__(self, n_inputs: int, n_outputs: int, hidden: Sequence[int] = (16,), activation: str = "tanh",
                 init_scale: float = 1.0, input_range=None):
        super().__init__()
        widths = [int(h) for h in ([hidden] if isinstance(hidden, int) else hidden)]
        if not 1 <= len(widths) <= 2 or min(widths) < 1:
            raise ValueError(f"hidden must list one or two positive layer widths, got {list(widths)}")
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}")
        if not (math.isfinite(init_scale) and init_scale >= 0):
            raise ValueError(f"init_scale must be a non-negative number, got {init_scale}")
        self.activation = activation
        self.layers = len(widths)
        centre, half = input_scaling(input_range, n_inputs)
        self.register_buffer("input_centre", centre)
        self.register_buffer("input_half_width", half)
        fan_in = n_inputs
        for layer, width in enumerate(widths, start=1):  # this seed's draws, layer by layer
            weight = init_scale / math.sqrt(fan_in) * torch.randn(fan_in, width, dtype=torch.float64)
            setattr(self, f"weight{layer}", nn.Parameter(weight))
            setattr(self, f"bias{layer}", nn.Parameter(torch.zeros(width, dtype=torch.float64)))
            fan_in = width
        self.weight_out = nn.Parameter(torch.zeros(fan_in, n_outputs, dtype=torch.float64))
        self.bias_out = nn.Parameter(torch.zeros(n_outputs, dtype=torch.float64))

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        """u: (I,) -> q_n: (K,)."""
        act = ACTIVATIONS[self.activation]
        h = scaled(u, self.input_centre, self.input_half_width)
        for layer in range(1, self.layers + 1):
            h = act(h @ getattr(self, f"weight{layer}") + getattr(self, f"bias{layer}"))
        return h @ self.weight_out + self.bias_out

    def extra_repr(self) -> str:
        widths = [getattr(self, f"weight{layer}").shape[-1] for layer in range(1, self.layers + 1)]
        return f"hidden={widths}, activation={self.activation}, outputs={self.weight_out.shape[-1]}"
