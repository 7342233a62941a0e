"""Per-seed perturbations of the plant (off by default): friction scale, per-joint friction
coefficients, link mass scale (one for every link, and each link's own), payload mass, a payload
step, and the starting state (an offset of q0 and a starting velocity).

Each seed draws from its own generator, so seed b of a B-seed run equals a one-seed run with the
same seed. The stream is offset from the network's so the two draws are independent; draws added
later come after the earlier ones, so switching one on leaves the others' values as they were.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import torch

_STREAM = 1_000_003  # offset of the perturbation stream from the network stream


@dataclasses.dataclass(frozen=True)
class SeedPerturbations:
    """friction_scale: (B, 1) multiplies k1 and k2; payload_mass: (B,) kg at the end effector;
    mass_scale: (B,) multiplies every link's mass and inertia; viscous_scale, coulomb_scale:
    (B, n) multiply k1 and k2 per joint (None without ``n_joints``); payload_step: (B,) kg added
    at the end effector at the step's time; link_scale: (B, n) each link's own mass scale (on top of
    mass_scale); start_offset, start_velocity: (B, n) added to q0 and q̇0 = 0 (None without
    ``n_joints``)."""

    friction_scale: torch.Tensor
    payload_mass: torch.Tensor
    mass_scale: torch.Tensor
    viscous_scale: torch.Tensor | None = None
    coulomb_scale: torch.Tensor | None = None
    payload_step: torch.Tensor | None = None
    link_scale: torch.Tensor | None = None
    start_offset: torch.Tensor | None = None
    start_velocity: torch.Tensor | None = None


Amount = float | torch.Tensor  # a number for every seed, or one per seed ((B,): a grid's cells)


def per_seed_amount(name: str, value: Amount, batch: int) -> torch.Tensor:
    """``value`` as (B,) float64, one per seed; a one-line ``ValueError`` naming
    ``perturbation.<name>`` for a negative, non-finite or wrongly sized one."""
    ok_type = isinstance(value, torch.Tensor) or (isinstance(value, int | float) and not isinstance(value, bool))
    amount = torch.as_tensor(value, dtype=torch.float64).detach().cpu() if ok_type else None
    if amount is None or amount.dim() > 1 or (amount.dim() == 1 and amount.shape[0] != batch) \
            or not bool(torch.isfinite(amount).all()) or bool((amount < 0).any()):
        shown = f"per seed, shape {tuple(amount.shape)}" if amount is not None and amount.dim() else value
        raise ValueError(f"perturbation.{name} must be a non-negative number (or one per seed of the {batch}), "
                         f"got {shown}")
    return amount.expand(batch) if amount.dim() == 0 else amount


def is_on(value: Amount) -> bool:
    """Whether a perturbation's amount is above zero for some seed."""
    return bool((torch.as_tensor(value) > 0).any())


def draw_perturbations(
    seeds: Sequence[int], friction_scale_std: Amount = 0.0, payload_mass_max: Amount = 0.0,
    mass_scale_std: Amount = 0.0, friction_coefficient_std: Amount = 0.0, payload_step_mass_max: Amount = 0.0,
    n_joints: int | None = None, link_mass_scale_std: Amount = 0.0, start_offset_std: Amount = 0.0,
    start_velocity_std: Amount = 0.0,
) -> SeedPerturbations | None:
    """Friction scale 1 + std·N(0, 1) (clamped at 0), payload U(0, max), link mass scale
    1 + std·N(0, 1) (clamped at 0.1), per-joint friction coefficient scales 1 + std·N(0, 1) each
    (clamped at 0; they need ``n_joints``), a payload step U(0, max), each link's own mass scale
    1 + std·N(0, 1) (clamped at 0.1), and a starting offset of each joint's angle and a starting
    velocity, std·N(0, 1) each (rad, rad/s; these three need ``n_joints``), per seed; None when all
    are off. Each amount is a number or one per seed ((B,)); a seed's draws are the same whatever
    the amounts, so seed b of two cells of a grid differ only by them."""
    values = {"friction_scale_std": friction_scale_std, "payload_mass_max": payload_mass_max,
              "mass_scale_std": mass_scale_std, "friction_coefficient_std": friction_coefficient_std,
              "payload_step_mass_max": payload_step_mass_max, "link_mass_scale_std": link_mass_scale_std,
              "start_offset_std": start_offset_std, "start_velocity_std": start_velocity_std}
    amounts = {name: per_seed_amount(name, value, len(seeds)) for name, value in values.items()}
    if not any(is_on(a) for a in amounts.values()):
        return None
    (friction_scale_std, payload_mass_max, mass_scale_std, friction_coefficient_std, payload_step_mass_max,
     link_mass_scale_std, start_offset_std, start_velocity_std) = (amounts[name] for name in values)
    per_joint_on = [name for name in ("friction_coefficient_std", "link_mass_scale_std", "start_offset_std",
                                      "start_velocity_std") if is_on(amounts[name])]
    if per_joint_on and not (isinstance(n_joints, int) and n_joints > 0):
        raise ValueError(f"perturbation.{per_joint_on[0]} needs the number of joints")
    n = n_joints or 1
    scales, payloads, masses, viscous, coulomb, steps = [], [], [], [], [], []
    links, offsets, velocities = [], [], []
    for b, seed in enumerate(seeds):
        gen = torch.Generator().manual_seed(int(seed) + _STREAM)
        draw = torch.rand(2, generator=gen, dtype=torch.float64)
        normal = torch.randn(1, generator=gen, dtype=torch.float64)
        mass_normal = torch.randn(1, generator=gen, dtype=torch.float64)  # drawn after: the others as before
        step = torch.rand(1, generator=gen, dtype=torch.float64)
        coefficients = torch.randn(2, n, generator=gen, dtype=torch.float64)  # its size is the arm's
        start = torch.randn(3, n, generator=gen, dtype=torch.float64)  # after: the others as before
        scales.append((1.0 + friction_scale_std[b] * normal).clamp_min(0.0))
        payloads.append(payload_mass_max[b] * draw[0])
        masses.append((1.0 + mass_scale_std[b] * mass_normal[0]).clamp_min(0.1))
        viscous.append((1.0 + friction_coefficient_std[b] * coefficients[0]).clamp_min(0.0))
        coulomb.append((1.0 + friction_coefficient_std[b] * coefficients[1]).clamp_min(0.0))
        steps.append(payload_step_mass_max[b] * step[0])
        links.append((1.0 + link_mass_scale_std[b] * start[0]).clamp_min(0.1))
        offsets.append(start_offset_std[b] * start[1])
        velocities.append(start_velocity_std[b] * start[2])
    per_joint = n_joints is not None

    def joints(rows):
        return torch.stack(rows) if per_joint else None

    return SeedPerturbations(torch.stack(scales), torch.stack(payloads), torch.stack(masses), joints(viscous),
                             joints(coulomb), torch.stack(steps), joints(links), joints(offsets), joints(velocities))
