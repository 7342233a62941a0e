"""Property: any malformed override, across the config groups, is either refused as one line of
the handled kinds before any work (composition, the finiteness check, the components' own checks,
one eager control sample) or runs to a metrics document that is valid JSON; never another
exception, which would be a traceback.

In process, what ``run.py`` does before it writes a file (``tests/test_entry_points.py`` runs the
same refusals as processes and checks the exit status and the absent run directory)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from experiments import wiring
from neurosmc.experiment import run_configuration

pytestmark = pytest.mark.slow  # processes end to end: left out of make test-fast

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
KEYS = ["controller.lam", "controller.Kc", "controller.Ks", "controller.boundary_layer", "controller.switching",
        "controller.network_inputs", "robot.friction.k1", "robot.friction.k2", "robot.friction.argument",
        "robot.model.path", "robot.model.end_effector", "sim.dt", "sim.duration", "sim.substeps", "sim.integrator",
        "sim.divergence_velocity", "sim.num_seeds", "learning.learning_rate", "learning.momentum",
        "network.hidden_map", "trajectory.path.radius", "trajectory.path.angular_rate", "trajectory.q0",
        "perturbation.friction_scale_std", "perturbation.payload_mass_max", "perturbation.mass_scale_std",
        "perturbation.payload_step_time", "perturbation.sensor_noise_q", "metrics.settle_time",
        "metrics.on_track_threshold", "metrics.sliding_band", "seed", "trajectory.singular_tolerance", "resume"]
VALUES = ["inf", "-inf", "nan", "-1", "0", "1e300", "-1e-300", "abc", "[1,2]", "[]", "null", "true", "0.5", "3",
          "[0.1,0.2,0.3]", "[nan,1,1]", "''"]
GROUPS = {"controller": ["smc", "nsmc", "pd", "model_smc", "torque_nn"], "network": ["rbf_like", "mlp", "none"],
          "learning": ["momentum", "lyapunov", "fixed"]}


@st.composite
def overrides(draw):
    chosen = [f"{key}={draw(st.sampled_from(VALUES))}" for key in
              draw(st.lists(st.sampled_from(KEYS), min_size=1, max_size=3, unique=True))]
    group = draw(st.sampled_from([None, *GROUPS]))
    if group is not None:
        chosen.insert(0, f"{group}={draw(st.sampled_from(GROUPS[group]))}")
    return chosen


@settings(max_examples=40, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(overrides())
def test_a_malformed_override_is_run_or_refused_in_one_line(chosen):
    base = ["sim.duration=0.004", "sim.num_seeds=2", "logger=none", "figures=false", "sim.fast=false"]
    try:
        with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
            cfg = compose(config_name="run", overrides=base + chosen)
    except (HydraException, OmegaConfBaseException):
        return  # refused at composition, one line (preflight)
    try:
        parts, controller = wiring.prepare(cfg)
    except wiring.GUARDED as exc:
        cause = exc.__cause__ if exc.__cause__ is not None else exc
        assert " ".join(str(cause).split()), f"{chosen}: an empty message"
        return
    seeds = parts["seeds"]  # accepted: then it runs, and its metrics are a JSON document without NaN or inf
    out = run_configuration(parts["plant_for"](seeds), parts["reference"], controller, parts["settings"], parts["q0"],
                            seeds, network_factory=parts["network_factory"], learning=parts["learning"],
                            metrics=parts["metrics"]())
    json.dumps(out.metrics, allow_nan=False)
    json.dumps(OmegaConf.to_container(cfg, resolve=True), allow_nan=False)  # and run_info.json's config
