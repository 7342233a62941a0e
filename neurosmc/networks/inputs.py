"""The scaling of a network's input to [−1, 1] over its range, shared by the architectures that
want it (Gaussian units, MLPs): q, q̇ and q̈ differ in size by orders of magnitude.

A factory that takes ``input_range`` gets (2, I): the lowest and highest value of each input
over the reference trajectory with zero tracking errors (:func:`neurosmc.experiment.make_network`);
an input with no range there (the errors themselves) keeps ±1.
"""

from __future__ import annotations

import torch


def input_scaling(input_range: torch.Tensor | None, n_inputs: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(centre, half_width), each (I,) in float64: z = (u − centre) / half_width lies in [−1, 1]
    over the range. input_range: (2, I) lowest and highest values, or None for [−1, 1]."""
    if input_range is None:
        low, high = -torch.ones(n_inputs, dtype=torch.float64), torch.ones(n_inputs, dtype=torch.float64)
    else:
        bounds = torch.as_tensor(input_range, dtype=torch.float64)
        if bounds.shape != (2, n_inputs):
            raise ValueError(f"input_range must be (2, {n_inputs}): the low and high value of each input, "
                             f"got shape {tuple(bounds.shape)}")
        low, high = bounds[0], bounds[1]
        if not bool(torch.isfinite(bounds).all()) or bool((high < low).any()):
            raise ValueError("input_range must be finite with low <= high")
    centre = 0.5 * (low + high)
    half = 0.5 * (high - low)
    half = torch.where(half > 1e-12 * (1.0 + centre.abs()), half, torch.ones_like(half))  # no range: ±1
    return centre.contiguous(), half.contiguous()


def scaled(u: torch.Tensor, centre: torch.Tensor, half_width: torch.Tensor) -> torch.Tensor:
    """u: (..., I) -> (..., I) in [−1, 1] over the input range."""
    return (u - centre) / half_width
