"""Every option of every config group composes against its schema and instantiates."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from hydra.utils import instantiate
from omegaconf import OmegaConf
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, ValidationError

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
    TorqueCompensationController,
)
from neurosmc.learning import LewisLearning, LyapunovLearning, MomentumFeedbackLearning
from neurosmc.networks import GaussianRBFNetwork, MLPNetwork, RBFLikeNetwork
from neurosmc.networks.stacked import stacked
from neurosmc.robot import JointFriction, RigidBodyRobot
from neurosmc.run import config as RC  # importing it registers the schemas with Hydra's ConfigStore
from neurosmc.run import runner
from neurosmc.run.config_keys import unread_keys

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"

# every option of every group, those in a group's folders as Hydra names them (variant=readings/euler)
GROUPS = {g.name: sorted(str(p.relative_to(g).with_suffix("")) for p in g.rglob("*.yaml"))
          for g in CONFIGS.iterdir() if g.is_dir() and g.name != "hydra"}  # (hydra/: Hydra's own groups)


def _compose(*overrides: str, name: str = "run"):
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        return compose(config_name=name, overrides=list(overrides))


def test_the_slurm_launcher_is_submitits_with_every_option_and_ours_as_its_target():
    """hydra/launcher=slurm: the submitit_slurm launcher's options (a user's overrides of them
    read), its class ours, which Hydra takes only from the hydra_plugins package."""
    from hydra_plugins.hydra_submitit_launcher.config import SlurmQueueConf

    from hydra_plugins.neurosmc_launcher.slurm_launcher import SlurmLauncher

    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        cfg = compose(config_name="run", overrides=["hydra/launcher=slurm", "hydra.launcher.partition=gpu"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == f"{SlurmLauncher.__module__}.{SlurmLauncher.__name__}"
    assert set(launcher) == set(OmegaConf.structured(SlurmQueueConf)) and launcher.partition == "gpu"


def test_every_group_has_options():
    assert {"robot", "trajectory", "controller", "network", "learning", "sim", "experiment"} <= set(GROUPS)
    assert all(GROUPS[g] for g in GROUPS)


@pytest.mark.parametrize("group, option", [(g, o) for g, opts in GROUPS.items() for o in opts])
def test_every_option_composes_and_instantiates(group, option):
    real_arm = (group, option) in (("experiment", "real_arm"), ("plant", "real_arm"), ("experiment", "real_arm_windup"))
    later = ["disturbance.step_time=0.005"] if real_arm else []  # (its 5 s
    # load step is past a 10 ms run: refused, as it should be)
    cfg = _compose(f"{group}={option}", "sim.duration=0.01", "sim.num_seeds=2", *later)
    assert unread_keys(cfg) == []  # each of its keys one its schema or its target reads
    if group == "robot":
        robot = instantiate(cfg.robot.model, dtype=torch.float64)
        assert isinstance(robot, RigidBodyRobot) and robot.n_joints == (7 if option == "panda" else 3)
        assert len(cfg.trajectory.q0) == robot.n_joints  # the trajectories start from the robot's own q0
        assert isinstance(instantiate(cfg.robot.friction), JointFriction)
    elif group == "controller":
        controller = RC.from_config(cfg).controller
        expected = {"smc": SlidingModeController, "nsmc": NeuroSlidingModeController, "pd": PDController,
                    "torque_nn": TorqueCompensationController, "computed_torque": ComputedTorqueController,
                    "model_smc": ModelSlidingModeController, "pd_gravity": PDGravityController,
                    "integral_smc": IntegralSlidingModeController, "tde": TimeDelayController,
                    "dob_smc": DisturbanceObserverSMC, "slotine_li": SlotineLiController,
                    "super_twisting": SuperTwistingController, "lewis": LewisController}[option]
        assert type(controller) is expected
        assert controller.uses_network == (option in ("nsmc", "torque_nn", "lewis"))
    elif group == "network":
        factory = RC.network_factory(cfg)
        if option == "none":
            assert factory is None
        elif option == "sequential":  # an ordinary single-seed module, its sizes filled in: stacked per seed
            single = factory(n_inputs=9, n_outputs=3)
            assert isinstance(single, torch.nn.Sequential) and single(torch.zeros(9)).shape == (3,)
            assert single[0].in_features == 9 and single[1].normalized_shape == (16,) and single[-1].out_features == 3
            net = stacked(factory, [0, 1], 9, 3)
            assert net(torch.zeros(2, 9, dtype=torch.float64)).shape == (2, 3)
        else:
            net = stacked(factory, [0, 1], 9, 3)
            expected = {"rbf_like": RBFLikeNetwork, "gaussian_rbf": GaussianRBFNetwork, "mlp": MLPNetwork}[option]
            assert net.architecture == expected.__name__ and net(torch.zeros(2, 9, dtype=torch.float64)).shape == (2, 3)
    elif group == "learning":
        rule = RC.learning_rule(cfg)
        expected = {"momentum": MomentumFeedbackLearning, "lyapunov": LyapunovLearning, "fixed": type(None),
                    "lewis": LewisLearning}[option]
        assert type(rule) is expected
        if option in ("lyapunov", "lewis"):
            assert rule.dt == cfg.sim.dt
    # whatever the group, the whole run wires up
    spec = RC.from_config(cfg)
    assert spec.reference.num_samples == 10 and len(spec.seeds) == 2


def test_reproduce_config_composes():
    cfg = _compose(name="reproduce")
    assert cfg.sim.num_seeds == 32 and cfg.controller.Ks == 100.0


@pytest.mark.parametrize(
    "override, error",
    [
        ("controller.Kx=1", ConfigCompositionException),  # unknown key
        ("sim.dt=abc", ConfigCompositionException),  # wrong type
        ("sim.num_seeds=2.5", ConfigCompositionException),
        ("network.hidden_units=many", ConfigCompositionException),
    ],
)
def test_unknown_keys_and_wrong_types_fail_at_composition(override, error):
    with pytest.raises(error) as info:
        _compose(override)
    cause = info.value.__cause__
    assert cause is None or isinstance(cause, (ConfigAttributeError, ConfigKeyError, ValidationError))
    key = override.split("=")[0].split(".")[-1]
    assert key in str(info.value) + str(cause)


def test_simulation_settings_follow_the_config():
    default = RC.settings_from(_compose())
    assert (default.backend, default.plant_kernel, default.substeps, default.num_threads) == ("auto", True, 2, None)
    chosen = RC.settings_from(_compose("sim.backend=fused", "sim.plant_kernel=false", "sim.substeps=4",
                                       "sim.num_threads=2"))
    assert (chosen.backend, chosen.plant_kernel, chosen.substeps, chosen.num_threads) == ("fused", False, 4, 2)
    for backend in ("eager", "compiled"):
        assert RC.settings_from(_compose(f"sim.backend={backend}")).backend == backend
    for bad in ("sim.num_threads=0", "sim.num_threads=two", "sim.num_threads=1.5"):
        with pytest.raises(RC.ConfigError, match="sim.num_threads must be auto or a positive integer"):
            RC.settings_from(_compose(bad))
    with pytest.raises(ValueError, match="backend must be one of auto, fused, compiled, eager"):
        RC.settings_from(_compose("sim.backend=sometimes"))


def test_multirun_check_expands_sweeps():
    jobs = RC.multirun_jobs(["controller=smc,nsmc", "controller.Ks=20,50,100", "seed=3"])
    assert len(jobs) == 6 and ["controller=nsmc", "controller.Ks=50", "seed=3"] in jobs
    # past the limit, every swept value once, the others at their first value
    many = RC.multirun_jobs(["controller=smc,nsmc", "seed=range(0,300)"], limit=256)
    assert len(many) == 1 + 1 + 299 and ["controller=nsmc", "seed=0"] in many and ["controller=smc", "seed=299"] in many
    assert RC.multirun_jobs(["controller=glob(*)"]) == []  # left to Hydra, which has the config loader


def test_record_every_auto_keeps_the_figures_recording_bounded():
    auto = RC.record_every(_compose("sim.duration=0.01"))
    assert auto is None
    assert runner.record_every(auto, 10_000) == 2 and runner.record_every(auto, 600_000) == 120
    assert runner.record_every(auto, 3) == 1
    assert runner.record_every(RC.record_every(_compose("record_every=7")), 600_000) == 7
    with pytest.raises(RC.ConfigError, match="record_every must be a positive number of samples or auto"):
        RC.record_every(_compose("record_every=0"))


def test_a_long_cartesian_reference_is_announced_on_stderr(monkeypatch, capsys):
    """Seconds of inverse kinematics come before a long run's first progress report: two notice
    lines say so (stderr only: nothing is written before the components are checked)."""
    monkeypatch.setattr(runner, "LONG_REFERENCE", 50)
    RC.from_config(_compose("sim.duration=0.05", "sim.num_seeds=1"))
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "notice: solving the path's inverse kinematics over 50 control samples"
    assert lines[1].startswith("notice: the path's inverse kinematics took ")
    RC.from_config(_compose("sim.duration=0.04", "sim.num_seeds=1"))  # shorter: nothing said
    RC.from_config(_compose("sim.duration=0.05", "sim.num_seeds=1", "trajectory=joint_sinusoid"))
    assert capsys.readouterr().err == ""  # a joint-space path has no inverse kinematics


@pytest.mark.parametrize("robot", ["three_link_rods", "three_link_point_masses"])
def test_the_paper_arms_start_configuration_is_the_papers(robot):
    """The robot configs read q0 from neurosmc.paper (the ``paper`` resolver), the one place it is written."""
    from neurosmc import paper

    assert tuple(_compose(f"robot={robot}").robot.q0) == paper.Q0
    assert "${paper:Q0}" in (CONFIGS / "robot" / f"{robot}.yaml").read_text()
    with pytest.raises(RC.ConfigError, match="neurosmc.paper has no Q1"):
        RC.paper_value("Q1")


def _schema_defaults(schema) -> dict:
    """{field: default} of a schema dataclass, nested schemas as dicts (a required field left out)."""
    import dataclasses

    out = {}
    for f in dataclasses.fields(schema):
        value = f.default if f.default is not dataclasses.MISSING else f.default_factory() \
            if f.default_factory is not dataclasses.MISSING else None
        out[f.name] = _schema_defaults(type(value)) if dataclasses.is_dataclass(value) else value
    return out


def _restated(node: dict, defaults: dict, where: str) -> list[str]:
    found = []
    for key, value in node.items():
        if key in ("defaults", "_target_", "_partial_") or key not in defaults:
            continue
        if isinstance(value, dict) and isinstance(defaults[key], dict):
            found += _restated(value, defaults[key], f"{where}{key}.")
        elif value == defaults[key] and not (isinstance(value, str) and value.startswith("${")):
            found.append(f"{where}{key}: {value!r}")
    return found


@pytest.mark.parametrize("path", sorted(p for group in ("controller", "network", "learning", "robot", "trajectory",
                                                        "sim", "perturbation", "logger")
                                        for p in (CONFIGS / group).glob("*.yaml")), ids=lambda p: p.stem)
def test_no_option_file_restates_a_default(path):
    """Every default has one definition, the component's own (its schema reads it from the signature):
    an option file that wrote a default out again would drift from it unseen."""
    import yaml

    from neurosmc.config_schema import SCHEMAS

    node = yaml.safe_load(path.read_text()) or {}
    schemas = {name: schema for _, name, schema in SCHEMAS}
    names = [d for d in node.get("defaults", []) if isinstance(d, str) and d.endswith("_schema")]
    assert names, f"{path.name} extends no schema"
    assert _restated(node, _schema_defaults(schemas[names[0]]), "") == []
