"""The switching function of a sliding controller's robust term Ks f(s).

- ``sign``: sgn(s) (the paper; sgn(0) = 0);
- ``saturation``: sat(s / φ) = clamp(s / φ, −1, 1), linear inside the boundary layer |s| < φ and
  sgn(s) outside it;
- ``tanh``: tanh(s / φ), smooth everywhere.

Shapes: s (B, n); φ a number or (n,) per joint.
"""

from __future__ import annotations

import torch

SWITCHING = ("sign", "saturation", "tanh")
BOUNDARY_LAYER = 0.05  # φ of saturation and tanh, rad/s (the paper switches by sign: no φ)


def switching_function(s: torch.Tensor, kind: str, boundary_layer: torch.Tensor | float) -> torch.Tensor:
    """f(s) of the kind named, elementwise: (B, n) -> (B, n) in [−1, 1]."""
    if kind == "sign":
        return torch.sign(s)
    if kind == "saturation":
        return torch.clamp(s / boundary_layer, -1.0, 1.0)
    if kind == "tanh":
        return torch.tanh(s / boundary_layer)
    raise ValueError(f"switching must be one of {SWITCHING}, got {kind!r}")
