"""The Hydra entry scripts end to end, at tiny size, into a temporary directory."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import oracle

from docs_tools.pages import code_blocks, section

pytestmark = pytest.mark.slow  # processes end to end: left out of make test-fast

ROOT = Path(__file__).resolve().parent.parent
TINY = ["sim.duration=0.02", "sim.num_seeds=3"]


def _run(script: str, out: Path, *overrides: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(ROOT / "experiments" / script), f"hydra.run.dir={out}", *overrides]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=out.parent)


def _check_stat(stat: dict, num_seeds: int, width: int | None):
    assert set(stat) == {"mean", "std", "ci95", "per_seed"}
    assert len(stat["per_seed"]) == num_seeds
    if width is None:
        assert isinstance(stat["mean"], float) and stat["mean"] > 0
    else:
        assert len(stat["mean"]) == width and all(x > 0 for x in stat["mean"])
        assert all(len(row) == width for row in stat["per_seed"])


def _check_run_metrics(doc: dict, num_seeds: int, joints: int = 3):
    assert doc["num_seeds"] == num_seeds and doc["diverged"] == 0
    _check_stat(doc["rms_joint_error"], num_seeds, joints)
    _check_stat(doc["rms_cartesian_error"], num_seeds, None)
    _check_stat(doc["max_cartesian_error"], num_seeds, None)
    _check_stat(doc["max_abs_torque"], num_seeds, joints)
    _check_stat(doc["chattering"], num_seeds, joints)
    assert doc["wall_time_s"] > 0
    assert doc["max_cartesian_error"]["mean"] >= doc["rms_cartesian_error"]["mean"]


@pytest.mark.parametrize("controller", ["smc", "nsmc"])
def test_run_writes_metrics(tmp_path, controller):
    out = tmp_path / controller
    proc = _run("run.py", out, f"controller={controller}", *TINY)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "metrics.json").read_text())
    _check_run_metrics(doc, 3)
    assert (out / "tracking.png").stat().st_size > 10_000
    assert (out / "compensation.png").exists() == (controller == "nsmc")
    info = json.loads((out / "run_info.json").read_text())
    assert info["config"]["sim"]["num_seeds"] == 3
    assert info["seeds"] == [0, 1, 2] and info["execution"] == doc["execution"]  # reproducibility metadata
    assert {"python", "torch", "numpy", "hydra-core", "pytorch-kinematics"} <= set(info["versions"])
    assert all(isinstance(v, str) for v in info["versions"].values())
    assert info["vector_width"]["float64"] >= 1 and info["vector_width"]["float32"] >= info["vector_width"]["float64"]
    assert len(info["git_commit"]) == 40 and isinstance(info["git_dirty"], bool)
    if controller == "smc":  # without randomness every seed is the same run
        assert doc["rms_joint_error"]["std"] == [0.0, 0.0, 0.0]
    else:  # each seed draws its own hidden map
        assert min(doc["rms_joint_error"]["std"]) > 0


def test_a_grid_runs_its_cells_in_one_batch_and_summarises_them(tmp_path):
    """grid= as the README writes it: one run of 4 cells x 3 seeds, every cell's metrics, the cell of
    each seed, a summary row per cell, a figure per key and each cell a session of TensorBoard's
    HParams dashboard (its swept values and final metrics; the figures with the first)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = tmp_path / "grid"
    proc = _run("run.py", out, *TINY, "grid={controller.Ks: [20, 100], learning.momentum: [0, 0.9]}")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["num_cells"] == 4 and doc["seeds_per_cell"] == 3
    assert doc["cell_of_seed"] == [0] * 3 + [1] * 3 + [2] * 3 + [3] * 3
    assert [c["values"] for c in doc["cells"]] == [{"controller.Ks": ks, "learning.momentum": m}
                                                   for ks in (20, 100) for m in (0, 0.9)]
    for cell in doc["cells"]:
        _check_run_metrics(cell, 3)
    summary = (out / "summary.csv").read_text().splitlines()
    assert len(summary) == 5 and summary[0].startswith("job,controller.Ks,learning.momentum,")
    assert summary[4].startswith("3,100,0.9,")
    assert (out / "sweep_controller.Ks.png").is_file() and (out / "sweep_learning.momentum.png").is_file()
    assert (out / "run_info.json").is_file()
    assert sorted(p.name for p in (out / "tensorboard").iterdir()) == ["cell0", "cell1", "cell2", "cell3"]
    for c, cell in enumerate(doc["cells"]):
        events = EventAccumulator(str(out / "tensorboard" / f"cell{c}"), size_guidance={"tensors": 0}).Reload()
        start = events.PluginTagToContent("hparams")["_hparams_/session_start_info"]
        assert b"controller.Ks" in start and b"learning.momentum" in start
        final = events.Scalars("final/rms_cartesian_error")[0].value
        assert final == pytest.approx(cell["rms_cartesian_error"]["mean"], rel=1e-6)
        assert ("figures/sweep_controller.Ks" in events.Tags()["images"]) == (c == 0)


def test_run_with_the_documented_overrides(tmp_path):
    out = tmp_path / "overrides"
    proc = _run("run.py", out, "controller=smc", "robot=three_link_point_masses", "controller.Ks=50",
                "robot.friction.k1=0.5", "robot.friction.k2=2", "sim.dt=0.002", "sim.plant_dt=0.001",
                "sim.duration=0.02", "sim.num_seeds=2", "seed=7", "figures=false")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "metrics.json").read_text())
    _check_run_metrics(doc, 2)
    cfg = json.loads((out / "run_info.json").read_text())["config"]
    assert cfg["controller"]["Ks"] == 50 and cfg["robot"]["model"]["path"] == "three_link_point_masses.urdf"


def test_reproduce_writes_tables_metrics_and_figures(tmp_path):
    out = tmp_path / "reproduce"
    proc = _run("reproduce.py", out, *TINY)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "metrics.json").read_text())
    assert set(doc) == {"smc", "nsmc", "paired", "paper"}
    _check_run_metrics(doc["smc"], 3)
    _check_run_metrics(doc["nsmc"], 3)
    assert doc["paper"]["table2_rms_joint_error_rad"]["smc"] == [4.9740e-04, 0.0048, 0.0046]
    tables = (out / "tables.md").read_text()
    assert "Table 1" in tables and "Table 2" in tables and tables in proc.stdout
    paired = (out / "paired.md").read_text()
    assert paired in proc.stdout and len(doc["paired"]) == 5 and all(r["seeds"] == 3 for r in doc["paired"])
    smc = doc["smc"]["rms_cartesian_error"]["per_seed"]
    nsmc = doc["nsmc"]["rms_cartesian_error"]["per_seed"]
    assert doc["paired"][0]["better_fraction"] == sum(b < a for a, b in zip(smc, nsmc, strict=True)) / 3
    for name in ("fig4_trajectory", "fig5_smc", "fig6_nsmc", "fig7_compensation", "paired"):
        assert (out / f"{name}.png").stat().st_size > 10_000
    # each half has its own TensorBoard run; the final scalars are that half's metrics
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    for half in ("smc", "nsmc"):
        acc = EventAccumulator(str(out / "tensorboard" / half))
        acc.Reload()
        scalars = set(acc.Tags()["scalars"])
        assert "tracking/cartesian_error/mean" in scalars and "control/tau/joint1/p95" in scalars
        assert ("network/q_n/joint1/mean" in scalars) == (half == "nsmc")
        final = acc.Scalars("final/rms_cartesian_error")[-1].value
        assert final == pytest.approx(doc[half]["rms_cartesian_error"]["mean"], rel=1e-6)
    images = {half: set(EventAccumulator(str(out / "tensorboard" / half)).Reload().Tags()["images"])
              for half in ("smc", "nsmc")}
    assert images == {"smc": {"figures/fig4_trajectory", "figures/fig5_smc"},
                      "nsmc": {"figures/fig6_nsmc", "figures/fig7_compensation"}}


@pytest.mark.parametrize(
    "override, words",
    [
        ("controller.Kx=1", "Key 'Kx' not in 'NeuroSlidingModeConfig'"),  # at composition: the schema says no
        ("robot.friction.k1=inf", "robot.friction.k1 must be a finite number, got inf"),  # after it, before the run
    ],
)
def test_bad_input_is_one_line_and_nonzero_exit(tmp_path, override, words):
    """Exit status 2, and no run directory left behind (nothing was written): two cases end to end,
    as processes (the others in process, tests/test_bad_input.py)."""
    out = tmp_path / "bad"
    proc = _run("run.py", out, "sim.duration=0.01", "sim.num_seeds=1", override)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and words in errors[0], proc.stderr
    assert not out.exists()


@pytest.mark.parametrize(
    "sweep, words",
    [
        (["controller=smc,nsmc", "controller.Kx=1"], "Key 'Kx' not in 'SlidingModeConfig'"),
        (["controller.Ks=20,50", "sim.num_seeds=1,x"], "'x' of type 'str' could not be converted to Integer"),
        (["hydra/launcher=joblib", "controller=smc,nsmcx"], "Could not find 'controller/nsmcx'"),
    ],
)
def test_bad_sweep_is_one_line_before_any_job_starts(tmp_path, sweep, words):
    """Every job of a multirun is composed first: one bad combination stops the sweep at once."""
    sweep_dir = tmp_path / "sweep"
    cmd = [sys.executable, str(ROOT / "experiments" / "run.py"), "--multirun", f"hydra.sweep.dir={sweep_dir}",
           "sim.duration=0.01", *sweep]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and words in errors[0], proc.stderr
    assert not sweep_dir.exists()


@pytest.mark.parametrize("launcher", ["submitit_slurm", "slurm"])
def test_slurm_launcher_without_slurm_is_one_line(tmp_path, launcher):
    env = {**os.environ, "PATH": str(Path(sys.executable).parent)}  # no srun on this PATH
    cmd = [sys.executable, str(ROOT / "experiments" / "run.py"), "--multirun", f"hydra/launcher={launcher}",
           f"hydra.sweep.dir={tmp_path / 'sweep'}", "controller=smc,nsmc"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()] and "no srun command" in proc.stderr


def test_float32_run(tmp_path):
    out = tmp_path / "f32"
    proc = _run("run.py", out, "sim.dtype=float32", *TINY, "figures=false")
    assert proc.returncode == 0, proc.stderr
    _check_run_metrics(json.loads((out / "metrics.json").read_text()), 3)


def test_every_seed_diverging_still_writes_metrics(tmp_path):
    """And exits with its own status, 3, after one line."""
    out = tmp_path / "diverged"
    proc = _run("run.py", out, "sim.divergence_velocity=1e-9", *TINY)
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "every seed diverged (3 of 3)" in errors[0], proc.stderr
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["diverged"] == doc["num_seeds"] == 3
    assert doc["rms_joint_error"]["per_seed"] == [None, None, None]
    assert doc["rms_joint_error"]["mean"] == [None, None, None]
    assert doc["diverged_at"] == [0, 0, 0]  # the sample each seed was caught at
    assert "diverged" in doc["nulls"]["rms_joint_error"]  # why the nulls


# the study files that are sweeps (hydra.sweeper.params): alone, one job of them (baselines the
# default run, stability_map a grid as tests/test_grid.py and the README's grid command run);
# tests/test_readme.py composes every job of each, grid included, and tests/test_sweeps.py runs
# the readings and tuning studies at tiny size
ONLY_A_SWEEP = {"architectures", "baselines", "chattering", "learning_rule", "readings", "sample_time",
                "sample_time_baselines", "stability_map", "panda_baselines", "panda_tuned"}


@pytest.mark.parametrize("experiment", sorted(p.stem for p in (ROOT / "configs" / "experiment").glob("*.yaml")
                                              if p.stem not in ONLY_A_SWEEP))
def test_every_experiment_file_runs(tmp_path, experiment):
    out = tmp_path / experiment
    real_arm = experiment in ("real_arm", "real_arm_windup")  # (its load step at 5 s: past a tiny run, and
    within = ["disturbance.step_time=0.01"] if real_arm else []  # refused as such)
    proc = _run("run.py", out, f"experiment={experiment}", *TINY, "figures=false", *within)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "metrics.json").read_text())
    for run in doc.get("cells", [doc]):  # a study's grid: each cell a run's metrics
        _check_run_metrics(run, 3, 7 if experiment == "panda_real" else 3)


@pytest.mark.parametrize("overrides", [["robot=panda"], ["robot=panda", "trajectory=joint_sinusoid",
                                                         "sim.backend=eager"]],
                         ids=["circle_fused", "joint_sinusoid_eager"])
def test_the_panda_runs_from_one_override(tmp_path, overrides):
    """robot=panda: its own start configuration; the slanted circle by damped least squares (the
    fused kernel of a 7-joint arm), or a joint sinusoid."""
    oracle("pinocchio")  # (the dev extra, which also brings example-robot-data)
    out = tmp_path / "panda"
    proc = _run("run.py", out, *overrides, *TINY, "figures=false")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["diverged"] == 0 and len(doc["rms_joint_error"]["mean"]) == 7
    assert doc["execution"]["path"] == ("eager" if "sim.backend=eager" in overrides else "fused")
    assert doc["rms_cartesian_error"]["mean"] < 0.01
    assert doc["stability_margin"]["mean"] is not None


@pytest.mark.parametrize("signum, fast, seeds, duration, status", [(signal.SIGTERM, "fused", 4096, 60, 143),
                                                                    (signal.SIGINT, "eager", 64, 6, 130)],
                         ids=["sigterm_fused", "sigint_eager"])  # the first progress line after 10%: seconds
def test_a_signal_stops_the_run_at_a_sample_boundary_and_keeps_its_metrics(tmp_path, signum, fast, seeds, duration,
                                                                           status):
    """A real process: the signal arrives mid-run; the run stops at the next sample boundary,
    writes the metrics of the samples done marked interrupted, says so in one line and exits with
    128 + the signal's number."""
    out = tmp_path / "signal"
    cmd = [sys.executable, str(ROOT / "experiments" / "run.py"), f"hydra.run.dir={out}", f"sim.duration={duration}",
           f"sim.num_seeds={seeds}", f"sim.backend={fast}", "figures=false", "logger=none"]  # tens of seconds
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    seen = _stderr_until(proc, "% (t=")  # the loop's first progress line: the loop runs
    time.sleep(1.0)
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=120)
    stderr = seen + stderr
    assert "RMS joint error" not in stdout + stderr  # no result line that reads like a finished run
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and f"stopped by {signal.Signals(signum).name} after" in errors[0], stderr
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["interrupted"] is True and 0 < doc["samples_done"] < duration * 1000
    assert doc["rms_joint_error"]["mean"] is not None and doc["diverged"] == 0


def _stderr_until(proc: subprocess.Popen, text: str) -> str:
    """What the process wrote on stderr up to the line holding ``text``."""
    seen = ""
    while text not in seen:
        line = proc.stderr.readline()
        assert line, seen
        seen += line
    return seen


def test_a_signal_before_the_loop_stops_the_run_at_once_and_leaves_nothing(tmp_path):
    """Ctrl-C while a long path's inverse kinematics is solved (seconds): the run stops within a
    second, says so in one line that no result precedes, and leaves no run directory."""
    out = tmp_path / "early"
    cmd = [sys.executable, str(ROOT / "experiments" / "run.py"), f"hydra.run.dir={out}", "sim.duration=300",
           "sim.num_seeds=2"]  # 300 000 samples: about ten seconds of inverse kinematics
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    seen = _stderr_until(proc, "solving the path's inverse kinematics")
    time.sleep(0.5)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert time.monotonic() - sent < 1.0
    assert proc.returncode == 130, seen + stderr
    assert stderr == "error: stopped by SIGINT before the run finished; nothing was written\n"
    assert "RMS" not in stdout + stderr and not out.exists()


def _check(tmp_path, *overrides, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "experiments" / "check.py"), *overrides], capture_output=True,
                          text=True, timeout=300, cwd=tmp_path, env={**os.environ, **(env or {})})


def test_check_says_whether_a_configuration_fuses_without_running_it(tmp_path):
    """fused (exit 0) or not and why (exit 1), in one line, writing nothing; bad input exit 2."""
    package = tmp_path / "user_layers"
    package.mkdir()
    (package / "__init__.py").write_text(
        "import torch\n\n\nclass Scaled(torch.nn.Module):\n    def forward(self, u):\n"
        "        return torch.special.erfcx(u) + torch.special.i1(u)\n")
    fused = _check(tmp_path, "controller=smc", *TINY)
    assert fused.returncode == 0, fused.stderr
    assert fused.stdout.startswith("fused: SlidingModeController (kernel ") and fused.stdout.count("\n") == 1
    layers = ("network.layers=[{_target_: torch.nn.Linear, _partial_: true, out_features: 3}, "
              "{_target_: user_layers.Scaled}]")
    refused = _check(tmp_path, "network=sequential", layers, *TINY, env={"PYTHONPATH": str(tmp_path)})
    assert refused.returncode == 1, refused.stderr
    line = refused.stdout.strip()
    assert line.startswith("not fused: ") and "\n" not in line
    assert "special_erfcx" in line and "special_i1" in line and "Sequential" in line
    bad = _check(tmp_path, "controller.Kx=3")
    assert bad.returncode == 2 and bad.stderr.startswith("error: ") and bad.stderr.count("\n") == 1
    # a controller with state: named with the verdict; one that keeps it in an attribute: refused, exit 2
    (tmp_path / "user_controllers.py").write_text(
        code_blocks("python", section("Components with state"))[0]
        + "\n\nclass Rebinds(SlidingModeController):\n    def __call__(self, e, ed, q_n=None):\n"
        "        self.z = e\n        return super().__call__(e, ed)\n")
    user = {"PYTHONPATH": str(tmp_path)}
    stateful = _check(tmp_path, "controller=smc", "controller._target_=user_controllers.IntegralSMC", *TINY, env=user)
    assert stateful.returncode == 0, stateful.stderr
    assert stateful.stdout.startswith("fused: IntegralSMC (kernel ")
    assert stateful.stdout.rstrip().endswith("; state: controller.integral (3,)")
    rebinds = _check(tmp_path, "controller=smc", "controller._target_=user_controllers.Rebinds", *TINY, env=user)
    assert rebinds.returncode == 2 and rebinds.stderr.count("\n") == 1
    assert rebinds.stderr.startswith("error: Rebinds rebinds its tensor attribute z when it is called")
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "__pycache__") == [
        "user_controllers.py", "user_layers"]  # no run directory, no file


def test_a_run_that_loses_seeds_says_so_beside_its_errors(tmp_path):
    """SMC at Ks = 20 loses the track on joint 2 without diverging: the run says how many seeds and
    from when, on stderr and in its summary line, and metrics.json carries the fractions."""
    out = tmp_path / "lost"
    proc = _run("run.py", out, "controller=smc", "controller.Ks=20", "sim.duration=1.5", "sim.num_seeds=2",
                "figures=false", "logger=none")
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if line.startswith("warning:")]
    assert warnings == ["warning: 2 of 2 seeds went off track (the first at t = 1 s)"], proc.stderr
    assert "diverged 0/2, on track 0/2" in proc.stdout + proc.stderr  # the run's summary line (Hydra's log)
    track = json.loads((out / "metrics.json").read_text())["track"]
    assert track["on_track_fraction"] == 0.0 and track["diverged_fraction"] == 0.0 and track["off_track"] == 2


def _user_network(tmp_path: Path, target: str) -> tuple[dict, list[str]]:
    """USER_NETWORKS as the package user_nets, and network=user a config of theirs naming ``target``
    (on Hydra's search path): the environment and the overrides."""
    (tmp_path / "user_nets").mkdir()
    (tmp_path / "user_nets" / "__init__.py").write_text(USER_NETWORKS)
    (tmp_path / "configs" / "network").mkdir(parents=True)
    (tmp_path / "configs" / "network" / "user.yaml").write_text(f"_target_: {target}\n_partial_: true\n")
    return {**os.environ, "PYTHONPATH": str(tmp_path)}, [f"hydra.searchpath=[file://{tmp_path / 'configs'}]",
                                                         "network=user"]


USER_NETWORKS = '''
import torch


class Batched(torch.nn.Module):  # the batched form this protocol replaced: it takes seeds
    def __init__(self, seeds, n_inputs, n_outputs, dtype, device):
        super().__init__()
        self.out = torch.nn.Parameter(torch.zeros(len(seeds), n_inputs, n_outputs, dtype=dtype))

    def forward(self, u):
        return torch.einsum("bi,bio->bo", u, self.out)


class Crashing(torch.nn.Module):
    def __init__(self, n_inputs, n_outputs):
        super().__init__()
        self.w = torch.nn.Parameter(torch.zeros(n_outputs, n_inputs))

    def forward(self, u):
        return self.weights @ u  # a typo: the parameter is w


class Plain(torch.nn.Module):
    def __init__(self, n_inputs, n_outputs):
        super().__init__()
        self.w = torch.nn.Parameter(torch.zeros(n_outputs, n_inputs))

    def forward(self, u):
        return self.w @ u


def forwarding(**kwargs):  # passes on whatever it is given
    return Plain(**kwargs)


def no_outputs(n_inputs):
    return Plain(n_inputs, 3)
'''


@pytest.mark.parametrize("target, status, words", [
    ("user_nets.Batched", 2, "takes `seeds`: a network is one seed's ordinary module"),
    ("user_nets.Crashing", 1, "AttributeError: 'Crashing' object has no attribute 'weights' (raised at "),
    ("user_nets.no_outputs", 2, "does not take `n_outputs`, which the loop passes"),
], ids=["batched_form", "crash_in_user_code", "missing_argument"])
def test_a_refused_or_crashed_run_is_one_line_and_leaves_no_directory(tmp_path, target, status, words):
    env, overrides = _user_network(tmp_path, target)
    out = tmp_path / "refused"
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "run.py"), f"hydra.run.dir={out}", *overrides,
                           *TINY], capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    assert proc.returncode == status, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("error: ") and words in proc.stderr, proc.stderr
    assert not out.exists()  # not .hydra/, run.log or an event file either


def test_a_factory_of_kwargs_is_given_only_what_the_protocol_names(tmp_path):
    """input_range goes only to a factory that names it: a **kwargs one passing everything on to
    a class without it runs (it was a 31-line traceback)."""
    env, overrides = _user_network(tmp_path, "user_nets.forwarding")
    out = tmp_path / "kwargs"
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "run.py"), f"hydra.run.dir={out}", *overrides,
                           *TINY, "figures=false"], capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "metrics.json").read_text())["network"]["architecture"] == "Plain"


def test_ctrl_c_while_starting_up_is_one_line_and_leaves_nothing(tmp_path):
    out = tmp_path / "startup"
    proc = subprocess.Popen([sys.executable, str(ROOT / "experiments" / "run.py"), f"hydra.run.dir={out}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    time.sleep(0.8)  # importing torch and Hydra
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert stderr == "error: interrupted while starting up; nothing was run\n"
    assert not out.exists()


def test_an_interrupted_run_exits_without_drawing_its_figures(tmp_path):
    """The figures are what made Ctrl-C take seconds: a stopped run writes its metrics and exits."""
    out = tmp_path / "stopped"
    proc = subprocess.Popen([sys.executable, str(ROOT / "experiments" / "run.py"), f"hydra.run.dir={out}",
                             "sim.duration=30", "sim.num_seeds=512", "logger=none"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    seen = _stderr_until(proc, "% (t=")  # the loop's first progress line
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, seen + stderr
    assert json.loads((out / "metrics.json").read_text())["interrupted"] is True
    assert not (out / "tracking.png").exists() and not (out / "compensation.png").exists()


def test_help_lists_what_a_user_can_choose(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "run.py"), "--help"], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "_schema" not in proc.stdout
    assert ("controller: computed_torque, dob_smc, integral_smc, lewis, model_smc, nsmc, pd, pd_gravity, slotine_li, "
            "smc, super_twisting, tde, torque_nn") in proc.stdout
    assert "\nvariant/learning_rule: lyapunov, momentum\n" in proc.stdout  # a group's folders, each on its line
    from neurosmc.config_schema import RunConfig

    groups = {"robot", "trajectory", "controller", "network", "learning", "sim", "logger"}
    top_level = [f.name for f in __import__("dataclasses").fields(RunConfig) if f.name not in groups]
    for key in top_level:  # every top-level option is explained (and in the README, tests/test_readme.py)
        assert f"\n{key}=" in proc.stdout or f"\n{key}." in proc.stdout, key


def test_debug_configs_a_short_run_and_a_dry_one(tmp_path):
    out = tmp_path / "dry"
    dry = _run("run.py", out, "debug=dry", "controller=smc")
    assert dry.returncode == 0, dry.stderr
    assert "_target_: neurosmc.control.SlidingModeController" in dry.stdout and "hydra:" not in dry.stdout
    assert not out.exists()  # nothing written
    fast = tmp_path / "fast"
    proc = _run("run.py", fast, "debug=fast", "logger=none", "figures=false")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((fast / "metrics.json").read_text())
    assert doc["num_seeds"] == 2
    assert json.loads((fast / "run_info.json").read_text())["config"]["sim"]["duration"] == 1.0
