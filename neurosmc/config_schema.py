"""Typed schemas of the configuration, one dataclass per component.

Plain dataclasses: :mod:`neurosmc.run.config` registers them with Hydra's ConfigStore, and the YAML
options in ``configs/`` extend them, so a wrong type or an unknown key fails when the config is
composed, with a message naming the key. Nothing here imports Hydra.

A field a component's constructor takes has that constructor's default (:func:`of`): the one
definition of each default is the component's signature (the paper's numbers in
:mod:`neurosmc.paper`), which the option files do not restate; ``--cfg job`` prints them.
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any

from neurosmc.control import (
    ComputedTorqueController,
    DisturbanceObserverSMC,
    IntegralSlidingModeController,
    LewisController,
    ModelSlidingModeController,
    NeuroSlidingModeController,
    PDController,
    PDGravityController,
    SlidingModeController,
    SlotineLiController,
    SuperTwistingController,
    TimeDelayController,
)
from neurosmc.control.arm_model import ModelError
from neurosmc.experiment import build_plant, build_reference
from neurosmc.learning import LewisLearning, LyapunovLearning, MomentumFeedbackLearning
from neurosmc.loggers import TensorBoardLogger
from neurosmc.metrics import TrackingMetrics
from neurosmc.networks import GaussianRBFNetwork, MLPNetwork, RBFLikeNetwork, sequential
from neurosmc.robot import JointFriction
from neurosmc.simulation import SimulationSettings
from neurosmc.simulation.actuators import Actuator
from neurosmc.simulation.disturbances import Disturbance
from neurosmc.simulation.encoder import Encoder
from neurosmc.simulation.settings import DEFAULT_SUBSTEPS
from neurosmc.trajectories import FigureEight, JointSinusoid, SlantedCircle

MISSING = "???"  # OmegaConf's marker of a required value


def of(component, name: str):
    """A dataclass field whose default is ``component``'s own default for its parameter ``name``
    (a list for a tuple or list default)."""
    default = inspect.signature(component).parameters[name].default
    if default is inspect.Parameter.empty:
        raise TypeError(f"{component.__qualname__} has no default for {name}")
    if isinstance(default, tuple | list):
        return dataclasses.field(default_factory=lambda: list(default))
    return dataclasses.field(default=default)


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
    k1: float = of(JointFriction, "k1")
    k2: float = of(JointFriction, "k2")
    argument: str = of(JointFriction, "argument")


@dataclasses.dataclass
class RobotConfig:
    model: RobotModelConfig = dataclasses.field(default_factory=RobotModelConfig)
    friction: FrictionConfig | None = dataclasses.field(default_factory=FrictionConfig)
    q0: list[float] = MISSING  # the arm's start configuration (the trajectories start from it)


@dataclasses.dataclass
class SlantedCircleConfig:
    _target_: str = "neurosmc.trajectories.SlantedCircle"
    center: list[float] = of(SlantedCircle, "center")
    radius: float = of(SlantedCircle, "radius")
    tilt: float = of(SlantedCircle, "tilt")
    angular_rate: float = of(SlantedCircle, "angular_rate")


@dataclasses.dataclass
class FigureEightConfig:
    _target_: str = "neurosmc.trajectories.FigureEight"
    center: list[float] = of(FigureEight, "center")
    amplitude: float = of(FigureEight, "amplitude")
    tilt: float = of(FigureEight, "tilt")
    angular_rate: float = of(FigureEight, "angular_rate")


@dataclasses.dataclass
class JointSinusoidConfig:
    _target_: str = "neurosmc.trajectories.JointSinusoid"
    amplitude: Any = of(JointSinusoid, "amplitude")  # rad, a float or one per joint
    angular_rate: Any = of(JointSinusoid, "angular_rate")  # rad/s, a float or one per joint


@dataclasses.dataclass
class TrajectoryConfig:
    path: Any = MISSING  # the path's own schema is checked by its option file
    q0: list[float] = II("robot.q0")  # the start configuration; it also picks the IK branch
    # m/rad: a Cartesian path nearer a singular configuration is refused
    singular_tolerance: float = of(build_reference, "singular_tolerance")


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
    lam: float = of(SlidingModeController, "lam")
    Kc: Any = of(SlidingModeController, "Kc")  # a float, or one float per joint
    Ks: Any = of(SlidingModeController, "Ks")
    switching: str = of(SlidingModeController, "switching")  # sign | saturation | tanh
    boundary_layer: Any = of(SlidingModeController, "boundary_layer")  # phi of saturation and tanh


@dataclasses.dataclass
class NeuroSlidingModeConfig(SlidingModeConfig):
    _target_: str = "neurosmc.control.NeuroSlidingModeController"
    network_inputs: str = of(NeuroSlidingModeController, "network_inputs")


@dataclasses.dataclass
class TorqueCompensationConfig(NeuroSlidingModeConfig):
    _target_: str = "neurosmc.control.TorqueCompensationController"


@dataclasses.dataclass
class PDConfig:
    _target_: str = "neurosmc.control.PDController"
    Kp: Any = of(PDController, "Kp")  # a float, or one float per joint
    Kd: Any = of(PDController, "Kd")


@dataclasses.dataclass
class ModelErrorConfig:
    # every link's mass and inertia in the controller's model times this
    mass_scale: float = of(ModelError, "mass_scale")
    payload: float = of(ModelError, "payload")  # kg at the end effector the model believes in
    friction: bool = of(ModelError, "friction")  # the model includes the plant's friction (eq. 1 has none)


@dataclasses.dataclass
class ComputedTorqueConfig:
    _target_: str = "neurosmc.control.ComputedTorqueController"
    Kp: Any = of(ComputedTorqueController, "Kp")
    Kd: Any = of(ComputedTorqueController, "Kd")
    model_error: ModelErrorConfig = dataclasses.field(default_factory=ModelErrorConfig)


@dataclasses.dataclass
class PDGravityConfig:
    _target_: str = "neurosmc.control.PDGravityController"
    Kp: Any = of(PDGravityController, "Kp")
    Kd: Any = of(PDGravityController, "Kd")
    model_error: ModelErrorConfig = dataclasses.field(default_factory=ModelErrorConfig)


@dataclasses.dataclass
class IntegralSMCConfig(SlidingModeConfig):
    _target_: str = "neurosmc.control.IntegralSlidingModeController"
    ki: Any = of(IntegralSlidingModeController, "ki")  # null: lam^2 / 4
    dt: float = of(IntegralSlidingModeController, "dt")  # the option file sets ${sim.dt}


@dataclasses.dataclass
class SuperTwistingConfig:
    _target_: str = "neurosmc.control.SuperTwistingController"
    lam: float = of(SuperTwistingController, "lam")
    Kc: Any = of(SuperTwistingController, "Kc")
    k1: Any = of(SuperTwistingController, "k1")  # the pair: a float, or one float per joint
    k2: Any = of(SuperTwistingController, "k2")
    perturbation_gain: Any = of(SuperTwistingController, "perturbation_gain")  # delta1 of the gain conditions
    perturbation_rate: Any = of(SuperTwistingController, "perturbation_rate")  # delta2, N m / s
    dt: float = of(SuperTwistingController, "dt")  # the option file sets ${sim.dt}


@dataclasses.dataclass
class LewisConfig:
    _target_: str = "neurosmc.control.LewisController"
    lam: float = of(LewisController, "lam")
    Kv: Any = of(LewisController, "Kv")  # a float, or one float per joint
    Kz: Any = of(LewisController, "Kz")  # the robustifying term's gain
    Z_B: float = of(LewisController, "Z_B")  # the bound on the ideal weights' norm
    network_inputs: str = of(LewisController, "network_inputs")  # lewis | trajectory | error


@dataclasses.dataclass
class TimeDelayConfig:
    _target_: str = "neurosmc.control.TimeDelayController"
    Kp: Any = of(TimeDelayController, "Kp")
    Kd: Any = of(TimeDelayController, "Kd")
    inertia: Any = of(TimeDelayController, "inertia")  # M-bar's diagonal, kg m^2
    dt: float = of(TimeDelayController, "dt")  # the option file sets ${sim.dt}


@dataclasses.dataclass
class SlotineLiConfig:
    _target_: str = "neurosmc.control.SlotineLiController"
    lam: float = of(SlotineLiController, "lam")
    Kd: Any = of(SlotineLiController, "Kd")
    gamma: Any = of(SlotineLiController, "gamma")  # Gamma's diagonal: a number, or one per inertial parameter
    dt: float = of(SlotineLiController, "dt")  # the option file sets ${sim.dt}
    model_error: ModelErrorConfig = dataclasses.field(default_factory=ModelErrorConfig)


@dataclasses.dataclass
class ModelSMCConfig:
    _target_: str = "neurosmc.control.ModelSlidingModeController"
    lam: float = of(ModelSlidingModeController, "lam")
    Ks: Any = of(ModelSlidingModeController, "Ks")
    switching: str = of(ModelSlidingModeController, "switching")
    boundary_layer: Any = of(ModelSlidingModeController, "boundary_layer")
    model_error: ModelErrorConfig = dataclasses.field(default_factory=ModelErrorConfig)


@dataclasses.dataclass
class DisturbanceObserverSMCConfig(ModelSMCConfig):
    _target_: str = "neurosmc.control.DisturbanceObserverSMC"
    observer_gain: float = of(DisturbanceObserverSMC, "observer_gain")  # c of p = c dq
    dt: float = of(DisturbanceObserverSMC, "dt")  # the option file sets ${sim.dt}


@dataclasses.dataclass
class RBFLikeNetworkConfig:
    _target_: str = "neurosmc.networks.RBFLikeNetwork"
    _partial_: bool = True
    hidden_units: int = of(RBFLikeNetwork, "hidden_units")
    hidden_map: str = of(RBFLikeNetwork, "hidden_map")


@dataclasses.dataclass
class GaussianRBFNetworkConfig:
    _target_: str = "neurosmc.networks.GaussianRBFNetwork"
    _partial_: bool = True
    hidden_units: int = of(GaussianRBFNetwork, "hidden_units")
    width: float = of(GaussianRBFNetwork, "width")
    learn_centres: bool = of(GaussianRBFNetwork, "learn_centres")


@dataclasses.dataclass
class MLPNetworkConfig:
    _target_: str = "neurosmc.networks.MLPNetwork"
    _partial_: bool = True
    hidden: list[int] = of(MLPNetwork, "hidden")
    activation: str = of(MLPNetwork, "activation")
    init_scale: float = of(MLPNetwork, "init_scale")


@dataclasses.dataclass
class SequentialNetworkConfig:
    _target_: str = "neurosmc.networks.sequential"
    _partial_: bool = True
    layers: list[Any] = dataclasses.field(default_factory=list)
    zero_last: bool = of(sequential, "zero_last")


@dataclasses.dataclass
class NoNetworkConfig:
    _target_: str | None = None  # no network: the controller runs without q_n


@dataclasses.dataclass
class MomentumLearningConfig:
    _target_: str = "neurosmc.learning.MomentumFeedbackLearning"
    learning_rate: float = of(MomentumFeedbackLearning, "learning_rate")
    momentum: float = of(MomentumFeedbackLearning, "momentum")
    torque: str = of(MomentumFeedbackLearning, "torque")  # commanded | applied: v less the actuator's cut
    rate_per: str = of(MomentumFeedbackLearning, "rate_per")  # sample (the paper's eta) | second (eta' dt a sample)
    dt: float = of(MomentumFeedbackLearning, "dt")  # the option file sets ${sim.dt}


@dataclasses.dataclass
class LewisLearningConfig:
    _target_: str = "neurosmc.learning.LewisLearning"
    output_rate: float = of(LewisLearning, "output_rate")  # F
    hidden_rate: float = of(LewisLearning, "hidden_rate")  # G
    kappa: float = of(LewisLearning, "kappa")  # the e-modification
    dt: float = of(LewisLearning, "dt")  # the option file sets ${sim.dt}


@dataclasses.dataclass
class LyapunovLearningConfig:
    _target_: str = "neurosmc.learning.LyapunovLearning"
    gamma: float = of(LyapunovLearning, "gamma")
    dt: float = of(LyapunovLearning, "dt")  # the option file sets ${sim.dt}


@dataclasses.dataclass
class FixedLearningConfig:
    _target_: str | None = None  # no learning: the network keeps its initial weights


@dataclasses.dataclass
class SimConfig:
    dt: float = of(SimulationSettings, "dt")
    duration: float = of(SimulationSettings, "duration")
    substeps: int | None = DEFAULT_SUBSTEPS
    plant_dt: float | None = None
    integrator: str = of(SimulationSettings, "integrator")
    divergence_velocity: float = of(SimulationSettings, "divergence_velocity")
    num_seeds: int = 32
    dtype: str = "float64"
    device: str = "cpu"
    num_threads: Any = "auto"  # auto or a positive integer
    plant_kernel: bool = of(SimulationSettings, "plant_kernel")
    backend: str = of(SimulationSettings, "backend")  # auto | fused | compiled | eager
    unroll_limit: int = of(SimulationSettings, "unroll_limit")


@dataclasses.dataclass
class LoggerConfig:
    _target_: str | None = "neurosmc.loggers.TensorBoardLogger"  # null: no logger
    _partial_: bool = True
    every: int = of(TensorBoardLogger, "every")  # log every k-th control sample
    seeds_shown: list[int] = of(TensorBoardLogger, "seeds_shown")
    csv: bool = of(TensorBoardLogger, "csv")  # the same scalars in scalars.csv too


@dataclasses.dataclass
class PerturbationConfig:
    friction_scale_std: float = of(build_plant, "friction_scale_std")
    payload_mass_max: float = of(build_plant, "payload_mass_max")
    mass_scale_std: float = of(build_plant, "mass_scale_std")
    # each joint's k1 and k2 scaled by their own 1 + std * N(0, 1)
    friction_coefficient_std: float = of(build_plant, "friction_coefficient_std")
    # kg, U(0, max) added at the end effector at payload_step_time
    payload_step_mass_max: float = of(build_plant, "payload_step_mass_max")
    payload_step_time: float = of(build_plant, "payload_step_time")  # s
    # rad: std of the Gaussian noise on each measured joint angle
    sensor_noise_q: float = of(build_plant, "sensor_noise_q")
    sensor_noise_qd: float = of(build_plant, "sensor_noise_qd")  # rad/s: on each measured joint velocity
    # each link's own mass and inertia scale 1 + std * N(0, 1), on top of mass_scale_std's
    link_mass_scale_std: float = of(build_plant, "link_mass_scale_std")
    start_offset_std: float = of(build_plant, "start_offset_std")  # rad: each joint's start q0 + std * N(0, 1)
    start_velocity_std: float = of(build_plant, "start_velocity_std")  # rad/s: each joint's starting velocity


@dataclasses.dataclass
class ActuatorConfig:
    # N·m per joint (a number, or a list of one per joint); urdf: the URDF's effort limits; null: none
    effort: Any = of(Actuator, "effort")
    rate_limit: Any = of(Actuator, "rate_limit")  # N·m/s per joint (a number or a list); null: none
    time_constant: Any = of(Actuator, "time_constant")  # s per joint: the motor lag (a number or a list); 0: none
    delay: int = of(Actuator, "delay")  # whole control samples from computing a torque to applying it


@dataclasses.dataclass
class SensorConfig:
    bias_std: Any = of(Encoder, "bias_std")  # rad per joint: the std of each seed's constant bias; 0: none
    counts_per_revolution: Any = of(Encoder, "counts_per_revolution")  # per joint; null: no quantisation
    velocity: str = of(Encoder, "velocity")  # exact | differenced (from the measured angles)
    velocity_cutoff: Any = of(Encoder, "velocity_cutoff")  # Hz per joint: the differenced velocity's low-pass
    delay: int = of(Encoder, "delay")  # whole control samples from measuring to the controller seeing it


@dataclasses.dataclass
class DisturbanceConfig:
    step_amplitude: Any = of(Disturbance, "step_amplitude")  # N·m per joint (a number or a list); 0: none
    step_time: float = of(Disturbance, "step_time")  # s
    impulse: Any = of(Disturbance, "impulse")  # N·m·s per joint, over one control sample; 0: none
    impulse_time: float = of(Disturbance, "impulse_time")  # s
    sine_amplitude: Any = of(Disturbance, "sine_amplitude")  # N·m per joint; 0: none
    sine_frequency: float = of(Disturbance, "sine_frequency")  # Hz
    sine_random_phase: bool = of(Disturbance, "sine_random_phase")  # a phase per seed, U(0, 2π), else 0
    noise_std: Any = of(Disturbance, "noise_std")  # N·m per joint: band-limited noise's std; 0: none
    noise_bandwidth: float = of(Disturbance, "noise_bandwidth")  # Hz: its first-order low-pass


@dataclasses.dataclass
class MetricsConfig:
    settle_time: float = of(TrackingMetrics, "settle_time")  # s after which a seed's track is judged
    # rad: the largest joint error an on-track seed has after that
    on_track_threshold: float = of(TrackingMetrics, "on_track_threshold")
    # the stability monitors (V, the sliding condition, the margin of eqs. 16/19/39)
    stability: bool = of(TrackingMetrics, "stability")
    # rad/s: the band around s = 0 inside which the sliding condition is not judged
    sliding_band: float = of(TrackingMetrics, "sliding_band")


@dataclasses.dataclass
class ComparisonConfig:
    """One of a sweep's paired comparisons (experiments/compare.py's, at the sweep's end):
    compare_<name>.md / .csv of ``b`` against ``a``, each a job label or key=value,... of its overrides."""

    name: str = MISSING
    a: str = MISSING
    b: str = MISSING
    names: list[str] | None = None  # what the table calls a and b (default: the selectors)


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
    actuator: ActuatorConfig = dataclasses.field(default_factory=ActuatorConfig)
    sensor: SensorConfig = dataclasses.field(default_factory=SensorConfig)
    disturbance: DisturbanceConfig = dataclasses.field(default_factory=DisturbanceConfig)
    figures: bool = True
    dry_run: bool = False  # debug=dry: print the resolved config and exit, nothing run or written
    animation: bool = False  # arm.gif: the recorded seeds' arm following the path (reproduce.py: on)
    resume: bool = False  # a multirun re-run continues its newest sweep: complete jobs are skipped
    record_every: Any = "auto"  # samples between the figures' recorded points, or auto (at most 5000 points)
    metrics: MetricsConfig = dataclasses.field(default_factory=MetricsConfig)
    compare: bool = False  # the paper's comparison (reproduce.py): the law's SMC half (learning rate 0) and its
    # learning half on the same seeds, one batch
    grid: Any = None  # {controller.Ks: [...], ...}: cells in one batch (None, not {}: a struct dict takes no new key)
    grid_shards: int | None = None  # the grid cut into this many contiguous blocks of cells, one job each
    grid_shard: int | None = None  # the block this job runs, 0 .. grid_shards - 1
    objective: str = "rms_cartesian_error"  # what run.py returns to a sweeper (inf where a seed was lost)
    findings: str | None = None  # a directory a sweep's tables and figures are also copied into (docs/findings/..)
    comparisons: list[ComparisonConfig] = dataclasses.field(default_factory=list)  # a sweep's paired comparisons
    gain_scaling: str = "none"  # effective_inertia | inertia: torque gains shaped per joint


@dataclasses.dataclass
class HeldOutConfig:
    seed: int = 1000  # the evaluation seeds seed .. seed + num_seeds - 1, disjoint from the tuning seeds
    num_seeds: int = 32


@dataclasses.dataclass
class TuneConfig:
    """experiments/tune.py's top level (configs/tune.yaml)."""

    studies: list[str] = dataclasses.field(default_factory=lambda: ["rbf_like", "gaussian_rbf", "mlp"])
    trials: int = 20  # Optuna trials per architecture
    workers: int = 1  # searches run at once on one shared study (SQLite storage), the trials split between them
    tuning_seeds: int = 8  # the search's seeds 0 .. tuning_seeds - 1
    held_out: HeldOutConfig = dataclasses.field(default_factory=HeldOutConfig)
    overrides: list[str] = dataclasses.field(default_factory=list)  # given to every run
    findings: str | None = None  # a directory the study's tables and figure are also copied into
    tuned_variants: str | None = None  # a directory of configs/variant/: each best setting written there too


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
    ("controller", "pd_gravity_schema", PDGravityConfig),
    ("controller", "integral_smc_schema", IntegralSMCConfig),
    ("controller", "tde_schema", TimeDelayConfig),
    ("controller", "super_twisting_schema", SuperTwistingConfig),
    ("controller", "lewis_schema", LewisConfig),
    ("controller", "dob_smc_schema", DisturbanceObserverSMCConfig),
    ("controller", "slotine_li_schema", SlotineLiConfig),
    ("network", "rbf_like_schema", RBFLikeNetworkConfig),
    ("network", "gaussian_rbf_schema", GaussianRBFNetworkConfig),
    ("network", "mlp_schema", MLPNetworkConfig),
    ("network", "sequential_schema", SequentialNetworkConfig),
    ("network", "none_schema", NoNetworkConfig),
    ("learning", "momentum_schema", MomentumLearningConfig),
    ("learning", "lyapunov_schema", LyapunovLearningConfig),
    ("learning", "lewis_schema", LewisLearningConfig),
    ("learning", "fixed_schema", FixedLearningConfig),
    ("sim", "sim_schema", SimConfig),
    ("logger", "logger_schema", LoggerConfig),
    ("perturbation", "perturbation_schema", PerturbationConfig),
    ("actuator", "actuator_schema", ActuatorConfig),
    ("sensor", "sensor_schema", SensorConfig),
    ("disturbance", "disturbance_schema", DisturbanceConfig),
    (None, "run_schema", RunConfig),
    (None, "tune_schema", TuneConfig),
)
