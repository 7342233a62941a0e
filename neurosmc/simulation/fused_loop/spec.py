"""What a kernel is made for: the run's components, sizes and choices, read by every stage."""

from __future__ import annotations

import dataclasses
import math

import torch
from torch import nn

from neurosmc.simulation import observers as obs
from neurosmc.simulation.plant import Plant
from neurosmc.simulation.settings import SimulationSettings
from neurosmc.trajectories import JointReference


@dataclasses.dataclass(frozen=True)
class LoopSpec:
    """plant, reference, controller, network, learning, settings: the run's; accumulators: its
    accumulating observers (the metrics), in order; batch B and joints n; ctype and width: the C
    element type and the seeds per SIMD vector; stability_gains: (λ, k_m) of the stability
    monitors, or None; switch: the sample from which a changed arm (a payload step) acts, or
    None; unroll_limit: the array form's threshold; constants_as_data: tensor constants as data;
    state_shapes: the components' state blocks (``<kind>.<name>``) with their per-seed
    shapes, in order."""

    plant: Plant
    reference: JointReference
    controller: object
    network: nn.Module | None
    learning: object
    settings: SimulationSettings
    accumulators: tuple
    batch: int
    n: int
    dtype: torch.dtype
    ctype: str
    width: int
    stability_gains: tuple | None
    switch: int | None
    unroll_limit: int
    constants_as_data: bool
    state_shapes: tuple[tuple[str, tuple[int, ...]], ...] = ()

    @property
    def state(self) -> tuple[str, ...]:
        """The names of the components' state blocks."""
        return tuple(name for name, _ in self.state_shapes)

    @property
    def padded(self) -> int:
        """B rounded up to a whole number of vectors."""
        return math.ceil(self.batch / self.width) * self.width

    @property
    def cartesian(self) -> bool:
        return self.reference.position is not None

    @property
    def noisy(self) -> bool:
        """Whether the plant has a noise stream (a sensor's, a disturbance's: the kernel reads their
        numbers per call)."""
        return bool(self.plant.noise_sources())

    def noise_channels(self) -> dict[str, tuple[int, int]]:
        """Each noise stream's channels in the kernel's noise block: name -> (first, count)."""
        out, first = {}, 0
        for name, source in self.plant.noise_sources():
            out[name] = (first, source.channels)
            first += source.channels
        return out

    def fields(self) -> dict[str, obs.Field]:
        """The record fields this run has (:data:`~neurosmc.simulation.observers.FIELDS`)."""
        has = {None: True, "network": self.network is not None,
               "learning": self.network is not None and self.learning is not None,
               "stability": self.stability_gains is not None, "actuator": self.plant.actuator is not None,
               "disturbance": self.plant.disturbance is not None}
        return {name: field for name, field in obs.FIELDS.items() if has[field.needs]}
