"""Bad input to the entry scripts, in process: each refusal one ``error:`` line, exit status 2,
nothing written (the run directory absent). ``tests/test_entry_points.py`` runs two of them as
processes end to end; here each script file runs in this process as Python runs it (its folder
first on the path, so its sibling modules import), and its own ``preflight`` and ``main`` are
called: a fraction of a second a case instead of a process's start."""

from __future__ import annotations

import contextlib
import io
import logging
import runpy
import signal
import sys
import warnings
from pathlib import Path

import pytest

from neurosmc.run.config import CONFIG_DIR

EXPERIMENTS = CONFIG_DIR.parent / "experiments"


@contextlib.contextmanager
def _process_kept():
    """Logging and warnings as they were before the block: Hydra configures logging for each run (a
    file handler in the run's directory) and the scripts show warnings their way, which must not
    outlive the run in a process that goes on to other tests."""
    shown, handler = warnings.showwarning, signal.getsignal(signal.SIGINT)  # (importing a script sets its own)
    loggers = [logging.getLogger(), *(lg for lg in logging.Logger.manager.loggerDict.values()
                                      if isinstance(lg, logging.Logger))]
    saved = [(lg, list(lg.handlers), lg.level, lg.propagate, lg.disabled) for lg in loggers]
    try:
        yield
    finally:
        warnings.showwarning = shown
        signal.signal(signal.SIGINT, handler)
        for lg, handlers, level, propagate, disabled in saved:
            for handler in lg.handlers:
                if handler not in handlers:
                    handler.close()
            lg.handlers[:] = handlers
            lg.setLevel(level)
            lg.propagate, lg.disabled = propagate, disabled


@contextlib.contextmanager
def _scripts_folder_first():
    """``experiments/`` first on ``sys.path``, as when Python runs a script of it: its sibling
    modules (and the sweep callbacks Hydra instantiates by name) import."""
    sys.path.insert(0, str(EXPERIMENTS))
    try:
        yield
    finally:
        sys.path.remove(str(EXPERIMENTS))


def script(name: str) -> dict:
    """The globals of ``experiments/<name>.py`` run as a module that is not ``__main__`` (so its
    ``main`` is defined, not called)."""
    with _scripts_folder_first():
        return runpy.run_path(str(EXPERIMENTS / f"{name}.py"), run_name=f"{name}_script")


def run_here(name: str, out: Path, *overrides: str) -> tuple[int, str]:
    """``experiments/<name>.py`` with ``overrides`` in this process, into ``out``: (exit status,
    stderr). What ``python experiments/<name>.py ...`` does but exiting the process."""
    args = [f"hydra.run.dir={out}", *overrides]
    err = io.StringIO()
    before = sys.argv
    sys.argv = [f"{name}.py", f"--config-path={CONFIG_DIR}", *args]
    try:
        with contextlib.redirect_stderr(err), _process_kept(), _scripts_folder_first():
            entry = script(name)
            try:
                entry["preflight"](name, args)
                entry["main"]()
                status = 0
            except SystemExit as exc:
                status = exc.code if isinstance(exc.code, int) else 1
    finally:
        sys.argv = before
    return status, err.getvalue()


BAD = [
    ("sim.dt=abc", "could not be converted to Float"),  # wrong type
    ("controller=foo", "Could not find 'controller/foo'"),  # no such option
    ("sim.plant_dt=0.0003", "integer multiple"),
    ("controller.lam=-1", "lambda must be positive"),
    ("robot.model.path=missing.urdf", "URDF file not found"),
    ("sim.num_seeds=0", "num_seeds"),
    ("sim.dtype=float16", "sim.dtype"),
    ("controller.Ks=abc", "gain Ks must be a number"),
    ("sim.dt=inf", "sim.dt must be a finite number"),
    ("sim.divergence_velocity=-1", "sim.divergence_velocity must be a positive velocity"),
    ("controller.Kc=[1,2]", "gain Kc has 2 entries, the arm has 3 joints"),  # before the event file
    ("perturbation.sensor_noise_q=-1", "sensor_noise_q must be a non-negative number"),
    ("metrics.settle_time=-1", "settle_time must be a non-negative number"),  # before the event file
    ("trajectory.singular_tolerance=0.5", "the path passes through a singular configuration of the arm"),
    ("grid={controller.Kx: [1, 2]}", "grid key 'controller.Kx': NeuroSlidingModeController has no 'Kx'"),
    ("objective=rms_error", "objective='rms_error' is not a metric a run reports; one of: rms_joint_error"),
    # keys nothing reads: Hydra's + adds them past the schemas; refused, not recorded and ignored
    ("+sim.delay=0.001", "sim.delay is read by nothing: it is not an option of the schema SimConfig"),
    ("+robot.torque_limit=50", "robot.torque_limit is read by nothing: it is not an option of the schema RobotConfig"),
    ("+foo=1", "foo is read by nothing: it is not an option of the schema RunConfig"),
    ("+metrics.foo=1", "metrics.foo is read by nothing: it is not an option of the schema MetricsConfig"),
    ("++controller.zz=1", "controller.zz is read by nothing"),
    ("controller._target_=nope.Nope", "controller._target_: nope.Nope does not import (No module named 'nope')"),
    ("actuator.effort=-1", "actuator.effort must be a positive number per joint"),
    ("actuator.effort=abc", "actuator.effort must be a number or one per joint, got 'abc' (or urdf"),
    ("actuator.rate_limit=[1,2]", "actuator.rate_limit has 2 entries, the arm has 3 joints"),
    ("actuator.time_constant=[0.01,0,0.01]", "positive on every joint or zero on every joint"),
    ("actuator.delay=-1", "actuator.delay must be a non-negative whole number of samples"),
    ("actuator.delay=1.5", "could not be converted to Integer"),
    ("+actuator.lag=1", "actuator.lag is read by nothing: it is not an option of the schema ActuatorConfig"),
    ("grid={actuator.delay: [0, 1.5]}", "actuator.delay must be a whole number of control samples"),
    ("learning.torque=applied", "learning.torque=applied learns from the torque the actuator's limit lets through, "
                                "and the actuator has no limit: set actuator.effort"),
    ("learning.torque=given", "learning.torque must be one of commanded, applied, got 'given'"),
    ("sensor.velocity=estimated", "sensor.velocity must be one of exact, differenced, got 'estimated'"),
    ("sensor.counts_per_revolution=0", "sensor.counts_per_revolution must be a positive finite number per joint"),
    ("sensor.velocity_cutoff=50", "sensor.velocity_cutoff filters the differenced velocity"),
    ("sensor.delay=-1", "sensor.delay must be a non-negative whole number of samples"),
    ("sensor.bias_std=-0.1", "sensor.bias_std must be a non-negative finite number per joint"),
    ("+sensor.noise=1", "sensor.noise is read by nothing: it is not an option of the schema SensorConfig"),
    ("disturbance.step_time=20", "disturbance.step_time must be a time in the run, 0 <= t < 0.01 s"),
    ("disturbance.sine_frequency=0", "disturbance.sine_frequency must be a positive number of Hz"),
    ("disturbance.impulse=[1,2]", "disturbance.impulse has shape (2,)"),
    ("grid={disturbance.step_time: [0, 1]}", "the disturbance's step_time is one for the whole batch"),
    ("disturbance.noise_std=-1", "disturbance.noise_std must be a non-negative number per joint"),
    ("disturbance.noise_bandwidth=0", "disturbance.noise_bandwidth must be a positive number of Hz"),
    ("perturbation.start_offset_std=-1", "perturbation.start_offset_std must be a non-negative number"),
    ("perturbation.link_mass_scale_std=-0.1", "perturbation.link_mass_scale_std must be a non-negative number"),
]


@pytest.mark.parametrize(("override", "words"), BAD)
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, override, words):
    out = tmp_path / "bad"
    status, stderr = run_here("run", out, "sim.duration=0.01", "sim.num_seeds=1", override)
    assert status == 2, stderr
    assert "Traceback" not in stderr
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and words in errors[0], stderr
    assert not out.exists()


@pytest.mark.parametrize(("overrides", "words"), [
    (["controller=super_twisting", "controller.k2=100"], "controller.k2 = 100 (entry 0) is outside the super-twisting "
                                                         "condition k2 > 308 for k1 = 50"),
    (["controller=super_twisting", "controller.perturbation_gain=30"], "controller.k1 = 50 (entry 0) is outside"),
    (["controller=slotine_li", "controller.gamma=[1,-1]"], "controller.gamma must be positive definite"),
    (["variant=baselines/lewis", "learning.output_rate=0"], "learning.output_rate must be a positive number"),
    (["variant=baselines/lewis", "controller.Kv=-1"], "gain Kv must be finite and non-negative"),
    (["controller=lewis", "learning=lewis", "network=sequential", "network.zero_last=false",
      "network.layers=[{_target_: torch.nn.Linear, _partial_: true, out_features: 3}, {_target_: torch.nn.Tanh}]"],
     "does not say which parameters are its output layer"),
])
def test_a_baselines_bad_gain_is_one_line_exit_2_and_nothing_written(tmp_path, overrides, words):
    out = tmp_path / "bad"
    status, stderr = run_here("run", out, "sim.duration=0.01", "sim.num_seeds=1", *overrides)
    assert status == 2 and "Traceback" not in stderr, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and words in errors[0], stderr
    assert not out.exists()


def test_a_network_option_without_a_schema_takes_only_its_factorys_parameters(tmp_path):
    """A group option with a _target_ and no schema (a user's, here the shipped sequential builder
    through +): its keys are the target's parameters."""
    status, stderr = run_here("run", tmp_path / "bad", "network=sequential", "+network.widht=3")
    assert status == 2 and "network.widht is read by nothing" in stderr, stderr


@pytest.mark.parametrize(("override", "words"), [
    ("controller=pd", "PDController (controller._target_=neurosmc.control.PDController) uses no network"),
    ("+controller.foo=1", "controller.foo is read by nothing"),
    ("compare=false", "reproduce.py runs the comparison (compare=true); experiments/run.py runs one configuration"),
])
def test_reproduce_refuses_what_it_would_not_run(tmp_path, override, words):
    """reproduce.py runs the configured neuro-SMC law, or refuses the override in one line."""
    out = tmp_path / "bad"
    status, stderr = run_here("reproduce", out, "sim.duration=0.01", "sim.num_seeds=1", override)
    assert status == 2 and words in stderr and stderr.count("\n") == 1, stderr
    assert not out.exists()


def test_tune_refuses_a_key_it_does_not_read(tmp_path):
    status, stderr = run_here("tune", tmp_path / "bad", "+trails=3")
    assert status == 2 and "trails is read by nothing: it is not an option of the schema TuneConfig" in stderr


@pytest.mark.parametrize("workers", ["0", "3"])
def test_tune_refuses_more_searches_than_trials_or_none(tmp_path, workers):
    status, stderr = run_here("tune", tmp_path / "bad", "trials=2", f"workers={workers}", "studies=[smc]")
    assert status == 2 and f"workers={workers}: from 1 to trials (2) searches at once" in stderr
    assert not (tmp_path / "bad" / "smc").exists()


def test_after_a_run_ctrl_c_no_longer_says_the_start_up_was_interrupted(tmp_path):
    """The start-up's handler is what a signal meets between a sweep's jobs and while its summary is
    written: once a run has been, it says that rather than 'nothing was run'."""
    startup = script("run")["startup"]
    startup.phase = startup.STARTING
    status, _ = run_here("run", tmp_path / "bad", "+nothing=1")  # refused before a run: still starting
    assert status == 2 and startup.phase == startup.STARTING
    with _process_kept():
        with script("run")["Interrupts"]():
            pass
    assert startup.phase == startup.AFTER_A_RUN and "nothing was run" not in startup.AFTER_A_RUN
    startup.phase = startup.STARTING
