"""PD control: τ = Kp e + Kd ė, the linear feedback with no switching term and no model.

It is Kd (ė + Λ e) with Λ = Kp / Kd per joint: the sliding surface of a PD law is s = ė + Λ e, so
observers see s (and a zero switching term) as for the sliding controllers.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from neurosmc.control.gains import checked_gain, gain_vector
from neurosmc.control.sliding_mode import ControlOutput, sliding_surface


class ProportionalDerivativeGains:
    """Kp and Kd (diagonals, scalar or per joint; Kd positive, so that s = ė + Kp/Kd e), held as
    tensors: the fused kernel takes them as run-time data. Shared by the PD and computed-torque laws."""

    def __init__(self, Kp: float | Sequence[float] = 400.0, Kd: float | Sequence[float] = 40.0):
        self.Kp = checked_gain(Kp, "Kp")
        self.Kd = checked_gain(Kd, "Kd")
        if min(torch.as_tensor(Kd, dtype=torch.float64).flatten().tolist()) <= 0:
            raise ValueError(f"gain Kd must be positive (s = ė + Kp/Kd e), got {Kd}")
        self._gains: dict = {}

    def gains(self, n: int, dtype, device) -> tuple[torch.Tensor, torch.Tensor]:
        """(Kp, Kd) as (n,) tensors, cached per dtype and device."""
        key = (n, dtype, str(device))
        if key not in self._gains:
            self._gains[key] = (gain_vector(self.Kp, n, "Kp", dtype, device),
                                gain_vector(self.Kd, n, "Kd", dtype, device))
        return self._gains[key]

    def surface_gain(self, n: int, dtype, device) -> torch.Tensor:
        """Λ = Kp / Kd of the law's surface s = ė + Λ e, (n,) (the stability monitors' ṡ)."""
        kp, kd = self.gains(n, dtype, device)
        return kp / kd

    def switching_bound(self, n: int, dtype, device) -> torch.Tensor:
        """k_m = 0: the law has no switching term, so all of Δ is left uncovered."""
        return torch.zeros((), dtype=dtype, device=device)


class PDController(ProportionalDerivativeGains):
    """τ = Kp e + Kd ė; e, ė: (B, n).

    Args:
        Kp: diagonal of the proportional gain (scalar or per joint).
        Kd: diagonal of the derivative gain (scalar or per joint), positive.
    """

    INERTIA_GAINS = ("Kp", "Kd")  # torques per unit of error: gain_scaling shapes them per joint

    uses_network = False

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None) -> ControlOutput:
        if q_n is not None:
            raise ValueError("PDController takes no network output")
        kp, kd = self.gains(e.shape[-1], e.dtype, e.device)
        tau = kp * e + kd * ed
        return ControlOutput(tau=tau, feedback=tau, switching=torch.zeros_like(tau),
                             surface=sliding_surface(e, ed, kp / kd))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(Kp={self.Kp}, Kd={self.Kd})"
