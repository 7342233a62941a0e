"""A figure-eight (lemniscate of Gerono) in a tilted plane, as a second Cartesian path."""

from __future__ import annotations

import math

import torch

from neurosmc.trajectories.slanted_circle import tilted_plane_axes


class FigureEight:
    """x_d(t) = centre + a sin(ωt) u + (a/2) sin(2ωt) v, with u = (cos θ, 0, −sin θ), v = (0, 1, 0).

    It starts at its crossing point, the centre. The defaults put that at the start of the paper's
    circle, so the paper's q0 starts the arm on it. All methods take t: (T,) and return (T, 3).
    """

    def __init__(
        self,
        center: tuple[float, float, float] = (0.408 + 0.2 * math.cos(-math.pi / 4), 0.408,
                                              0.66 - 0.2 * math.sin(-math.pi / 4)),
        amplitude: float = 0.1,
        tilt: float = -math.pi / 4,
        angular_rate: float = 1.0,
    ):
        if amplitude <= 0:
            raise ValueError(f"figure-eight amplitude must be positive, got {amplitude}")
        self.center = tuple(float(c) for c in center)
        self.amplitude = float(amplitude)
        self.tilt = float(tilt)
        self.angular_rate = float(angular_rate)


    @property
    def period(self) -> float:
        """Seconds a lap of the path takes: 2π / ω."""
        return 2.0 * math.pi / abs(self.angular_rate) if self.angular_rate else math.inf
    def _frame(self, t: torch.Tensor):
        u, v = tilted_plane_axes(self.tilt, t)
        return u, v, self.angular_rate * t[:, None]

    def position(self, t: torch.Tensor) -> torch.Tensor:
        u, v, w = self._frame(t)
        center = torch.tensor(self.center, dtype=t.dtype, device=t.device)
        return center + self.amplitude * (torch.sin(w) * u + 0.5 * torch.sin(2 * w) * v)

    def velocity(self, t: torch.Tensor) -> torch.Tensor:
        u, v, w = self._frame(t)
        return self.amplitude * self.angular_rate * (torch.cos(w) * u + torch.cos(2 * w) * v)

    def acceleration(self, t: torch.Tensor) -> torch.Tensor:
        u, v, w = self._frame(t)
        return -self.amplitude * self.angular_rate**2 * (torch.sin(w) * u + 2 * torch.sin(2 * w) * v)

    def __repr__(self) -> str:
        return f"FigureEight(center={self.center}, amplitude={self.amplitude}, tilt={self.tilt:.4f})"
