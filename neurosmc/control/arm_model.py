"""The controller's model of the arm: D̂(q), Ĉ(q, q̇), Ĝ(q) from the same URDF as the plant, exact by
default, with configurable errors (a mass scale on every link, a payload the model believes in,
and the plant's friction, which eq. (1) leaves out, only when asked for).

The terms are :mod:`neurosmc.robot.unrolled`'s entry-by-entry dynamics on (B,) tensors, elementwise
torch code, so a model-based controller runs fused like any other. Ĉ(q, q̇) y for y ≠ q̇ (eq. 9's
Ĉ(q̇_d + λe)) comes from the bias b(q, v) = C(q, v) v + G(q), which is quadratic in v with
symmetric Christoffel symbols: C(q, q̇) y = [b(q, q̇ + y) − b(q, q̇ − y)] / 4, G cancelling.

Shapes: q, qd, a, y: (B, n) -> (B, n).
"""

from __future__ import annotations

import dataclasses
import math

import torch

from neurosmc.robot import unrolled
from neurosmc.robot.chain_model import ChainModel


@dataclasses.dataclass(frozen=True)
class ModelError:
    """How the controller's model differs from the plant: every link's mass and inertia times
    ``mass_scale``; ``payload`` kg at the end effector; ``friction``: the model includes the plant's
    friction model (eq. 1 has none, so it is off by default)."""

    mass_scale: float = 1.0
    payload: float = 0.0
    friction: bool = False

    def __post_init__(self):
        if not (math.isfinite(self.mass_scale) and self.mass_scale > 0):
            raise ValueError(f"model_error.mass_scale must be a positive number, got {self.mass_scale}")
        if not (math.isfinite(self.payload) and self.payload >= 0):
            raise ValueError(f"model_error.payload must be a non-negative mass in kg, got {self.payload}")


class ArmModel:
    """D̂, Ĉ, Ĝ (and optionally the friction f̂) of an arm.

    Args:
        chain: the arm's chain model (its URDF's), without per-seed payloads.
        error: the model's errors (:class:`ModelError`).
        friction: the configured (nominal) friction module, used only when ``error.friction``: the
            model does not know each seed's perturbed friction.
    """

    def __init__(self, chain: ChainModel, error: ModelError | None = None, friction=None):
        error = error or ModelError()
        if chain.mass.dim() != 1:
            raise ValueError("the controller's model is built from the arm's URDF, without per-seed payloads")
        scaled = dataclasses.replace(chain, mass=chain.mass * error.mass_scale,
                                     inertia_com=chain.inertia_com * error.mass_scale)
        if error.payload > 0:
            loaded = scaled.with_payload(torch.full((1,), error.payload, dtype=chain.mass.dtype))
            scaled = dataclasses.replace(loaded, mass=loaded.mass[0], com=loaded.com[0],
                                         inertia_com=loaded.inertia_com[0])
        self.chain, self.error = scaled, error
        self.friction = friction if error.friction else None

    def mass_matrix_times(self, q: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """D̂(q) a."""
        return torch.einsum("bij,bj->bi", unrolled.mass_matrix(self.chain, q), a)

    def inverse_mass_times(self, q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """D̂(q)⁻¹ y."""
        return unrolled.inverse_mass_times(self.chain, q, y)

    def gravity(self, q: torch.Tensor) -> torch.Tensor:
        """Ĝ(q)."""
        return unrolled.bias_forces(self.chain, q, torch.zeros_like(q))

    def bias(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """Ĉ(q, q̇) q̇ + Ĝ(q)."""
        return unrolled.bias_forces(self.chain, q, qd)

    def coriolis_times(self, q: torch.Tensor, qd: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Ĉ(q, q̇) y."""
        return 0.25 * (unrolled.bias_forces(self.chain, q, qd + y) - unrolled.bias_forces(self.chain, q, qd - y))

    def friction_torque(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor | None:
        """f̂(q, q̇) when the model includes friction, else None."""
        return None if self.friction is None else self.friction(q, qd)
