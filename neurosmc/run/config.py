"""A composed config -> a :class:`~neurosmc.run.RunSpec`: every component instantiated from its
``_target_`` (Hydra's ``instantiate``), every value checked, nothing of Hydra's run-time state read
and no global torch setting changed. :func:`from_overrides` composes the project's configs with
Hydra's compose API from Python (a notebook, a test): the same config a command line with those
overrides gives.

The library's one door to Hydra (its ``instantiate`` and compose API): nothing below
:mod:`neurosmc.run` imports it (``tests/test_layers.py``).
"""

from __future__ import annotations

import dataclasses
import inspect
import itertools
import math
import re
from collections.abc import Sequence
from pathlib import Path

import torch
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from hydra.utils import get_object, instantiate
from omegaconf import DictConfig, OmegaConf

from neurosmc.config_schema import SCHEMAS, ActuatorConfig, DisturbanceConfig, SensorConfig
from neurosmc.control import gain_scaling
from neurosmc.experiment import check_components, seed_list
from neurosmc.grid import Grid
from neurosmc.metrics import TrackingMetrics
from neurosmc.run import runner
from neurosmc.run.config_keys import check_keys
from neurosmc.run.spec import RunSpec
from neurosmc.simulation import SimulationSettings

DTYPES = {"float64": torch.float64, "float32": torch.float32}
CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"  # the project's configs, in a checkout


class ConfigError(ValueError):
    """A bad value in the configuration: reported as one line (exit status 2 from a script)."""


def _refusals() -> tuple[type[BaseException], ...]:
    from hydra.errors import InstantiationException

    from neurosmc.codegen.cpu_kernel import KernelBuildError

    return ConfigError, ValueError, FileNotFoundError, InstantiationException, KernelBuildError


REFUSALS = _refusals()  # what from_config and run raise for bad input: each a one-line message


def register_schemas() -> None:
    """Typed schemas the config files extend: unknown keys and wrong types fail at composition."""
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    for group, name, node in SCHEMAS:
        store.store(group=group, name=name, node=node)


register_schemas()


def paper_value(name: str):
    """The ``paper`` resolver: ``${paper:Q0}`` in a config is :data:`neurosmc.paper.Q0` (a tuple
    as a list), so the configs read the paper's numbers from their one definition."""
    from neurosmc import paper

    if not name.isupper() or not hasattr(paper, name):
        known = ", ".join(k for k in vars(paper) if k.isupper())
        raise ConfigError(f"${{paper:{name}}}: neurosmc.paper has no {name} (it has {known})")
    value = getattr(paper, name)
    return list(value) if isinstance(value, tuple) else value


if not OmegaConf.has_resolver("paper"):
    OmegaConf.register_new_resolver("paper", paper_value)


def compose(config_name: str = "run", overrides: Sequence[str] = (), config_dir: str | Path | None = None,
            hydra: bool = False) -> DictConfig:
    """The config ``python experiments/<config_name>.py <overrides>`` runs, composed here (Hydra's
    compose API, in a context of its own: nothing global is left initialised). A key nothing reads
    or a ``_target_`` that does not import is a :class:`ConfigError`. ``hydra``: keep Hydra's own
    node (a sweep's settings)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    directory = Path(config_dir) if config_dir is not None else CONFIG_DIR
    if not directory.is_dir():
        raise ConfigError(f"no config directory at {directory} (give config_dir=: the project's configs/)")
    if GlobalHydra.instance().is_initialized():  # (inside a Hydra app: its own composition is left alone)
        raise ConfigError("compose() runs outside a Hydra app; inside one, build the spec from its cfg (from_config)")
    from omegaconf.errors import OmegaConfBaseException

    try:
        with initialize_config_dir(config_dir=str(directory.resolve()), version_base="1.3"):
            cfg = hydra_compose(config_name=config_name, overrides=list(overrides), return_hydra_config=True)
    except (HydraException, OmegaConfBaseException) as exc:  # an unknown option, key or type: one line
        cause = exc.__cause__
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise ConfigError(text + (f" ({' '.join(str(cause).split())})" if cause is not None and str(cause).strip()
                                  else "")) from None
    check_finite(cfg)
    check_keys(cfg, ConfigError)
    return cfg if hydra else without_hydra(cfg)


def from_overrides(overrides: Sequence[str] = (), config_name: str = "run",
                   config_dir: str | Path | None = None) -> RunSpec:
    """The spec of ``python experiments/<config_name>.py <overrides>``:
    ``from_overrides(["controller=smc", "sim.num_seeds=8"])``; ``config_name="reproduce"`` for the
    paper's comparison."""
    return from_config(compose(config_name, overrides, config_dir))


def from_config(cfg: DictConfig) -> RunSpec:
    """The spec of a composed config (``reproduce.yaml``'s ``compare: true``: the comparison), its
    reference solved and its components checked by one control sample, so a bad value is one
    :class:`ConfigError` or ``ValueError`` line before anything is written or compiled."""
    check_finite(cfg)
    dtype, device = dtype_and_device(cfg)
    settings = settings_from(cfg)
    robot = instantiate(cfg.robot.model, dtype=dtype, device=device)
    friction = instantiate(cfg.robot.friction) if cfg.robot.get("friction") is not None else None
    q0 = torch.tensor(list(cfg.trajectory.q0), dtype=dtype, device=device)
    if q0.shape != (robot.n_joints,):
        raise ConfigError(f"trajectory.q0 has {q0.numel()} entries, the arm has {robot.n_joints} joints")
    seeds = seed_list(int(cfg.seed), int(cfg.sim.num_seeds))
    metrics = dict(cfg.get("metrics") or {})
    actuator, sensor = group_amounts(cfg, "actuator", ActuatorConfig), group_amounts(cfg, "sensor", SensorConfig)
    disturbance = group_amounts(cfg, "disturbance", DisturbanceConfig)
    # a bad metrics.* value is refused before any file is written
    names = TrackingMetrics(**metrics, actuation=bool(actuator), steady_from=0.0).names()
    if cfg.get("objective") is not None and cfg.objective not in names:  # (run.py's, for a sweeper)
        raise ConfigError(f"objective={cfg.objective!r} is not a metric a run reports; one of: {', '.join(names)}")
    grid = grid_of(cfg)
    compare = bool(cfg.get("compare", False))
    if compare and grid is not None:
        raise ConfigError("compare=true with a grid: the comparison runs one configuration (sweep it with "
                          "--multirun, or run the grid with compare=false)")
    controller = build_controller(cfg, robot, friction)
    if compare and not controller.uses_network:
        raise ConfigError(f"the comparison (compare=true, reproduce.py) sets a neuro-SMC law's SMC half (learning "
                          f"rate 0) beside its learning half, and {type(controller).__name__} "
                          f"(controller._target_={cfg.controller._target_}) uses no network: experiments/run.py runs "
                          "it on its own")
    spec = RunSpec(
        robot=robot, path=instantiate(cfg.trajectory.path), controller=controller,
        settings=settings, q0=q0, seeds=seeds, network=network_factory(cfg), learning=learning_rule(cfg),
        friction=friction, perturbation={k: float(v) for k, v in cfg.get("perturbation", {}).items()},
        actuator=actuator, sensor=sensor, disturbance=disturbance,
        metrics=metrics, compare=compare,
        record_every=record_every(cfg), figures=bool(cfg.get("figures", True)),
        animation=bool(cfg.get("animation", False)), logger=logger_factory(cfg),
        name=cfg.controller._target_.rsplit(".", 1)[-1], singular_tolerance=float(cfg.trajectory.singular_tolerance),
        config=OmegaConf.to_container(without_hydra(cfg), resolve=True),
    )
    spec = runner.solved(spec)  # a bad gain was refused above, before these seconds of inverse kinematics
    if grid is None:
        return runner.check(spec)
    check_components(spec.plant(seeds[:1]), spec.reference, spec.controller, q0, spec.network, seeds[0])
    return _gridded(cfg, spec, grid)


PLANT_GROUPS = ("perturbation", "actuator", "sensor", "disturbance")  # the plant's groups of amounts (no _target_)


def group_amounts(cfg: DictConfig, group: str, schema) -> dict[str, object]:
    """``<group>.*`` (``actuator``, ``sensor``): the amounts as :class:`~neurosmc.run.RunSpec` holds
    them ({} for the ideal one: every stage off, the schema's defaults, the component's own)."""
    amounts = OmegaConf.to_container(cfg[group], resolve=True) if cfg.get(group) is not None else {}
    return {} if amounts == dataclasses.asdict(schema()) else amounts


def _gridded(cfg: DictConfig, spec: RunSpec, grid: Grid) -> RunSpec:
    """The spec with the grid's numbers per seed of the batch (cell c at c·S .. (c+1)·S − 1)."""
    batch, n = len(spec.seeds), spec.robot.n_joints
    controller = build_controller(cfg, spec.robot, spec.friction, **grid.arguments("controller", batch, n))
    learning = spec.learning
    if grid.parameters("learning"):
        if learning is None:
            raise ConfigError("the grid sweeps learning.* but learning=fixed: this run has no rule")
        learning = learning_rule(cfg, **grid.arguments("learning", batch, n))
    perturbation = {**spec.perturbation, **grid.arguments("perturbation", batch, n)}
    actuator = {**spec.actuator, **grid.arguments("actuator", batch, n)}
    sensor = {**spec.sensor, **grid.arguments("sensor", batch, n)}
    disturbance = {**spec.disturbance, **grid.arguments("disturbance", batch, n)}
    spec = spec.replace(controller=controller, learning=learning, perturbation=perturbation, actuator=actuator,
                        sensor=sensor, disturbance=disturbance, grid=grid,
                        config=spec.config)  # the config's own grid: it still describes the run
    spec.actuator_for(batch)  # a bad cell's amount refused in one line before anything runs
    spec.encoder_for(spec.batch_seeds())
    spec.disturbance_for(spec.batch_seeds())
    return spec


def non_finite_values(cfg: DictConfig) -> list[tuple[str, float]]:
    """(dotted key, value) of every number in the resolved config that is inf or NaN (Hydra's own
    node left out); a key that only interpolates another (``learning.dt: ${sim.dt}``) is left out,
    the one the user set named instead."""
    found = []

    def walk(node, given, prefix: str):
        if isinstance(given, str) and "${" in given:
            return  # an interpolation: its source is reported where it is set
        if isinstance(node, dict):
            for key, value in node.items():
                walk(value, given.get(key) if isinstance(given, dict) else None, f"{prefix}{key}.")
        elif isinstance(node, list):
            for i, value in enumerate(node):
                walk(value, given[i] if isinstance(given, list) and i < len(given) else None, f"{prefix}{i}.")
        elif isinstance(node, float) and not math.isfinite(node):
            found.append((prefix[:-1], node))

    plain = without_hydra(cfg)
    walk(OmegaConf.to_container(plain, resolve=True), OmegaConf.to_container(plain, resolve=False), "")
    return found


def without_hydra(cfg: DictConfig) -> DictConfig:
    """The config less Hydra's own node."""
    return OmegaConf.masked_copy(cfg, [key for key in cfg.keys() if key != "hydra"])


def check_finite(cfg: DictConfig) -> None:
    """Refuse an inf or NaN anywhere in the config, naming the key (every gain, coefficient, time and
    threshold of the components is a finite number)."""
    bad = non_finite_values(cfg)
    if bad:
        key, value = bad[0]
        raise ConfigError(f"{key} must be a finite number, got {value}")


def threads(value) -> int | None:
    """sim.num_threads: ``auto`` (None: the loop picks what the batch can use) or a positive integer."""
    if str(value).lower() == "auto":
        return None
    try:
        count = int(value)
    except (TypeError, ValueError):
        count = 0
    if count < 1 or str(count) != str(value).strip():
        raise ConfigError(f"sim.num_threads must be auto or a positive integer, got {value!r}")
    return count


def settings_from(cfg: DictConfig) -> SimulationSettings:
    sim = cfg.sim
    plant_dt = sim.get("plant_dt")
    return SimulationSettings(dt=float(sim.dt), duration=float(sim.duration),
                              plant_dt=None if plant_dt is None else float(plant_dt),
                              substeps=sim.get("substeps") if plant_dt is None else None,
                              integrator=str(sim.integrator), divergence_velocity=float(sim.divergence_velocity),
                              plant_kernel=bool(sim.plant_kernel), backend=str(sim.backend),
                              num_threads=threads(sim.num_threads), unroll_limit=sim.unroll_limit)


def dtype_and_device(cfg: DictConfig) -> tuple[torch.dtype, str]:
    """The run's dtype and device (``sim.dtype``, ``sim.device``), checked."""
    if cfg.sim.dtype not in DTYPES:
        raise ConfigError(f"sim.dtype must be one of {sorted(DTYPES)}, got {cfg.sim.dtype!r}")
    device = str(cfg.sim.device)
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"sim.device={device} but no CUDA device is available")
    return DTYPES[cfg.sim.dtype], device


def record_every(cfg: DictConfig) -> int | None:
    """``record_every`` as samples, None for ``auto`` (at most
    :data:`~neurosmc.run.runner.FIGURE_POINTS` points of the run)."""
    value = cfg.get("record_every", "auto")
    if value == "auto":
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"record_every must be a positive number of samples or auto, got {value!r}")
    return value


def build_controller(cfg: DictConfig, robot, friction=None, **per_seed):
    """The configured controller; a model-based one (a class that takes ``robot``) gets the arm
    and the plant's friction module to build its model from. ``per_seed``: constructor arguments
    that replace the config's (a grid's per-seed numbers). With ``gain_scaling=effective_inertia`` or
    ``inertia`` the class's ``INERTIA_GAINS`` are shaped per joint by the arm's inertia at ``trajectory.q0``
    (:mod:`neurosmc.control.gain_scaling`)."""
    target = hydra_target(cfg.controller)
    extra = {}
    if target is not None and "robot" in inspect.signature(target).parameters:
        extra = {"robot": robot, "friction": friction}
    scaling = str(cfg.get("gain_scaling", "none"))
    if scaling != "none" and target is not None:
        q0 = torch.tensor(list(cfg.trajectory.q0), dtype=robot.dtype, device=robot.device)
        given = {**OmegaConf.to_container(cfg.controller, resolve=True), **per_seed}
        try:  # an unknown scaling, or a controller with no torque gains: one line
            scaled = gain_scaling.scaled_gains(target, given, gain_scaling.inertia_weights(robot, q0, scaling))
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        per_seed = {**per_seed, **{k: v for k, v in scaled.items() if isinstance(v, torch.Tensor)}}
        extra = {**extra, **{k: v for k, v in scaled.items() if not isinstance(v, torch.Tensor)}}
    return _instantiated(cfg.controller, per_seed, **extra)


def hydra_target(node):
    """The class or function a config node's ``_target_`` names, or None."""
    name = node.get("_target_") if node is not None else None
    return None if name is None else get_object(name)


def learning_rule(cfg: DictConfig, **per_seed):
    """The configured learning rule, or None for ``learning=fixed`` (the network keeps its weights);
    ``per_seed``: constructor arguments that replace the config's (a grid's per-seed numbers)."""
    if cfg.get("learning") is None or cfg.learning.get("_target_") is None:
        return None
    return _instantiated(cfg.learning, per_seed)


def _instantiated(node: DictConfig, per_seed: dict, **extra):
    """``node``'s object with ``per_seed`` tensors for some of its arguments (given past the
    config, whose typed schema takes numbers only)."""
    if not per_seed:
        return instantiate(node, **extra)
    return instantiate(node, _partial_=True, **extra)(**per_seed)


def network_factory(cfg: DictConfig):
    """The configured network's factory (one seed's module from ``n_inputs=, n_outputs=``: the
    network protocol, :mod:`neurosmc.networks`), or None for ``network=none``."""
    if cfg.get("network") is None or cfg.network.get("_target_") is None:
        return None
    return instantiate(cfg.network)


def logger_factory(cfg: DictConfig):
    """The configured logger's factory (``log_dir -> logger``), or None (``logger=none``)."""
    if cfg.get("logger") is None or cfg.logger.get("_target_") is None:
        return None
    partial = instantiate(cfg.logger)
    return lambda log_dir: partial(log_dir=log_dir)


def grid_of(cfg: DictConfig) -> Grid | None:
    """The run's :class:`~neurosmc.grid.Grid` (None without ``grid``): every key a number the
    configured controller, learning rule or perturbation group has, checked before anything is built."""
    spec, shards, shard = cfg.get("grid"), cfg.get("grid_shards"), cfg.get("grid_shard")
    if not spec:
        if shards is not None or shard is not None:
            raise ConfigError("grid_shards / grid_shard cut a grid into jobs, and this run has no grid")
        return None
    if (shards is None) != (shard is None):
        raise ConfigError("grid_shards=N and grid_shard=I go together: the grid cut into N blocks of cells, this "
                          "job's the I-th (--multirun grid_shards=N 'grid_shard=range(N)')")
    try:
        grid = Grid.of(OmegaConf.to_container(spec, resolve=True))
        if shards is not None:
            grid = grid.shard(shard, shards)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    for key in grid.keys:
        group, _, parameter = key.partition(".")
        node = cfg.get(group)
        component = group in PLANT_GROUPS or (node is not None and node.get("_target_") is not None)
        if node is None or not component:
            raise ConfigError(f"grid key {key!r}: this run has no {group} to sweep")
        if parameter not in node:
            known = ", ".join(k for k in node if not str(k).startswith("_"))
            name = f"the {group} group" if group in PLANT_GROUPS else node._target_.rsplit(".", 1)[-1]
            raise ConfigError(f"grid key {key!r}: {name} has no {parameter!r} (its parameters: {known})")
    return grid


def override_value(text: str) -> str:
    """``text`` as the value of a Hydra override (``key=<value>``): as it is when plain, else quoted."""
    if re.fullmatch(r"[\w./:+-]+", text):
        return text
    return "'" + text.replace("\\", "\\\\").replace("'", "\\'") + "'"


def multirun_jobs(args: list[str], limit: int = 256) -> list[list[str]]:
    """The override lists of the jobs a multirun would launch (sweeps such as ``a=1,2`` or
    ``range(0,3)`` expanded). Past ``limit`` jobs, every swept value once (the other overrides at
    their first value) instead of every combination. Sweeps Hydra expands only with its config
    loader (``glob``) are left out: Hydra checks those jobs itself."""
    parsed = OverridesParser.create().parse_overrides(args)
    choices = []
    for o in parsed:
        if not o.is_sweep_override():
            choices.append([o.input_line])
            continue
        try:
            values = list(o.sweep_string_iterator())
        except HydraException:
            return []
        choices.append([f"{o.input_line.split('=', 1)[0]}={value}" for value in values])
    if math.prod(len(c) for c in choices) <= limit:
        return [list(job) for job in itertools.product(*choices)]
    firsts = [c[0] for c in choices]
    jobs = [firsts]
    for i, c in enumerate(choices):
        jobs.extend(firsts[:i] + [value] + firsts[i + 1:] for value in c[1:])
    return jobs
