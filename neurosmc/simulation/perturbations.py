"""Per-seed perturbations of the plant (off by default): friction scale and payload mass.

Each seed draws from its own generator, so seed b of a B-seed run equals a one-seed run with the
same seed. The stream is offset from the network's so the two draws are independent.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import torch

_STREAM = 1_000_003  # offset of the perturbation stream from the network stream


@dataclasses.dataclass(frozen=True)
class SeedPerturbations:
    """friction_scale: (B, 1) multiplies k1 and k2; payload_mass: (B,) kg at the end effector."""

    friction_scale: torch.Tensor
    payload_mass: torch.Tensor


def draw_perturbations(
    seeds: Sequence[int], friction_scale_std: float = 0.0, payload_mass_max: float = 0.0
) -> SeedPerturbations | None:
    """Friction scale 1 + std·N(0, 1) (clamped at 0) and payload U(0, max), per seed; None when
    both are off."""
    if friction_scale_std < 0 or payload_mass_max < 0:
        raise ValueError("friction_scale_std and payload_mass_max must be non-negative")
    if friction_scale_std == 0 and payload_mass_max == 0:
        return None
    scales, payloads = [], []
    for seed in seeds:
        gen = torch.Generator().manual_seed(int(seed) + _STREAM)
        draw = torch.rand(2, generator=gen, dtype=torch.float64)
        normal = torch.randn(1, generator=gen, dtype=torch.float64)
        scales.append((1.0 + friction_scale_std * normal).clamp_min(0.0))
        payloads.append(payload_mass_max * draw[0])
    return SeedPerturbations(torch.stack(scales), torch.stack(payloads))
