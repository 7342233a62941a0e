"""Joint friction of the paper, eq. (41): f_i = sign(x_i) * (k1 * |x_i| + k2).

The paper prints x = q; the physical reading, and the default, is x = q̇ (viscous plus Coulomb
friction). ``argument="position"`` selects the literal reading.

A friction model is any callable ``friction(q, qd) -> (B, n)`` written in torch (the fused kernel
is generated from the same code). Coefficients given per seed, (B, 1) or (B, n), are buffers of
the module (per-seed data of the kernel); per-joint (n,) or scalar ones are shared tensors (also
run-time data: a sweep over a coefficient reuses one kernel).
"""

from __future__ import annotations

import torch
from torch import nn

_ARGUMENTS = ("velocity", "position")


class JointFriction(nn.Module):
    """Viscous + Coulomb friction torque, batched.

    Args:
        k1: viscous coefficient, a float or per-joint (n,) or per-seed (B, 1) / (B, n) tensor.
        k2: Coulomb coefficient, same shapes as k1.
        argument: ``"velocity"`` (physical, default) or ``"position"`` (eq. 41 as printed).
    """

    def __init__(self, k1: float | torch.Tensor = 1.0, k2: float | torch.Tensor = 1.0, argument: str = "velocity"):
        super().__init__()
        if argument not in _ARGUMENTS:
            raise ValueError(f"friction argument must be one of {_ARGUMENTS}, got {argument!r}")
        for name, value in (("k1", k1), ("k2", k2)):
            value = torch.as_tensor(value, dtype=value.dtype if isinstance(value, torch.Tensor) else torch.float64)
            if value.dim() == 2:
                self.register_buffer(name, value)  # one row per seed
            else:
                setattr(self, name, value)
        self.argument = argument

    def forward(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """q, qd: (B, n) -> friction torque (B, n), opposing the motion (subtracted from tau)."""
        x = qd if self.argument == "velocity" else q
        return torch.sign(x) * (self.k1.to(x) * x.abs() + self.k2.to(x))  # eq. (41)

    def scaled(self, scale: torch.Tensor, coulomb_scale: torch.Tensor | None = None) -> JointFriction:
        """A copy with both coefficients multiplied by scale, (B, 1) or (B, n) per seed; with
        ``coulomb_scale``, k1 by ``scale`` and k2 by ``coulomb_scale``."""
        return JointFriction(self.k1 * scale, self.k2 * (scale if coulomb_scale is None else coulomb_scale),
                             self.argument)

    def extra_repr(self) -> str:
        def shown(value):
            return f"per seed {tuple(value.shape)}" if value.dim() == 2 else value.tolist()

        return f"k1={shown(self.k1)}, k2={shown(self.k2)}, argument={self.argument!r}"
