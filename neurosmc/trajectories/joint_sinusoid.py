"""A joint-space reference: q_d(t) = q0 + A sin(ω t) per joint."""

from __future__ import annotations

from collections.abc import Sequence

import torch


class JointSinusoid:
    """q_d = q0 + A sin(ω t), q̇_d = A ω cos(ω t), q̈_d = −A ω² sin(ω t); q0 is the run's start.

    Args:
        amplitude: A per joint (rad), or one value for all joints.
        angular_rate: ω per joint (rad/s), or one value for all joints.
    """

    def __init__(self, amplitude: float | Sequence[float] = 0.3, angular_rate: float | Sequence[float] = 1.0):
        self.amplitude = amplitude
        self.angular_rate = angular_rate

    def joint_motion(self, t: torch.Tensor, q0: torch.Tensor):
        """t: (T,), q0: (n,) -> q_d, q̇_d, q̈_d: (T, n) each."""
        n = q0.shape[-1]
        amp = torch.as_tensor(self.amplitude, dtype=t.dtype, device=t.device).flatten().expand(n)
        rate = torch.as_tensor(self.angular_rate, dtype=t.dtype, device=t.device).flatten().expand(n)
        phase = t[:, None] * rate
        return q0 + amp * torch.sin(phase), amp * rate * torch.cos(phase), -amp * rate**2 * torch.sin(phase)

    def __repr__(self) -> str:
        return f"JointSinusoid(amplitude={self.amplitude}, angular_rate={self.angular_rate})"
