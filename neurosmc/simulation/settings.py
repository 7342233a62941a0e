"""Timing of a closed-loop run."""

from __future__ import annotations

import dataclasses
import math

import torch

from neurosmc.codegen.arrays import UNROLL_LIMIT
from neurosmc.simulation.integrators import INTEGRATORS

DEFAULT_SUBSTEPS = 2  # plant steps per control sample when neither substeps nor plant_dt is given
BACKENDS = ("auto", "fused", "compiled", "eager")  # how the loop executes (SimulationSettings.backend)
MAX_SAMPLES = 50_000_000  # control samples of one run (14 h at 1 ms): a (T, 3n) reference of 3.6 GB at n = 3


@dataclasses.dataclass(frozen=True)
class SimulationSettings:
    """Args:
        dt: control period in seconds (zero-order hold on τ).
        duration: simulated time T; must be a whole number of control periods.
        substeps: plant integration steps per control period (default :data:`DEFAULT_SUBSTEPS`, 2).
        plant_dt: the plant step instead (dt must be an integer multiple of it); give one of
            ``substeps`` and ``plant_dt``, or both when they agree.
        integrator: ``rk4`` or ``semi_implicit_euler``.
        divergence_velocity: a seed whose |q̇| exceeds this (rad/s), or whose state is not
            finite, is marked diverged and frozen.
        plant_kernel: on the eager loop on the CPU, the plant's integration over one control period
            as one kernel generated from the plant's own code by the fused kernel's stages
            (:mod:`neurosmc.simulation.fused_loop.plant_period`; the same numbers to round-off,
            built once per arm and cached on disk); False, or a plant it cannot generate, runs it
            op by op.
        backend: how the loop executes (:data:`BACKENDS`): ``auto`` (default): the whole loop as one
            generated kernel (:mod:`neurosmc.simulation.fused_loop`) whenever it can be built, else
            the eager loop with a notice saying why; ``fused`` insists on the kernel (an error when
            it cannot be built); ``compiled``: the plant's period alone compiled by
            ``torch.compile`` (:mod:`neurosmc.simulation.compiled_plant`), the rest eager;
            ``eager``: every component op by op.
        num_threads: CPU threads; None (default) picks what the batch can use (the fused kernel:
            up to the available cores, at least 8 vectors of seeds each; the eager loop: one below
            4096 seeds, where tiny tensor operations are faster on one thread).
        unroll_limit: in the fused kernel, a component's tensors of more elements than this per
            seed (a network's weight matrices) are arrays computed in loops; smaller ones element by
            element, each its own statement (faster to run, slower to build). Default 64: the
            paper's network unrolled, an MLP of 16 hidden units or more in loops.
    """

    dt: float = 1e-3
    duration: float = 10.0
    plant_dt: float | None = None
    integrator: str = "rk4"
    divergence_velocity: float = 1e3
    substeps: int | None = None
    plant_kernel: bool = True
    backend: str = "auto"
    num_threads: int | None = None
    unroll_limit: int = UNROLL_LIMIT

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}")
        if self.num_threads is not None and (int(self.num_threads) != self.num_threads or self.num_threads < 1):
            raise ValueError(f"num_threads must be a positive integer or auto, got {self.num_threads}")
        if isinstance(self.unroll_limit, bool) or int(self.unroll_limit) != self.unroll_limit or self.unroll_limit < 0:
            raise ValueError(f"unroll_limit must be a whole number of elements, 0 or more, got {self.unroll_limit}")
        object.__setattr__(self, "unroll_limit", int(self.unroll_limit))
        if self.substeps is not None and (int(self.substeps) != self.substeps or self.substeps < 1):
            raise ValueError(f"substeps must be a positive integer, got {self.substeps}")
        if self.plant_dt is None:
            object.__setattr__(self, "substeps", int(self.substeps or DEFAULT_SUBSTEPS))
            object.__setattr__(self, "plant_dt", self.dt / self.substeps if self.dt > 0 else 0.0)
        if not all(math.isfinite(x) and x > 0 for x in (self.dt, self.plant_dt, self.duration)):
            raise ValueError(
                f"dt, plant_dt and duration must be positive and finite (got {self.dt}, {self.plant_dt}, "
                f"{self.duration})"
            )
        if not (math.isfinite(self.divergence_velocity) and self.divergence_velocity > 0):
            raise ValueError(f"sim.divergence_velocity must be a positive velocity in rad/s, got "
                             f"{self.divergence_velocity}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {sorted(INTEGRATORS)}, got {self.integrator!r}")
        ratio = self.dt / self.plant_dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(f"the control period dt={self.dt} is not an integer multiple of plant_dt={self.plant_dt}")
        if self.substeps is not None and self.substeps != round(ratio):
            raise ValueError(f"substeps={self.substeps} disagrees with dt/plant_dt = {self.dt}/{self.plant_dt}")
        object.__setattr__(self, "substeps", round(ratio))
        samples = self.duration / self.dt
        if samples > MAX_SAMPLES:
            raise ValueError(f"duration / dt = {samples:.3g} control samples; one run takes at most {MAX_SAMPLES:.0e} "
                             "(its reference alone would not fit in memory): shorten sim.duration or lengthen sim.dt")
        if abs(samples - round(samples)) > 1e-6 * samples:
            raise ValueError(f"duration={self.duration} is not a whole number of control periods dt={self.dt}")

    @property
    def num_samples(self) -> int:
        return round(self.duration / self.dt)

    def control_times(self) -> torch.Tensor:
        """(T,) control instants k dt, float64."""
        return torch.arange(self.num_samples, dtype=torch.float64) * self.dt

    def __repr__(self) -> str:
        return (
            f"SimulationSettings(dt={self.dt}, duration={self.duration}, substeps={self.substeps}, "
            f"integrator={self.integrator!r}, backend={self.backend!r})"
        )
