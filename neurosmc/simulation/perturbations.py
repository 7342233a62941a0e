"""Per-seed perturbations of the plant (off by default): friction scale, per-joint friction
coefficients, link mass scale, payload mass and a payload step.

Each seed draws from its own generator, so seed b of a B-seed run equals a one-seed run with the
same seed. The stream is offset from the network's so the two draws are independent; draws added
later come after the earlier ones, so switching one on leaves the others' values as they were.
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
    mass_scale: (B,) multiplies every link's mass and inertia; viscous_scale, coulomb_scale:
    (B, n) multiply k1 and k2 per joint (None without ``n_joints``); payload_step: (B,) kg added
    at the end effector at the step's time."""

    friction_scale: torch.Tensor
    payload_mass: torch.Tensor
    mass_scale: torch.Tensor
    viscous_scale: torch.Tensor | None = None
    coulomb_scale: torch.Tensor | None = None
    payload_step: torch.Tensor | None = None


def draw_perturbations(
    seeds: Sequence[int], friction_scale_std: float = 0.0, payload_mass_max: float = 0.0,
    mass_scale_std: float = 0.0, friction_coefficient_std: float = 0.0, payload_step_mass_max: float = 0.0,
    n_joints: int | None = None,
) -> SeedPerturbations | None:
    """Friction scale 1 + std·N(0, 1) (clamped at 0), payload U(0, max), link mass scale
    1 + std·N(0, 1) (clamped at 0.1), per-joint friction coefficient scales 1 + std·N(0, 1) each
    (clamped at 0; they need ``n_joints``) and a payload step U(0, max), per seed; None when all
    are off."""
    values = {"friction_scale_std": friction_scale_std, "payload_mass_max": payload_mass_max,
              "mass_scale_std": mass_scale_std, "friction_coefficient_std": friction_coefficient_std,
              "payload_step_mass_max": payload_step_mass_max}
    for name, value in values.items():
        if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
            raise ValueError(f"perturbation.{name} must be a non-negative number, got {value}")
    if not any(values.values()):
        return None
    if friction_coefficient_std > 0 and not (isinstance(n_joints, int) and n_joints > 0):
        raise ValueError("per-joint friction coefficients need the number of joints")
    n = n_joints or 1
    scales, payloads, masses, viscous, coulomb, steps = [], [], [], [], [], []
    for seed in seeds:
        gen = torch.Generator().manual_seed(int(seed) + _STREAM)
        draw = torch.rand(2, generator=gen, dtype=torch.float64)
        normal = torch.randn(1, generator=gen, dtype=torch.float64)
        mass_normal = torch.randn(1, generator=gen, dtype=torch.float64)  # drawn after: the others as before
        step = torch.rand(1, generator=gen, dtype=torch.float64)
        coefficients = torch.randn(2, n, generator=gen, dtype=torch.float64)  # last: its size is the arm's
        scales.append((1.0 + friction_scale_std * normal).clamp_min(0.0))
        payloads.append(payload_mass_max * draw[0])
        masses.append((1.0 + mass_scale_std * mass_normal[0]).clamp_min(0.1))
        viscous.append((1.0 + friction_coefficient_std * coefficients[0]).clamp_min(0.0))
        coulomb.append((1.0 + friction_coefficient_std * coefficients[1]).clamp_min(0.0))
        steps.append(payload_step_mass_max * step[0])
    per_joint = n_joints is not None
    return SeedPerturbations(torch.stack(scales), torch.stack(payloads), torch.stack(masses),
                             torch.stack(viscous) if per_joint else None, torch.stack(coulomb) if per_joint else None,
                             torch.stack(steps))
