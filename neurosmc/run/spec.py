"""A run as a value: :class:`RunSpec`, every component and setting of one run, built in code or
from a composed config (:mod:`neurosmc.run.config`); :func:`neurosmc.run.run` runs it.

A spec's batch is cut into slices (:class:`~neurosmc.experiment.Slice`), each reporting as a run
of its own: one configuration on ``seeds``; the paper's comparison (``compare=True``: the
controller's SMC half at a learning rate of 0, then its learning half, on the same seeds); or a
grid's cells (``grid``: cell c on the same seeds, its numbers held per seed by the components).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import torch

from neurosmc.experiment import NetworkFactory, Slice, build_plant, build_reference
from neurosmc.grid import Grid
from neurosmc.robot import JointFriction, RigidBodyRobot
from neurosmc.simulation import Observer, Plant, SimulationSettings
from neurosmc.simulation.actuators import Actuator
from neurosmc.simulation.closed_loop import APPLIED_WITHOUT_LIMIT
from neurosmc.simulation.disturbances import Disturbance
from neurosmc.simulation.encoder import Encoder
from neurosmc.trajectories import JointReference

LoggerFactory = Callable[[Path], Observer]  # log_dir -> an observer writing there (TensorBoardLogger)


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """Everything one run is. Shapes: n joints, S = len(seeds), B the batch (S, 2 S for a
    comparison, len(grid) S for a grid).

    Args:
        robot: the arm (its dtype and device are the run's).
        path: the desired path (a Cartesian one, solved by inverse kinematics on q0's branch, or a
            joint-space one with ``joint_motion``).
        controller: the control law, for the whole batch (a grid's numbers per seed, (B, 1) or (B, n)).
        settings: the loop's timing and execution path.
        q0: (n,) the starting joint angles, on the path's start.
        seeds: the seed values; seed b is a one-seed run of seeds[b].
        network: the network factory (:mod:`neurosmc.networks`), None for none.
        learning: the online rule (:mod:`neurosmc.learning`), None to keep the weights.
        friction: the plant's joint friction, None for none.
        perturbation: :func:`~neurosmc.experiment.build_plant`'s amounts, each a number or (B,).
        actuator: :class:`~neurosmc.simulation.actuators.Actuator`'s amounts (``effort``,
            ``rate_limit``, ``time_constant``, ``delay``; each a number, one per joint, or per seed of
            the batch; ``effort="urdf"``: the robot's URDF limits); {} for the ideal actuator.
        sensor: :class:`~neurosmc.simulation.encoder.Encoder`'s amounts (``bias_std``,
            ``counts_per_revolution``, ``velocity``, ``velocity_cutoff``, ``delay``), its noise
            ``perturbation``'s ``sensor_noise_q`` / ``sensor_noise_qd``; {} for the ideal sensor.
        disturbance: :class:`~neurosmc.simulation.disturbances.Disturbance`'s amounts (its
            amplitudes a number, one per joint, or per seed of the batch); {} for none.
        metrics: :class:`~neurosmc.metrics.TrackingMetrics`' options.
        compare: the paper's comparison (the controller must use a network).
        grid: the grid whose cells the batch holds (the components built with its numbers).
        reference: the desired joint trajectory on the control grid (None: solved from ``path``).
        singular_tolerance: a Cartesian path nearer a singularity than this is refused (m/rad).
        record_every: samples between recorded points (None: at most 5000 points a run).
        figures, animation: what :meth:`Report.save` draws (PNGs; arm.gif).
        logger: a factory of the logger a run given an output directory writes into (None: none).
        observers: more observers of the whole batch.
        name: the controller's name in the metrics (default: its class's).
        config: the resolved config the spec was built from (recorded in run_info.json), or None.
    """

    robot: RigidBodyRobot
    path: object
    controller: object
    settings: SimulationSettings
    q0: torch.Tensor
    seeds: tuple[int, ...]
    network: NetworkFactory | None = None
    learning: object | None = None
    friction: JointFriction | None = None
    perturbation: Mapping[str, object] = dataclasses.field(default_factory=dict)
    actuator: Mapping[str, object] = dataclasses.field(default_factory=dict)
    sensor: Mapping[str, object] = dataclasses.field(default_factory=dict)
    disturbance: Mapping[str, object] = dataclasses.field(default_factory=dict)
    metrics: Mapping[str, object] = dataclasses.field(default_factory=dict)
    compare: bool = False
    grid: Grid | None = None
    reference: JointReference | None = None
    singular_tolerance: float = 1e-3
    record_every: int | None = None
    figures: bool = True
    animation: bool = False
    logger: LoggerFactory | None = None
    observers: Sequence[Observer] = ()
    name: str | None = None
    config: dict | None = None

    def __post_init__(self):
        object.__setattr__(self, "seeds", tuple(int(s) for s in self.seeds))
        if not self.seeds:
            raise ValueError("a run needs at least one seed")
        q0 = torch.as_tensor(self.q0, dtype=self.robot.dtype, device=self.robot.device)
        if q0.shape != (self.robot.n_joints,):
            raise ValueError(f"q0 has shape {tuple(q0.shape)}, the arm has {self.robot.n_joints} joints")
        object.__setattr__(self, "q0", q0)
        if getattr(self.learning, "torque", "commanded") == "applied" and self.actuator.get("effort") is None:
            raise ValueError(APPLIED_WITHOUT_LIMIT)
        if self.compare and self.grid is not None:
            raise ValueError("a comparison of a grid's cells is not one batch here: run the grid with compare=false, "
                             "or sweep the comparison with --multirun")
        if self.compare and not self.controller.uses_network:
            raise ValueError(f"the comparison sets a neuro-SMC law's SMC half (learning rate 0) beside its learning "
                             f"half, and {type(self.controller).__name__} uses no network: run it with compare=false")

    @property
    def label(self) -> str:
        """The controller's name, as the metrics give it."""
        return self.name or type(self.controller).__name__

    @property
    def layout(self) -> str:
        """``comparison``, ``grid`` or ``single``."""
        return "comparison" if self.compare else "grid" if self.grid is not None else "single"

    def slices(self) -> list[Slice]:
        """The batch's slices, in batch order."""
        if self.compare:
            return [Slice("smc", self.seeds, learns=False), Slice("nsmc", self.seeds)]
        if self.grid is not None:
            return [Slice(f"cell{c}", self.seeds, record=(0,) if c == 0 else (), values=self.grid.label(c))
                    for c in range(len(self.grid))]
        return [Slice(self.label, self.seeds)]

    def batch_seeds(self) -> list[int]:
        """The seed value of each seed of the batch, (B,) as a list (the slices' seeds in order)."""
        return [seed for part in self.slices() for seed in part.seeds]

    def plant(self, seeds: Sequence[int]) -> Plant:
        """The plant of these seed values (each seed draws its own perturbations), with the actuator."""
        return build_plant(self.robot, self.friction, list(seeds), **self.perturbation,
                           actuator=self.actuator_for(len(seeds)), encoder=self.encoder_for(seeds),
                           disturbance=self.disturbance_for(seeds))

    def disturbance_for(self, seeds: Sequence[int]) -> Disturbance | None:
        """The external torques of a plant of these seeds (None without); amplitudes per seed of the
        whole batch cut to the first ``len(seeds)``."""
        if not self.disturbance:
            return None
        whole, batch = len(self.batch_seeds()), len(seeds)
        amounts = {key: _cut(value, batch, whole) for key, value in self.disturbance.items()}
        return Disturbance(list(seeds), self.robot.n_joints, self.settings.dt, self.settings.duration, **amounts)

    def encoder_for(self, seeds: Sequence[int]) -> Encoder | None:
        """The encoder of a plant of these seeds (None: the ideal sensor, or noise alone), its noise
        the perturbation's; amounts per seed of the whole batch cut to the first ``len(seeds)``."""
        if not self.sensor:
            return None
        whole, batch = len(self.batch_seeds()), len(seeds)
        amounts = {key: _cut(value, batch, whole, (1, 2) if key == "delay" else (2,))
                   for key, value in self.sensor.items()}
        noise = {key: _cut(self.perturbation.get(f"sensor_noise_{key}", 0.0), batch, whole, (1,))
                 for key in ("q", "qd")}
        return Encoder(list(seeds), self.robot.n_joints, self.settings.dt, q_std=noise["q"], qd_std=noise["qd"],
                       **amounts)

    def actuator_for(self, batch: int) -> Actuator | None:
        """The actuator of a plant of ``batch`` seeds (None: ideal): amounts per seed of the whole
        batch are cut to the first ``batch`` (the one-seed check's)."""
        if not self.actuator:
            return None
        whole, amounts = len(self.batch_seeds()), {}
        for key, value in self.actuator.items():
            if isinstance(value, str) and key == "effort" and value == "urdf":
                value = self.robot.effort_limits()
            elif isinstance(value, str):
                raise ValueError(f"actuator.{key} must be a number or one per joint, got {value!r}"
                                 + (" (or urdf: the URDF's effort limits)" if key == "effort" else ""))
            amounts[key] = _cut(value, batch, whole, (1, 2) if key == "delay" else (2,))
        return Actuator(self.robot.n_joints, self.settings.dt, **amounts)

    def solved(self) -> RunSpec:
        """This spec with its reference trajectory (solved from the path when not given)."""
        if self.reference is not None:
            return self
        reference = build_reference(self.robot, self.path, self.settings, self.q0, self.singular_tolerance)
        return dataclasses.replace(self, reference=reference)

    def replace(self, **changes) -> RunSpec:
        """A copy with ``changes`` (``spec.replace(seeds=range(8))``); a change of what the
        reference is solved from (robot, path, settings, q0, singular_tolerance) drops a reference
        not given with it, and any change but the reference drops the config the spec was built
        from (it no longer describes the run). A grid's seeds are refused: its components hold a
        number per seed of the batch."""
        if self.grid is not None and "seeds" in changes and "grid" not in changes:
            raise ValueError("a grid's components hold a number per seed of its batch: build the spec again for other "
                             "seeds (from_overrides with sim.num_seeds= or seed=)")
        if "reference" not in changes and REFERENCE_INPUTS & changes.keys():
            changes["reference"] = None
        if "config" not in changes and changes.keys() - {"reference"}:
            changes["config"] = None  # the config no longer describes the run (run_info.json records none)
        return dataclasses.replace(self, **changes)


REFERENCE_INPUTS = {"robot", "path", "settings", "q0", "singular_tolerance"}


def _cut(value, batch: int, whole: int, dims: tuple[int, ...] = (2,)):
    """An amount per seed of the whole batch (a tensor of one of ``dims`` dimensions and ``whole``
    rows: a grid's (B, 1) or (B, n), a delay's or a perturbation's (B,)) cut to its first ``batch``
    rows; any other amount (a number, one per joint) as it is."""
    if isinstance(value, torch.Tensor) and value.dim() in dims and value.shape[0] == whole:
        return value[:batch]
    return value
