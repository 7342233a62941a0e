"""Per-seed perturbations of the plant (off by default): friction scale, link mass scale and payload mass.

Each seed draws from its own generator, so seed b of a B-seed run equals a one-seed run with the
same seed. The stream is offset from the network's so the two draws are independent.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import torch

_STREAM = 1_000_003  # offset of the perturbation stream from the network stream


@dataclasses.dataclass(frozen=True)
class SeedPerturbations:
    """friction_scale: (B, 1) multiplies k1 and k2; payload_mass: (B,) kg at the end effector;
    mass_scale: (B,) multiplies every link's mass and inertia."""

    friction_scale: torch.Tensor
    payload_mass: torch.Tensor
    mass_scale: torch.Tensor


def draw_perturbations(
    seeds: Sequence[int], friction_scale_std: float = 0.0, payload_mass_max: float = 0.0,
    mass_scale_std: float = 0.0,
) -> SeedPerturbations | None:
    """Friction scale 1 + std·N(0, 1) (clamped at 0), payload U(0, max) and link mass scale
    1 + std·N(0, 1) (clamped at 0.1), per seed; None when all are off."""
    for name, value in (("friction_scale_std", friction_scale_std), ("payload_mass_max", payload_mass_max),
                        ("mass_scale_std", mass_scale_std)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a non-negative number, got {value}")
    if friction_scale_std == 0 and payload_mass_max == 0 and mass_scale_std == 0:
        return None
    scales, payloads, masses = [], [], []
    for seed in seeds:
        gen = torch.Generator().manual_seed(int(seed) + _STREAM)
        draw = torch.rand(2, generator=gen, dtype=torch.float64)
        normal = torch.randn(1, generator=gen, dtype=torch.float64)
        mass_normal = torch.randn(1, generator=gen, dtype=torch.float64)  # drawn last: the others as before
        scales.append((1.0 + friction_scale_std * normal).clamp_min(0.0))
        payloads.append(payload_mass_max * draw[0])
        masses.append((1.0 + mass_scale_std * mass_normal[0]).clamp_min(0.1))
    return SeedPerturbations(torch.stack(scales), torch.stack(payloads), torch.stack(masses))
