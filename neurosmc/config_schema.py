"""Typed schemas of the configuration, one dataclass per component.

Plain dataclasses: the entry scripts register them with Hydra's ConfigStore, and the YAML options
in ``configs/`` extend them, so a wrong type or an unknown key fails when the config is composed,
with a message naming the key. Nothing here imports Hydra.
"""

from __future__ import annotations

import dataclasses
from typing import Any

MISSING = "???"  # OmegaConf's marker of a required value


def II(key: str) -> str:  # noqa: N802 (OmegaConf's name for it)
    """An interpolation of another key, as OmegaConf writes it."""
    return "${" + key + "}"


@dataclasses.dataclass
class RobotModelConfig:
    _target_: str = "neurosmc.robot.RigidBodyRobot.from_urdf"
    path: str = MISSING  # a shipped asset name, the path of any URDF, or example-robot-data:<robots/...>
    end_effector: str | None = None  # default: the deepest link
    locked_joints: list[str] = dataclasses.field(default_factory=list)  # off-chain joints held at zero (fingers)


@dataclasses.dataclass
class FrictionConfig:
    _target_: str = "neurosmc.robot.JointFriction"
    k1: float = 1.0
    k2: float = 1.0
    argument: str = "velocity"


@dataclasses.dataclass
class RobotConfig:
    model: RobotModelConfig = dataclasses.field(default_factory=RobotModelConfig)
    friction: FrictionConfig | None = dataclasses.field(default_factory=FrictionConfig)
    q0: list[float] = MISSING  # the arm's start configuration (the trajectories start from it)


@dataclasses.dataclass
class SlantedCircleConfig:
    _target_: str = "neurosmc.trajectories.SlantedCircle"
    center: list[float] = dataclasses.field(default_factory=lambda: [0.408, 0.408, 0.66])
    radius: float = 0.2
    tilt: float = -0.7853981633974483
    angular_rate: float = 1.0


@dataclasses.dataclass
class FigureEightConfig:
    _target_: str = "neurosmc.trajectories.FigureEight"
    center: list[float] = dataclasses.field(default_factory=lambda: [0.5494213562373095, 0.408, 0.8014213562373095])
    amplitude: float = 0.1
    tilt: float = -0.7853981633974483
    angular_rate: float = 1.0


@dataclasses.dataclass
class JointSinusoidConfig:
    _target_: str = "neurosmc.trajectories.JointSinusoid"
    amplitude: Any = 0.2  # rad, a float or one per joint
    angular_rate: Any = 1.0  # rad/s, a float or one per joint


@dataclasses.dataclass
class TrajectoryConfig:
    path: Any = MISSING  # the path's own schema is checked by its option file
    q0: list[float] = II("robot.q0")  # the start configuration; it also picks the IK branch
    singular_tolerance: float = 1e-3  # m/rad: a Cartesian path nearer a singular configuration is refused


@dataclasses.dataclass
class SlantedCircleTrajectoryConfig(TrajectoryConfig):
    path: SlantedCircleConfig = dataclasses.field(default_factory=SlantedCircleConfig)


@dataclasses.dataclass
class FigureEightTrajectoryConfig(TrajectoryConfig):
    path: FigureEightConfig = dataclasses.field(default_factory=FigureEightConfig)


@dataclasses.dataclass
class JointSinusoidTrajectoryConfig(TrajectoryConfig):
    path: JointSinusoidConfig = dataclasses.field(default_factory=JointSinusoidConfig)


@dataclasses.dataclass
class SlidingModeConfig:
    _target_: str = "neurosmc.control.SlidingModeController"
    lam: float = 10.0
    Kc: Any = 1.0  # a float, or one float per joint
    Ks: Any = 100.0
    switching: str = "sign"  # sign | saturation | tanh
    boundary_layer: Any = 0.05  # phi of saturation and tanh


@dataclasses.dataclass
class NeuroSlidingModeConfig(SlidingModeConfig):
    _target_: str = "neurosmc.control.NeuroSlidingModeController"
    network_inputs: str = "trajectory"


@dataclasses.dataclass
class TorqueCompensationConfig(NeuroSlidingModeConfig):
    _target_: str = "neurosmc.control.TorqueCompensationController"


@dataclasses.dataclass
class PDConfig:
    _target_: str = "neurosmc.control.PDController"
    Kp: Any = 400.0  # a float, or one float per joint
    Kd: Any = 40.0


@dataclasses.dataclass
class ModelErrorConfig:
    mass_scale: float = 1.0  # every link's mass and inertia in the controller's model times this
    payload: float = 0.0  # kg at the end effector the model believes in
    friction: bool = False  # the model includes the plant's friction (eq. 1 has none)


@dataclasses.dataclass
class ComputedTorqueConfig:
    _target_: str = "neurosmc.control.ComputedTorqueController"
    Kp: Any = 400.0
    Kd: Any = 40.0
    model_error: ModelErrorConfig = dataclasses.field(default_factory=ModelErrorConfig)


@dataclasses.dataclass
class ModelSMCConfig:
    _target_: str = "neurosmc.control.ModelSlidingModeController"
    lam: float = 10.0
    Ks: Any = 100.0
    switching: str = "sign"
    boundary_layer: Any = 0.05
    model_error: ModelErrorConfig = dataclasses.field(default_factory=ModelErrorConfig)


@dataclasses.dataclass
class RBFLikeNetworkConfig:
    _target_: str = "neurosmc.networks.RBFLikeNetwork"
    _partial_: bool = True
    hidden_units: int = 6
    hidden_map: str = "random"


@dataclasses.dataclass
class GaussianRBFNetworkConfig:
    _target_: str = "neurosmc.networks.GaussianRBFNetwork"
    _partial_: bool = True
    hidden_units: int = 32
    width: float = 1.0
    learn_centres: bool = False


@dataclasses.dataclass
class MLPNetworkConfig:
    _target_: str = "neurosmc.networks.MLPNetwork"
    _partial_: bool = True
    hidden: list[int] = dataclasses.field(default_factory=lambda: [16])
    activation: str = "tanh"
    init_scale: float = 1.0


@dataclasses.dataclass
class SequentialNetworkConfig:
    _target_: str = "neurosmc.networks.sequential"
    _partial_: bool = True
    layers: list[Any] = dataclasses.field(default_factory=list)
    zero_last: bool = True


@dataclasses.dataclass
class NoNetworkConfig:
    _target_: str | None = None  # no network: the controller runs without q_n


@dataclasses.dataclass
class MomentumLearningConfig:
    _target_: str = "neurosmc.learning.MomentumFeedbackLearning"
    learning_rate: float = 0.002
    momentum: float = 0.9


@dataclasses.dataclass
class LyapunovLearningConfig:
    _target_: str = "neurosmc.learning.LyapunovLearning"
    gamma: float = 1.0
    dt: float = 1e-3  # the option file sets ${sim.dt}


@dataclasses.dataclass
class FixedLearningConfig:
    _target_: str | None = None  # no learning: the network keeps its initial weights


@dataclasses.dataclass
class SimConfig:
    dt: float = 1e-3
    duration: float = 10.0
    substeps: int | None = 2
    plant_dt: float | None = None
    integrator: str = "rk4"
    divergence_velocity: float = 1e3
    num_seeds: int = 32
    dtype: str = "float64"
    device: str = "cpu"
    num_threads: Any = "auto"  # auto or a positive integer
    trace_plant: bool = True
    fast: Any = "auto"  # auto, true or false
    fuse: bool = True
    unroll_limit: int = 64


@dataclasses.dataclass
class LoggerConfig:
    _target_: str | None = "neurosmc.loggers.TensorBoardLogger"  # null: no logger
    _partial_: bool = True
    every: int = 10  # log every k-th control sample
    seeds_shown: list[int] = dataclasses.field(default_factory=lambda: [0, 1, 2])
    csv: bool = False  # the same scalars in scalars.csv too


@dataclasses.dataclass
class PerturbationConfig:
    friction_scale_std: float = 0.0
    payload_mass_max: float = 0.0
    mass_scale_std: float = 0.0
    friction_coefficient_std: float = 0.0  # each joint's k1 and k2 scaled by their own 1 + std * N(0, 1)
    payload_step_mass_max: float = 0.0  # kg, U(0, max) added at the end effector at payload_step_time
    payload_step_time: float = 5.0  # s
    sensor_noise_q: float = 0.0  # rad: std of the Gaussian noise on each measured joint angle
    sensor_noise_qd: float = 0.0  # rad/s: on each measured joint velocity


@dataclasses.dataclass
class MetricsConfig:
    settle_time: float = 1.0  # s after which a seed's track is judged
    on_track_threshold: float = 0.05  # rad: the largest joint error an on-track seed has after that
    stability: bool = True  # the stability monitors (V, the sliding condition, the margin of eqs. 16/19/39)
    sliding_band: float = 0.01  # rad/s: the band around s = 0 inside which the sliding condition is not judged


@dataclasses.dataclass
class RunConfig:
    """The top level; the groups are filled in by the defaults list."""

    robot: RobotConfig = MISSING  # type: ignore[assignment]
    trajectory: TrajectoryConfig = MISSING  # type: ignore[assignment]
    controller: Any = MISSING  # each option's own schema checks it
    network: Any = MISSING  # each option's own schema checks it (a user's network has its own keys)
    learning: Any = MISSING  # each option's own schema checks it
    sim: SimConfig = MISSING  # type: ignore[assignment]
    logger: LoggerConfig = MISSING  # type: ignore[assignment]
    seed: int = 0
    perturbation: PerturbationConfig = dataclasses.field(default_factory=PerturbationConfig)
    figures: bool = True
    dry_run: bool = False  # debug=dry: print the resolved config and exit, nothing run or written
    animation: bool = False  # arm.gif: the recorded seeds' arm following the path (reproduce.py: on)
    resume: bool = False  # a multirun re-run continues its newest sweep: complete jobs are skipped
    record_every: Any = "auto"  # samples between the figures' recorded points, or auto (at most 5000 points)
    metrics: MetricsConfig = dataclasses.field(default_factory=MetricsConfig)
    compare: bool = False  # the paper's comparison (reproduce.py): the law's SMC half (learning rate 0) and its
    # learning half on the same seeds, one batch
    grid: Any = None  # {controller.Ks: [...], ...}: cells in one batch (None, not {}: a struct dict takes no new key)
    objective: str = "rms_cartesian_error"  # what run.py returns to a sweeper (inf where a seed was lost)
    findings: str | None = None  # a directory a sweep's tables and figures are also copied into (docs/findings/..)


@dataclasses.dataclass
class HeldOutConfig:
    seed: int = 1000  # the evaluation seeds seed .. seed + num_seeds - 1, disjoint from the tuning seeds
    num_seeds: int = 32


@dataclasses.dataclass
class TuneConfig:
    """experiments/tune.py's top level (configs/tune.yaml)."""

    architectures: list[str] = dataclasses.field(default_factory=lambda: ["rbf_like", "gaussian_rbf", "mlp"])
    trials: int = 20  # Optuna trials per architecture
    tuning_seeds: int = 8  # the search's seeds 0 .. tuning_seeds - 1
    held_out: HeldOutConfig = dataclasses.field(default_factory=HeldOutConfig)
    overrides: list[str] = dataclasses.field(default_factory=list)  # given to every run
    findings: str | None = None  # a directory the study's tables and figure are also copied into


# (group, schema name, dataclass): the option files of each group extend these
SCHEMAS = (
    ("robot", "robot_schema", RobotConfig),
    ("trajectory", "slanted_circle_schema", SlantedCircleTrajectoryConfig),
    ("trajectory", "figure_eight_schema", FigureEightTrajectoryConfig),
    ("trajectory", "joint_sinusoid_schema", JointSinusoidTrajectoryConfig),
    ("controller", "smc_schema", SlidingModeConfig),
    ("controller", "nsmc_schema", NeuroSlidingModeConfig),
    ("controller", "torque_nn_schema", TorqueCompensationConfig),
    ("controller", "pd_schema", PDConfig),
    ("controller", "computed_torque_schema", ComputedTorqueConfig),
    ("controller", "model_smc_schema", ModelSMCConfig),
    ("network", "rbf_like_schema", RBFLikeNetworkConfig),
    ("network", "gaussian_rbf_schema", GaussianRBFNetworkConfig),
    ("network", "mlp_schema", MLPNetworkConfig),
    ("network", "sequential_schema", SequentialNetworkConfig),
    ("network", "none_schema", NoNetworkConfig),
    ("learning", "momentum_schema", MomentumLearningConfig),
    ("learning", "lyapunov_schema", LyapunovLearningConfig),
    ("learning", "fixed_schema", FixedLearningConfig),
    ("sim", "sim_schema", SimConfig),
    ("logger", "logger_schema", LoggerConfig),
    ("perturbation", "perturbation_schema", PerturbationConfig),
    (None, "run_schema", RunConfig),
    (None, "tune_schema", TuneConfig),
)
