"""Joint friction of the paper, eq. (41): f_i = sign(x_i) * (k1 * |x_i| + k2).

The paper prints x = q; the physical reading, and the default, is x = q̇ (viscous plus Coulomb
friction). ``argument="position"`` selects the literal reading.
"""

from __future__ import annotations

import torch

_ARGUMENTS = ("velocity", "position")


class JointFriction:
    """Viscous + Coulomb friction torque, batched.

    Args:
        k1: viscous coefficient, a float or per-joint (n,) or per-seed (B, n) tensor.
        k2: Coulomb coefficient, same shapes as k1.
        argument: ``"velocity"`` (physical, default) or ``"position"`` (eq. 41 as printed).
    """

    def __init__(self, k1: float | torch.Tensor = 1.0, k2: float | torch.Tensor = 1.0, argument: str = "velocity"):
        if argument not in _ARGUMENTS:
            raise ValueError(f"friction argument must be one of {_ARGUMENTS}, got {argument!r}")
        self.k1 = k1
        self.k2 = k2
        self.argument = argument

    def __call__(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """q, qd: (B, n) -> friction torque (B, n), opposing the motion (subtracted from tau)."""
        x = qd if self.argument == "velocity" else q
        return torch.sign(x) * (self.k1 * x.abs() + self.k2)

    def scaled(self, scale: torch.Tensor) -> JointFriction:
        """A copy with both coefficients multiplied by scale: (B, 1) or (B, n), per seed."""
        return JointFriction(self.k1 * scale, self.k2 * scale, self.argument)

    def __repr__(self) -> str:
        return f"JointFriction(k1={self.k1}, k2={self.k2}, argument={self.argument!r})"
