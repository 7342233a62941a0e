"""Timing of a closed-loop run."""

from __future__ import annotations

import dataclasses

import torch

from neurosmc.simulation.integrators import INTEGRATORS


@dataclasses.dataclass(frozen=True)
class SimulationSettings:
    """Args:
        dt: control period in seconds (zero-order hold on τ).
        duration: simulated time T; must be a whole number of control periods.
        plant_dt: plant integration step; dt must be an integer multiple of it.
        integrator: ``rk4`` or ``semi_implicit_euler``.
        divergence_velocity: a seed whose |q̇| exceeds this (rad/s), or whose state is not
            finite, is marked diverged and frozen.
    """

    dt: float = 1e-3
    duration: float = 10.0
    plant_dt: float = 5e-4
    integrator: str = "rk4"
    divergence_velocity: float = 1e3

    def __post_init__(self):
        if not (self.dt > 0 and self.plant_dt > 0 and self.duration > 0):
            raise ValueError(
                f"dt, plant_dt and duration must be positive (got {self.dt}, {self.plant_dt}, {self.duration})"
            )
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {sorted(INTEGRATORS)}, got {self.integrator!r}")
        ratio = self.dt / self.plant_dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(f"the control period dt={self.dt} is not an integer multiple of plant_dt={self.plant_dt}")
        samples = self.duration / self.dt
        if abs(samples - round(samples)) > 1e-6 * samples:
            raise ValueError(f"duration={self.duration} is not a whole number of control periods dt={self.dt}")

    @property
    def substeps(self) -> int:
        return round(self.dt / self.plant_dt)

    @property
    def num_samples(self) -> int:
        return round(self.duration / self.dt)

    def control_times(self) -> torch.Tensor:
        """(T,) control instants k dt, float64."""
        return torch.arange(self.num_samples, dtype=torch.float64) * self.dt

    def __repr__(self) -> str:
        return (
            f"SimulationSettings(dt={self.dt}, duration={self.duration}, substeps={self.substeps}, "
            f"integrator={self.integrator!r})"
        )
