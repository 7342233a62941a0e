"""Shared wiring of the entry scripts: Hydra config -> neurosmc components; files of a run.

The only module besides the entry scripts that knows about Hydra.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import logging
import math
import os
import shutil
import signal
import subprocess
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException, InstantiationException
from hydra.types import RunMode
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from experiments.config_keys import check_keys
from neurosmc import resume as resume_state
from neurosmc.codegen.cpu_kernel import KernelBuildError
from neurosmc.config_schema import SCHEMAS
from neurosmc.experiment import build_plant, build_reference, seed_list
from neurosmc.files import write_json, write_text  # noqa: F401 (the entry scripts' writers)
from neurosmc.metrics import TrackingMetrics
from neurosmc.metrics.track import track_warning
from neurosmc.simulation import FastPathFallback, SimulationSettings

log = logging.getLogger("neurosmc")

DTYPES = {"float64": torch.float64, "float32": torch.float32}
CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"


def register_schemas() -> None:
    """Typed schemas the config files extend: unknown keys and wrong types fail at composition."""
    store = ConfigStore.instance()
    for group, name, node in SCHEMAS:
        store.store(group=group, name=name, node=node)


register_schemas()


def choices_help() -> str:
    """``group: option, option, ...`` for each config group a user can choose from, the typed
    schemas the option files extend left out (the ``--help`` text's list, through the resolver
    ``neurosmc_choices``; the user's own groups and options on hydra.searchpath included)."""
    from hydra.core.global_hydra import GlobalHydra

    if not GlobalHydra.instance().is_initialized():
        return ""
    loader = GlobalHydra.instance().config_loader()
    lines = []

    def listed(group: str) -> None:  # a group's options, then its folders' (variant=readings/<option>)
        options = [o for o in loader.get_group_options(group) if not o.endswith("_schema")]
        if options:
            lines.append(f"{group}: {', '.join(options)}")
        for sub in sorted(loader.list_groups(group)):
            listed(f"{group}/{sub}")

    for group in sorted(g for g in loader.list_groups("") if g != "hydra"):
        listed(group)
    return "\n".join(lines)


if not OmegaConf.has_resolver("neurosmc_choices"):
    OmegaConf.register_new_resolver("neurosmc_choices", choices_help)


class ConfigError(ValueError):
    """A bad value in the configuration: reported as one line, exit status 2."""


def non_finite_values(cfg: DictConfig) -> list[tuple[str, float]]:
    """(dotted key, value) of every number in the resolved config that is inf or NaN (Hydra's own
    node left out)."""
    found = []

    def walk(node, prefix: str):
        if isinstance(node, dict):
            for key, value in node.items():
                walk(value, f"{prefix}{key}.")
        elif isinstance(node, list):
            for i, value in enumerate(node):
                walk(value, f"{prefix}{i}.")
        elif isinstance(node, float) and not math.isfinite(node):
            found.append((prefix[:-1], node))

    walk(OmegaConf.to_container(without_hydra(cfg), resolve=True), "")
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


def in_multirun() -> bool:
    """Whether this process runs a job of a Hydra multirun."""
    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


def run_dir() -> Path:
    """The Hydra run directory of this job (entry scripts only)."""
    return Path(HydraConfig.get().runtime.output_dir)


def job_overrides() -> dict[str, str]:
    """This job's command-line overrides as {key: value} (the swept parameters of a multirun)."""
    out = {}
    for item in HydraConfig.get().overrides.task:
        key, _, value = item.partition("=")
        out[key.lstrip("+~")] = value
    return out


def build_logger(cfg: DictConfig, out_dir: Path):
    """The configured logger writing into ``out_dir``, or None (``logger=none``)."""
    if cfg.get("logger") is None or cfg.logger.get("_target_") is None:
        return None
    return instantiate(cfg.logger)(log_dir=out_dir)


def _threads(value) -> int | None:
    """sim.num_threads: ``auto`` (None: the loop picks what the batch can use) or a positive integer."""
    if str(value).lower() == "auto":
        return None
    try:
        threads = int(value)
    except (TypeError, ValueError):
        threads = 0
    if threads < 1 or str(threads) != str(value).strip():
        raise ConfigError(f"sim.num_threads must be auto or a positive integer, got {value!r}")
    return threads


def settings_from(cfg: DictConfig) -> SimulationSettings:
    sim = cfg.sim
    plant_dt = sim.get("plant_dt")
    fast = sim.fast if isinstance(sim.fast, bool) else str(sim.fast)
    return SimulationSettings(dt=float(sim.dt), duration=float(sim.duration),
                              plant_dt=None if plant_dt is None else float(plant_dt),
                              substeps=sim.get("substeps") if plant_dt is None else None,
                              integrator=str(sim.integrator), divergence_velocity=float(sim.divergence_velocity),
                              trace_plant=bool(sim.trace_plant), fast=fast, fuse=bool(sim.fuse),
                              num_threads=_threads(sim.num_threads), unroll_limit=sim.unroll_limit)


def setup_torch(cfg: DictConfig) -> tuple[torch.dtype, str]:
    """The run's dtype and device. torch's own threads (for the work around the loop: inverse
    kinematics, figures) are one, or sim.num_threads when given; the loop sets its own."""
    if cfg.sim.dtype not in DTYPES:
        raise ConfigError(f"sim.dtype must be one of {sorted(DTYPES)}, got {cfg.sim.dtype!r}")
    device = str(cfg.sim.device)
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"sim.device={device} but no CUDA device is available")
    torch.set_num_threads(_threads(cfg.sim.num_threads) or 1)
    return DTYPES[cfg.sim.dtype], device


class FigureJob:
    """A figure function with its arguments and the file it writes (for :func:`side_by_side`)."""

    def __init__(self, function: Callable[..., Path], *args, path: Path):
        self.function, self.args, self.path = function, args, Path(path)

    def __call__(self) -> Path:
        return self.function(*self.args, self.path)


def side_by_side(jobs: dict[str, FigureJob]) -> dict[str, Path]:
    """Run independent jobs that each write one file (figures), half of them in a forked child
    process while this one runs the other half: on two cores the figures take half the time. A
    job the child did not finish (no fork on this system, a crash) runs here afterwards, so the
    result is the same as running them one by one. Returns {name: path}."""
    names = list(jobs)
    if len(names) < 2 or not hasattr(os, "fork") or (os.cpu_count() or 1) < 2:
        return {name: jobs[name]() for name in names}
    there, here = names[::2], names[1::2]

    def child():
        for name in there:
            jobs[name]()

    import multiprocessing

    process = multiprocessing.get_context("fork").Process(target=child, daemon=True)
    process.start()
    done = {name: jobs[name]() for name in here}
    process.join()
    for name in there:  # the child's files, or this process's own run of a job it did not finish
        done[name] = jobs[name].path if process.exitcode == 0 and jobs[name].path.exists() else jobs[name]()
    return {name: done[name] for name in names}


def one_line_notices() -> None:
    """A fast-path fallback is one ``notice:`` line on stderr (not Python's two-line warning)."""
    default = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, FastPathFallback):
            print(f"notice: {message}", file=sys.stderr, flush=True)
        else:
            default(message, category, filename, lineno, file, line)

    warnings.showwarning = show


LONG_REFERENCE = 100_000  # control samples from which solving a Cartesian path is announced


def build_components(cfg: DictConfig) -> dict:
    """Everything a run needs, instantiated from the config (the reference included)."""
    parts = build_cheap_components(cfg)
    parts["reference"] = solve_reference(cfg, parts)
    return parts


def build_cheap_components(cfg: DictConfig) -> dict:
    """What a run needs but the reference trajectory (seconds of inverse kinematics, solved last so
    that a bad value elsewhere is refused at once)."""
    check_finite(cfg)
    dtype, device = setup_torch(cfg)
    settings = settings_from(cfg)
    robot = instantiate(cfg.robot.model, dtype=dtype, device=device)
    friction = instantiate(cfg.robot.friction) if cfg.robot.get("friction") is not None else None
    q0 = torch.tensor(list(cfg.trajectory.q0), dtype=dtype, device=device)
    if q0.shape != (robot.n_joints,):
        raise ConfigError(f"trajectory.q0 has {q0.numel()} entries, the arm has {robot.n_joints} joints")
    seeds = seed_list(int(cfg.seed), int(cfg.sim.num_seeds))
    perturbation = cfg.get("perturbation", {})

    def plant_for(seed_values, **per_seed):  # per_seed: (B,) amounts that replace the config's (a grid's)
        amounts = {key: float(value) for key, value in perturbation.items()}
        return build_plant(robot, friction, seed_values, **{**amounts, **per_seed})

    def metrics():
        return TrackingMetrics(**dict(cfg.get("metrics") or {}))

    names = metrics().names()  # built once now: a bad metrics.* value is refused before any file is written
    if cfg.get("objective") is not None and cfg.objective not in names:  # (run.py's, for a sweeper)
        raise ConfigError(f"objective={cfg.objective!r} is not a metric a run reports; one of: {', '.join(names)}")
    return {
        "robot": robot, "friction": friction, "settings": settings, "seeds": seeds, "q0": q0,
        "path": instantiate(cfg.trajectory.path), "plant_for": plant_for, "network_factory": network_factory(cfg),
        "learning": learning_rule(cfg), "metrics": metrics,
    }


def solve_reference(cfg: DictConfig, parts: dict):
    """The desired joint trajectory of ``parts``' path on the control grid (a long one announced)."""
    settings, path = parts["settings"], parts["path"]
    long = settings.num_samples >= LONG_REFERENCE and not hasattr(path, "joint_motion")
    if long:  # seconds of inverse kinematics before the run's first report: said (on stderr, no file yet)
        print(f"notice: solving the path's inverse kinematics over {settings.num_samples} control samples",
              file=sys.stderr, flush=True)
    start = time.perf_counter()
    reference = build_reference(parts["robot"], path, settings, parts["q0"],
                                singular_tolerance=cfg.trajectory.singular_tolerance)
    if long:
        print(f"notice: the path's inverse kinematics took {time.perf_counter() - start:.1f} s", file=sys.stderr,
              flush=True)
    return reference


FIGURE_POINTS = 5000  # recorded points of a figure's run with record_every=auto: memory stays flat with T


def record_every(cfg: DictConfig, num_samples: int) -> int:
    """``record_every`` as samples: ``auto`` keeps at most :data:`FIGURE_POINTS` points of the run."""
    value = cfg.get("record_every", "auto")
    if value == "auto":
        return max(1, math.ceil(num_samples / FIGURE_POINTS))
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"record_every must be a positive number of samples or auto, got {value!r}")
    return value


GUARDED = (ConfigError, ValueError, FileNotFoundError, InstantiationException, KernelBuildError)  # one-line errors
EXIT_CRASH = 1  # an exception of the code itself (a component's, say): one error line naming where
EXIT_BAD_INPUT = 2  # refused before any work: one error line, no run directory
EXIT_ALL_DIVERGED = 3  # ran, and every seed diverged: the metrics are written


def prepare(cfg: DictConfig, controller_for: Callable | None = None) -> tuple[dict, object]:
    """Everything a run needs, built and checked before any file is written, kernel compiled or
    sample simulated (``GUARDED`` errors otherwise): the components, the controller
    (``controller_for(cfg, parts)``, the configured one by default), and one eager control sample
    of one seed (sizes of gains and network against the arm)."""
    from neurosmc.experiment import check_components

    parts = build_cheap_components(cfg)
    controller = (controller_for or build_controller)(cfg, parts)  # a bad gain is refused before the IK
    parts["reference"] = solve_reference(cfg, parts)
    seeds = parts["seeds"]
    check_components(parts["plant_for"](seeds[:1]), parts["reference"], controller, parts["q0"],
                     parts["network_factory"], seeds[0])
    return parts, controller


def build_controller(cfg: DictConfig, parts: dict, **per_seed):
    """The configured controller; a model-based one (a class that takes ``robot``) gets the arm
    and the plant's friction module to build its model from. ``per_seed``: constructor arguments
    that replace the config's (a grid's per-seed numbers)."""
    import inspect

    target = hydra_target(cfg.controller)
    extra = {}
    if target is not None and "robot" in inspect.signature(target).parameters:
        extra = {"robot": parts["robot"], "friction": parts["friction"]}
    return _instantiated(cfg.controller, per_seed, **extra)


def hydra_target(node):
    """The class or function a config node's ``_target_`` names, or None."""
    from hydra.utils import get_object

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


def grid_of(cfg: DictConfig):
    """The run's :class:`~neurosmc.grid.Grid` (None without ``grid``): every key a number the
    configured controller, learning rule or perturbation group has, checked before anything is built."""
    from neurosmc.grid import Grid

    spec = cfg.get("grid")
    if not spec:
        return None
    try:
        grid = Grid.of(OmegaConf.to_container(spec, resolve=True))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    for key in grid.keys:
        group, _, parameter = key.partition(".")
        node = cfg.get(group)
        component = group == "perturbation" or (node is not None and node.get("_target_") is not None)
        if node is None or not component:
            raise ConfigError(f"grid key {key!r}: this run has no {group} to sweep")
        if parameter not in node:
            known = ", ".join(k for k in node if not str(k).startswith("_"))
            name = "the perturbation group" if group == "perturbation" else node._target_.rsplit(".", 1)[-1]
            raise ConfigError(f"grid key {key!r}: {name} has no {parameter!r} (its parameters: {known})")
    return grid


def network_factory(cfg: DictConfig):
    """The configured network's factory (a partial taking the seeds and sizes), or None for
    ``network=none``."""
    if cfg.get("network") is None or cfg.network.get("_target_") is None:
        return None
    return instantiate(cfg.network)


def headline_metrics(document: dict) -> dict[str, float | None]:
    """The final numbers a sweep compares, flat (mean over seeds)."""
    out = {"final/diverged": float(document["diverged"])}
    for key in ("diverged_fraction", "on_track_fraction"):
        if (document.get("track") or {}).get(key) is not None:
            out[f"final/{key}"] = document["track"][key]
    for key in ("rms_cartesian_error", "max_cartesian_error"):
        if key in document:
            out[f"final/{key}"] = document[key]["mean"]
    for j, value in enumerate(document["rms_joint_error"]["mean"] or []):
        out[f"final/rms_joint_error/joint{j + 1}"] = value
    return out


def git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() or None if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def git_dirty() -> bool | None:
    """Whether the work tree has changes not committed (None outside a git checkout)."""
    try:
        out = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True,
                             timeout=5, cwd=Path(__file__).resolve().parent)
        return bool(out.stdout.strip()) if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def versions() -> dict[str, str | None]:
    """The versions a run's numbers depend on."""
    import platform
    from importlib import metadata

    out = {"python": platform.python_version()}
    for name in ("torch", "numpy", "hydra-core", "pytorch-kinematics", "omegaconf"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def run_info(cfg: DictConfig, seeds: list[int] | None = None, execution: dict | None = None) -> dict:
    """Provenance written beside the metrics: the resolved config, the seeds, the versions, the
    CPU's vector width (seeds per SIMD vector of the fused kernel, float64 and float32), how the
    run executed, the git commit and whether the work tree was dirty, the command line."""
    from neurosmc.simulation import fused_loop

    try:
        width = {"float64": fused_loop.vector_width("double"), "float32": fused_loop.vector_width("float")}
    except KernelBuildError:
        width = None
    return {"config": OmegaConf.to_container(cfg, resolve=True), "seeds": seeds, "versions": versions(),
            "vector_width": width, "execution": execution, "git_commit": git_commit(), "git_dirty": git_dirty(),
            "argv": sys.argv}


def _one_line(exc: BaseException) -> str:
    """The first line of a config error and of its cause, e.g. "Could not override 'controller.Kx'.
    Key 'Kx' not in 'NeuroSlidingModeConfig'"."""
    parts = [str(exc).strip().splitlines()[0]] if str(exc).strip() else [type(exc).__name__]
    if exc.__cause__ is not None and str(exc.__cause__).strip():
        parts.append(str(exc.__cause__).strip().splitlines()[0])
    return " ".join(parts)


def _expanded_overrides(args: list[str], limit: int = 256) -> list[list[str]]:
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


def preflight(config_name: str, argv: list[str] | None = None) -> None:
    """Compose the config of every job before Hydra does, so that a wrong key, type or option, or a
    key nothing reads (:mod:`experiments.config_keys`), is one ``error:`` line and exit status 2,
    for a plain run and for each job of a ``--multirun`` (before any job starts). Runs with other
    Hydra flags (--cfg, --help, ...) are left to Hydra."""
    args = sys.argv[1:] if argv is None else argv
    one_line_notices()
    multirun = any(a in ("-m", "--multirun") for a in args)
    overrides = [a for a in args if a not in ("-m", "--multirun")]
    if any(a.startswith("-") for a in overrides):
        return
    if multirun and "hydra/launcher=submitit_slurm" in overrides and shutil.which("srun") is None:
        print("error: hydra/launcher=submitit_slurm submits to a SLURM cluster, and no srun command was found "
              "on this machine (hydra/launcher=submitit_local runs the same jobs as local processes)", file=sys.stderr)
        sys.exit(2)
    try:
        jobs = _expanded_overrides(overrides) if multirun else [overrides]
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
            for job in jobs:
                cfg = compose(config_name=config_name, overrides=job, return_hydra_config=True)
                check_finite(cfg)
                check_keys(cfg, ConfigError)  # +sim.delay=...: a key nothing reads is refused, not recorded
    except (HydraException, OmegaConfBaseException) as exc:
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        sys.exit(2)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)


def guarded(main_body):
    """Run ``main_body``; a refusal or a crash is one ``error:`` line on stderr, no traceback: bad
    input (``GUARDED``) exits with status 2, a crash (an exception of a component's own code, say)
    with status 1 and names where it was raised (``HYDRA_FULL_ERROR=1`` shows the traceback).

    A single run then removes what it had written (its run directory, when that holds nothing
    else), unless its metrics were written. In a multirun the job leaves its message in
    ``error.txt`` of its directory and returns, so the sweep goes on; the sweep summary reports the
    job as failed and the sweep exits non-zero.
    """
    before = _entries(run_dir()) if HydraConfig.initialized() else None
    try:
        return main_body()
    except GUARDED as exc:
        cause = exc.__cause__ if isinstance(exc, InstantiationException) and exc.__cause__ else exc
        return _failed(" ".join(str(cause).split()), before, EXIT_BAD_INPUT)
    except Exception as exc:  # a crash: one line too, and no half-run left behind
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        return _failed(crash_line(exc), before, EXIT_CRASH)


def crash_line(exc: BaseException) -> str:
    """``RuntimeError: <first line> (raised at my_networks/net.py:12 in forward; HYDRA_FULL_ERROR=1
    shows the traceback)``: where in code other than torch's, Hydra's or Python's the exception rose."""
    import sysconfig
    import traceback

    import omegaconf

    libraries = tuple(str(Path(m.__file__).resolve().parent) for m in (torch, omegaconf, sys.modules["hydra"]))
    libraries += (str(Path(sysconfig.get_paths()["stdlib"]).resolve()),)
    frames = traceback.extract_tb(exc.__traceback__)
    own = [f for f in frames if not str(Path(f.filename).resolve()).startswith(libraries)] or frames
    where = ""
    if own:
        frame = own[-1]
        try:
            shown = Path(frame.filename).resolve().relative_to(Path.cwd())
        except ValueError:
            shown = frame.filename
        where = f"raised at {shown}:{frame.lineno} in {frame.name}; "
    text = " ".join(str(exc).split()) or "no message"
    return f"{type(exc).__name__}: {text} ({where}HYDRA_FULL_ERROR=1 shows the traceback)"


def _entries(directory: Path) -> set[str] | None:
    try:
        return {p.name for p in directory.iterdir()}
    except OSError:
        return None


def _failed(message: str, before: set[str] | None, status: int):
    print(f"error: {message}", file=sys.stderr, flush=True)
    if in_multirun():
        write_text(run_dir() / "error.txt", message + "\n")
        return None
    if HydraConfig.initialized():
        _remove_what_this_run_wrote(run_dir(), before)
    sys.exit(status)


def _remove_what_this_run_wrote(directory: Path, before: set[str] | None) -> None:
    """A run that stopped before its metrics were written leaves nothing behind: what it added to
    ``directory`` since ``before`` (a log, event files) is removed, and the directory with it when
    nothing else but Hydra's record of the config (``.hydra``) is left. Anything there before the
    run is kept."""
    if before is None or (directory / "metrics.json").exists() and "metrics.json" not in before:
        return
    for handler in logging.getLogger().handlers:  # run.log: closed before it goes
        if isinstance(handler, logging.FileHandler) and Path(handler.baseFilename).parent == directory:
            handler.close()
    for name in _entries(directory) or set():
        if name in before:
            continue
        path = directory / name
        try:
            shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()
        except OSError:
            pass
    _remove_if_only_hydras(directory)


class Interrupted(BaseException):
    """A signal outside the loop's deferring section: the run stops where it is."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class Interrupts:
    """SIGINT and SIGTERM stop the run within a second at every stage. While the loop runs (inside
    :meth:`deferring`, which ``simulate`` enters around its loop because this object is its
    ``stop``), a signal is kept for the loop's next sample boundary, which the loop asks this
    object about: the run stops there and keeps the metrics of the samples done. At any other stage
    (solving the path's inverse kinematics, building the kernel, drawing the figures) it stops at
    once (:class:`Interrupted`): one ``error:`` line, exit status 128 + the signal's number, and
    what the run had written removed unless its metrics were. A second signal of the same kind acts
    as usual. A context manager: the handlers are installed inside it only, and only in the main
    thread."""

    def __init__(self):
        self.signal: int | None = None
        self._before: dict = {}
        self._deferring = 0
        self._entries: set[str] | None = None

    def __call__(self) -> bool:
        return self.signal is not None

    @contextlib.contextmanager
    def deferring(self):
        """Inside: a signal waits for the loop's next sample boundary."""
        self._deferring += 1
        try:
            yield self
        finally:
            self._deferring -= 1

    def _handle(self, signum, frame):
        self.signal = signum
        signal.signal(signum, self._before.get(signum, signal.SIG_DFL))  # the next one acts as usual
        startup = sys.modules.get("experiments.startup")
        if startup is not None:  # (which is the start-up's handler: it says this is the second)
            startup.phase = startup.AGAIN
        if not self._deferring:
            raise Interrupted(signum)

    def __enter__(self):
        import threading

        self._entries = _entries(run_dir()) if HydraConfig.initialized() else None
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._before[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, kind, exc, traceback):
        for signum, handler in self._before.items():
            signal.signal(signum, handler)
        startup = sys.modules.get("experiments.startup")
        if startup is not None:  # a Ctrl-C from here on interrupts what comes after a run, not its start
            startup.phase = startup.AFTER_A_RUN
        if isinstance(exc, Interrupted):
            self._stopped(exc.signum)
        return False

    def _stopped(self, signum: int) -> None:
        name = signal.Signals(signum).name
        out = run_dir() if HydraConfig.initialized() else None
        metrics = None if out is None else out / "metrics.json"
        if metrics is not None and metrics.exists() and "metrics.json" not in (self._entries or set()):
            print(f"error: stopped by {name} after the run; its metrics are in {metrics} (its figures and "
                  "run_info.json not all written)", file=sys.stderr, flush=True)
        else:
            print(f"error: stopped by {name} before the run finished; nothing was written", file=sys.stderr,
                  flush=True)
            if out is not None:
                _remove_what_this_run_wrote(out, self._entries)
        sys.exit(128 + signum)

    def exit_status(self) -> int:
        """128 + the signal's number: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + int(self.signal)


def exit_if_interrupted(interrupts: Interrupts, documents: list[dict]) -> None:
    """After a run that a signal stopped (its metrics written, marked interrupted): one line, and
    the signal's exit status."""
    if interrupts.signal is None:
        return
    name = signal.Signals(interrupts.signal).name
    done = [d.get("samples_done") for d in documents if d.get("interrupted")]
    where = run_dir() / "metrics.json" if HydraConfig.initialized() else "metrics.json"
    at = f" after {done[0]} samples" if done else ""
    print(f"error: stopped by {name}{at}; the metrics of the samples done are in {where}", file=sys.stderr)
    sys.exit(interrupts.exit_status())


def warn_if_seeds_lost(document: dict, label: str = "") -> None:
    """One ``warning:`` line on stderr when a run lost seeds (diverged or off track), how many and
    from when: its errors are over the rest."""
    message = track_warning(document["track"], label) if "track" in document else None
    if message:
        print(message, file=sys.stderr, flush=True)




def exit_if_all_diverged(documents: list[dict]) -> None:
    """A single run whose every seed diverged exits with status 3 after one line (its metrics are
    written); in a multirun the job returns and the sweep's summary marks it."""
    seeds = sum(d["num_seeds"] for d in documents)
    if seeds == 0 or sum(d["diverged"] for d in documents) < seeds:
        return
    if in_multirun():
        return
    where = run_dir() / "metrics.json" if HydraConfig.initialized() else "metrics.json"
    print(f"error: every seed diverged ({seeds} of {seeds}); the metrics are in {where}", file=sys.stderr)
    sys.exit(EXIT_ALL_DIVERGED)


def resumed(cfg: DictConfig) -> dict | None:
    """With ``resume=true`` in a multirun: the metrics document of this job's directory when a
    complete run of the same config is there (the job is skipped), else None, after setting what
    an earlier attempt wrote there aside (into ``previous_attempt/``; its log is kept and appended
    to). A single run ignores the option."""
    if not (cfg.get("resume") and in_multirun()):
        return None
    out = run_dir()
    state = resume_state.run_state(out, OmegaConf.to_container(cfg, resolve=True))
    if state.complete:
        log.info("resume: %s is complete, skipped", out)
        return json.loads((out / "metrics.json").read_text())
    if resume_state.set_aside(out):
        log.info("resume: %s is run again (%s); what it held is in %s", out, state.reason,
                 resume_state.PREVIOUS_ATTEMPT)
    return None


def run_and_exit(main: Callable[[], object]) -> None:
    """Run an entry script's ``main``, then exit at once with its status: everything it wrote is
    closed and flushed by then (files are written whole, the loggers closed, the log shut down, the
    exit handlers run: a launcher's worker processes are stopped), and Python's own teardown of
    torch's modules would add a second or more to every run."""
    try:
        main()
        status = 0
    except SystemExit as exc:
        if exc.code is None or isinstance(exc.code, int):
            status = exc.code or 0
        else:  # sys.exit("message"), as Python shows it
            print(exc.code, file=sys.stderr)
            status = 1
    if _children_alive():  # a launcher's worker processes (joblib's): Python's own exit stops them
        sys.exit(status)
    import atexit

    atexit._run_exitfuncs()  # (logging's shutdown among them)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


def _children_alive() -> bool:
    """Whether this process has a child process running (True where the system cannot say)."""
    try:
        return any((task / "children").read_text().split() for task in Path(f"/proc/{os.getpid()}/task").iterdir())
    except OSError:
        return True


def dry_run(cfg: DictConfig) -> bool:
    """With ``dry_run`` (``debug=dry``): the resolved config printed (Hydra's own node left out),
    the run directory Hydra made removed; True. Else False."""
    if not cfg.get("dry_run"):
        return False
    print(OmegaConf.to_yaml(without_hydra(cfg), resolve=True), end="")
    remove_empty_run_dir()
    return True


def remove_empty_run_dir() -> None:
    """This job's run directory, removed when it holds nothing but ``.hydra`` (a start-up interrupted)."""
    if HydraConfig.initialized():
        _remove_if_only_hydras(run_dir())


def _remove_if_only_hydras(directory: Path) -> None:
    """A refused run leaves no run directory: removed when it holds nothing but Hydra's record of
    the config (``.hydra``), which Hydra writes before the job starts."""
    try:
        if directory.is_dir() and {p.name for p in directory.iterdir()} <= {".hydra"}:
            shutil.rmtree(directory)
    except OSError:
        pass
