"""The paper's desired path, eq. (40): a circle of radius 0.2 m slanted by 45° about the y axis."""

from __future__ import annotations

import math

import torch


def tilted_plane_axes(tilt: float, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """In-plane unit axes u = (cos θ, 0, −sin θ) and v = (0, 1, 0) of the plane through the y axis
    tilted by θ about it; dtype and device of ``like``. (3,) each."""
    u = torch.tensor([math.cos(tilt), 0.0, -math.sin(tilt)], dtype=like.dtype, device=like.device)
    v = torch.tensor([0.0, 1.0, 0.0], dtype=like.dtype, device=like.device)
    return u, v


class SlantedCircle:
    """x_d(t) = centre + r cos(ωt) (cos θ, 0, −sin θ) + r sin(ωt) (0, 1, 0), θ = tilt.

    With the defaults this is eq. (40) exactly: centre (0.408, 0.408, 0.66), r = 0.2, θ = −π/4,
    ω = 1 rad/s. All methods take t: (T,) and return (T, 3).
    """

    def __init__(
        self,
        center: tuple[float, float, float] = (0.408, 0.408, 0.66),
        radius: float = 0.2,
        tilt: float = -math.pi / 4,
        angular_rate: float = 1.0,
    ):
        if radius <= 0:
            raise ValueError(f"circle radius must be positive, got {radius}")
        self.center = tuple(float(c) for c in center)
        self.radius = float(radius)
        self.tilt = float(tilt)
        self.angular_rate = float(angular_rate)


    @property
    def period(self) -> float:
        """Seconds a lap of the path takes: 2π / ω."""
        return 2.0 * math.pi / abs(self.angular_rate) if self.angular_rate else math.inf
    def _axes(self, t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return tilted_plane_axes(self.tilt, t)

    def position(self, t: torch.Tensor) -> torch.Tensor:
        u, v = self._axes(t)
        phase = self.angular_rate * t[:, None]
        center = torch.tensor(self.center, dtype=t.dtype, device=t.device)
        return center + self.radius * (torch.cos(phase) * u + torch.sin(phase) * v)

    def velocity(self, t: torch.Tensor) -> torch.Tensor:
        u, v = self._axes(t)
        phase = self.angular_rate * t[:, None]
        return self.radius * self.angular_rate * (-torch.sin(phase) * u + torch.cos(phase) * v)

    def acceleration(self, t: torch.Tensor) -> torch.Tensor:
        u, v = self._axes(t)
        phase = self.angular_rate * t[:, None]
        return -self.radius * self.angular_rate**2 * (torch.cos(phase) * u + torch.sin(phase) * v)

    def __repr__(self) -> str:
        return f"SlantedCircle(center={self.center}, radius={self.radius}, tilt={self.tilt:.4f})"
