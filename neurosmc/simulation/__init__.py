"""State, integrators, timing, perturbations, actuators and sensors, observers and the batched closed loop."""

from neurosmc.simulation.actuators import Actuator, MotorLag
from neurosmc.simulation.closed_loop import (
    FastPathError,
    FastPathFallback,
    SimulationResult,
    fused_loop_or_reason,
    simulate,
)
from neurosmc.simulation.disturbances import Disturbance
from neurosmc.simulation.encoder import Encoder
from neurosmc.simulation.integrators import INTEGRATORS, rk4_step, semi_implicit_euler_step
from neurosmc.simulation.observers import Observer, Sample, Tap
from neurosmc.simulation.perturbations import SeedPerturbations, draw_perturbations
from neurosmc.simulation.plant import Plant, PlantChange
from neurosmc.simulation.recording import TrajectoryRecorder
from neurosmc.simulation.seed_subset import SeedSubset
from neurosmc.simulation.sensor_noise import SensorNoise
from neurosmc.simulation.settings import SimulationSettings

__all__ = [
    "INTEGRATORS",
    "Actuator",
    "Disturbance",
    "Encoder",
    "FastPathError",
    "FastPathFallback",
    "Observer",
    "MotorLag",
    "Plant",
    "PlantChange",
    "Sample",
    "SeedPerturbations",
    "SeedSubset",
    "SensorNoise",
    "SimulationResult",
    "SimulationSettings",
    "Tap",
    "TrajectoryRecorder",
    "draw_perturbations",
    "rk4_step",
    "semi_implicit_euler_step",
    "fused_loop_or_reason", "simulate",
]
