"""Property: any malformed override, across the config groups, is either refused as one line of
the handled kinds before any work (composition, the finiteness check, the key check, the
components' own checks, one eager control sample), a line that says what is wrong rather than
Python's words for a crash, or runs on both paths (the eager loop and the fused kernel) to the same
metrics document, valid JSON; never another exception, which would be a traceback.

In process, what ``run.py`` does before it writes a file (``tests/test_entry_points.py`` runs the
same refusals as processes and checks the exit status and the absent run directory)."""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from neurosmc.run import config as RC
from neurosmc.run import run
from neurosmc.run.config_keys import check_keys
from neurosmc.simulation import FastPathFallback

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


# what Python says when code fails on a value it did not check: a crash, not a refusal
CRASH_WORDS = re.compile(r"object has no attribute|unsupported operand|not subscriptable|positional argument|"
                         r"unexpected keyword|NoneType|cannot be interpreted as|index out of range|invalid literal|"
                         r"object is not (callable|iterable)|must be real number, not")


def _refusal(chosen, exc: BaseException) -> None:
    cause = exc.__cause__ if exc.__cause__ is not None else exc
    message = " ".join(str(cause).split())
    assert message, f"{chosen}: an empty message"
    assert not CRASH_WORDS.search(message), f"{chosen}: a crash in a refusal's clothes: {message}"


@settings(max_examples=40, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(overrides())
@example(["controller.Ks=3", "learning.momentum=0.5"])  # odd but valid: these run, on both paths
@example(["controller=smc", "controller.switching=tanh", "controller.boundary_layer=0.5", "seed=3"])
@example(["network=mlp", "perturbation.mass_scale_std=0.5", "metrics.settle_time=0"])
def test_a_malformed_override_is_run_or_refused_in_one_line(chosen):
    base = ["sim.duration=0.004", "sim.num_seeds=2", "logger=none", "figures=false"]
    try:
        with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
            cfg = compose(config_name="run", overrides=base + chosen)
        check_keys(cfg, RC.ConfigError)
    except (HydraException, OmegaConfBaseException):
        return  # refused at composition, one line (preflight)
    except RC.ConfigError as exc:
        _refusal(chosen, exc)
        return
    documents = []
    for backend in ("eager", "auto"):  # the eager loop, then the fused kernel: the same refusal or the same numbers
        cfg.sim.backend = backend
        try:
            spec = RC.from_config(cfg)
        except RC.REFUSALS as exc:
            _refusal(chosen, exc)
            assert not documents, f"{chosen}: refused on the fused path only: {exc}"
            return
        with warnings.catch_warnings():  # accepted: then it runs, and its metrics are JSON without NaN or inf
            warnings.simplefilter("ignore", FastPathFallback)  # (a component the kernel lacks runs eagerly)
            out = run(spec, progress=False).slices[0]
        json.dumps(out.metrics, allow_nan=False)
        documents.append(out.metrics)
    eager, fused = documents
    assert eager["diverged"] == fused["diverged"], chosen
    for a, b in zip(eager["rms_joint_error"]["per_seed"], fused["rms_joint_error"]["per_seed"], strict=True):
        assert (a is None) == (b is None) and (a is None or a == pytest.approx(b, rel=1e-9, abs=1e-12)), chosen
    json.dumps(OmegaConf.to_container(cfg, resolve=True), allow_nan=False)  # and run_info.json's config
