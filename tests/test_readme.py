"""The documentation runs as printed (the README and the pages of docs/): the worked example of a
new network on the fused kernel, as a module and a YAML file of the user's own, through run.py and
Hydra's search path, and from Python; every command composes; every single run tracks."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from docs_tools import pages as docs_pages
from neurosmc.run.config_keys import check_keys

pytestmark = pytest.mark.slow  # processes end to end: left out of make test-fast

ROOT = docs_pages.ROOT
EXAMPLE = "A new network, from the user's own code"  # the worked example's section


def _blocks(language: str) -> list[str]:
    return docs_pages.code_blocks(language, docs_pages.section(EXAMPLE))


def test_a_network_from_the_users_own_package_runs_through_run_py_fused(tmp_path):
    module, _ = _blocks("python")
    (config,) = _blocks("yaml")
    command, _ = _blocks("bash")
    assert "hydra.searchpath=[file:///path/to/my/code/my_configs]" in command and "network=fourier" in command
    package = tmp_path / "my_networks"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "fourier.py").write_text(module)
    (tmp_path / "my_configs" / "network").mkdir(parents=True)
    (tmp_path / "my_configs" / "network" / "fourier.yaml").write_text(config)
    out = tmp_path / "run"
    arguments = command.replace("\\\n", " ").split("experiments/run.py", 1)[1].split()
    arguments = [a.strip("'").replace("/path/to/my/code", str(tmp_path)) for a in arguments]
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "run.py"), *arguments, f"hydra.run.dir={out}",
                           "sim.num_seeds=8", "logger=none", "figures=false"],  # the default 10 s
                          capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["execution"]["path"] == "fused"
    assert metrics["diverged"] == 0 and metrics["rms_cartesian_error"]["mean"] < 0.01  # it tracks, the whole run
    assert metrics["network"] == {"architecture": "FourierFeatures", "learned_parameters": 99}  # 32 × 3 + 3


def _user_package(tmp_path) -> Path:
    """The documentation's module as the user's package my_networks.fourier, under tmp_path."""
    package = tmp_path / "my_networks"
    package.mkdir(exist_ok=True)
    (package / "__init__.py").write_text("")
    (package / "fourier.py").write_text(_blocks("python")[0])
    return tmp_path


def test_the_worked_example_from_python_runs_fused(tmp_path, monkeypatch):
    """The second block, on its own as printed (its imports its own), with the user's package on the path."""
    blocks = _blocks("python")
    assert len(blocks) == 2 and "class FourierFeatures(nn.Module)" in blocks[0]
    monkeypatch.syspath_prepend(str(_user_package(tmp_path)))
    namespace: dict = {}
    with contextlib.redirect_stdout(io.StringIO()) as printed:
        exec(compile(blocks[1], EXAMPLE, "exec"), namespace)  # noqa: S102 - the documentation's own code
    out = namespace["report"].slices[0]
    assert out.metrics["execution"]["path"] == "fused" and len(namespace["spec"].seeds) == 64
    assert "'path': 'fused'" in printed.getvalue()
    assert out.metrics["diverged"] == 0 and out.metrics["rms_cartesian_error"]["mean"] < 0.05
    assert out.metrics["network"] == {"architecture": "FourierFeatures", "learned_parameters": 16 * 3 + 3}


def test_the_sequential_command_runs_fused(tmp_path):
    """The documentation's network=sequential command, its layers as printed."""
    _, command = _blocks("bash")
    arguments = " ".join(command.replace("\\\n", " ").split("experiments/run.py", 1)[1].split())
    assert arguments.startswith("network=sequential '") and arguments.endswith("'")
    layers = arguments.split("'")[1]
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "run.py"), "network=sequential", layers,
                           f"hydra.run.dir={out}", "sim.num_seeds=4", "sim.duration=0.2", "logger=none",
                           "figures=false"], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["execution"]["path"] == "fused" and metrics["diverged"] == 0
    assert metrics["network"] == {"architecture": "Sequential", "learned_parameters": 9 * 12 + 12 + 2 * 12 + 12 * 3 + 3}


def _section(title: str) -> str:
    return docs_pages.section(title)


def test_the_tensorboard_tags_are_those_a_run_writes_and_the_csv_holds_the_same_scalars(tmp_path):
    """The documentation's list is the one generated from the tag table, and it names exactly the scalars
    a run's event file holds (<j> and <b> for the joints and seeds); logger.csv=true writes the
    same scalars, the same values, to scalars.csv."""
    import csv

    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from neurosmc.loggers.tags import tags_markdown

    section = _section("TensorBoard")
    listed = section.split("<!-- tags -->\n", 1)[1].split("\n<!-- /tags -->", 1)[0]
    assert listed == tags_markdown()
    documented = set()
    for pattern in re.findall(r"^- `([^`]+)`", listed, re.M):
        stem, _, suffixes = pattern.partition("/{")
        documented |= {f"{stem}/{s}" for s in suffixes.rstrip("}").split(",")} if suffixes else {stem}
    finals = set(re.findall(r"`(final/[^`]+)`", section))
    out = tmp_path / "logged"
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "run.py"), f"hydra.run.dir={out}",
                           "sim.duration=1.02", "sim.num_seeds=4", "figures=false", "logger.csv=true",  # past settling
                           "logger.seeds_shown=[0]"], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    events = EventAccumulator(str(out))
    events.Reload()
    served = set(events.Tags()["scalars"])

    def generic(tag: str) -> str:
        return re.sub(r"seed\d+$", "seed<b>", re.sub(r"joint\d+", "joint<j>", tag))

    assert {generic(t) for t in served} == documented | finals  # neuro-SMC with learning and the monitors: all
    with open(out / "scalars.csv") as handle:
        rows = list(csv.DictReader(handle))
    per_sample = sorted(t for t in served if not t.startswith("final/"))
    assert list(rows[0])[0] == "step" and sorted(list(rows[0])[1:]) == per_sample
    for tag in ("tracking/cartesian_error/mean", "control/tau/joint2/p95", "network/q_n/joint3/seed0"):
        import numpy as np

        logged = {e.step: np.float32(e.value) for e in events.Scalars(tag)}
        assert {int(r["step"]): np.float32(r[tag]) for r in rows} == logged  # float32 in both: the same values


def test_every_top_level_option_is_in_the_readme_table():
    import dataclasses

    from neurosmc.config_schema import RunConfig

    table = _section("A single configuration").split("| option | default | what it does |", 1)[1].split("\n\n", 1)[0]
    named = set(re.findall(r"^\| `([a-z_]+)", table, re.M)) | set(re.findall(r"`([a-z_]+)\.\*`", table))
    groups = {"robot", "trajectory", "controller", "network", "learning", "sim", "logger"}
    assert {f.name for f in dataclasses.fields(RunConfig)} - groups <= named
    assert {"debug", "experiment"} <= named  # the two defaults-list choices besides the groups


def test_every_command_in_the_readme_composes():
    """Every run.py and reproduce.py command printed in the documentation (each job of a --multirun)
    composes with Hydra as printed: its options exist and its values have their types."""
    from hydra import compose, initialize_config_dir

    from neurosmc.run import config as RC

    commands = []
    for block in docs_pages.code_blocks("bash"):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("  #", 1)[0].strip()
            if "experiments/run.py" in line or "experiments/reproduce.py" in line:
                commands.append(line)
    assert len(commands) >= 8
    import shlex

    composed: set[tuple[str, ...]] = set()
    with initialize_config_dir(config_dir=str(RC.CONFIG_DIR), version_base="1.3"):
        for command in commands:
            words = shlex.split(command)
            script = next(w for w in words if w.startswith("experiments/"))
            arguments = words[words.index(script) + 1:]
            if any("searchpath" in a for a in arguments):
                continue  # the user's own config directory: tests/test_readme.py runs that one above
            multirun = "--multirun" in arguments
            overrides = [a for a in arguments if a != "--multirun"]
            jobs = RC.multirun_jobs(overrides) if multirun else [overrides]
            assert jobs, command
            for job in jobs:
                if (script, *job) in composed:  # the same job printed twice (the tour and its page)
                    continue
                composed.add((script, *job))
                cfg = compose(config_name=Path(script).stem, overrides=job, return_hydra_config=True)
                RC.check_finite(cfg)
                check_keys(cfg)  # every key of it one something reads
                study = cfg.hydra.sweeper.get("params") if multirun else None  # a study file's own sweep
                if not study:
                    continue
                # each value of a study's sweep in one job at least (all its jobs where 12 or fewer)
                for study_job in RC.multirun_jobs([f"{k}={v}" for k, v in study.items()], limit=12):
                    study_cfg = compose(config_name=Path(script).stem, overrides=[*job, *study_job],
                                        return_hydra_config=True)
                    RC.check_finite(study_cfg)
                    check_keys(study_cfg)
                    RC.grid_of(study_cfg)  # its grid's keys are numbers of that job's components


def test_make_test_fast_leaves_out_the_slow_tests():
    """The edit-test loop's subset: the tests marked slow (processes end to end) are left out."""
    makefile = (ROOT / "Makefile").read_text()
    assert 'test-fast: $(VENV)/.installed\n\t$(PY) -m pytest -n $(JOBS) -m "not slow" $(ARGS)' in makefile
    proc = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-m", "not slow",
                           "tests/test_entry_points.py", "tests/test_track.py"], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)
    collected = [line for line in proc.stdout.splitlines() if "::" in line]
    assert collected and all(line.startswith("tests/test_track.py::") for line in collected), proc.stdout


LOSES_SEEDS = "# a study: some cells lose seeds"  # the documentation's mark on a command that reports lost seeds


def _plain_run_commands() -> list[tuple[list[str], bool]]:
    """The documentation's single run.py commands (no sweep, no user directory), as argument lists, each
    with whether the documentation marks it as losing seeds by design (:data:`LOSES_SEEDS`)."""
    import shlex

    commands = []
    for block in docs_pages.code_blocks("bash"):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line.split("  #", 1)[0])
            sweep_or_user_dir = "--multirun" in words or any("searchpath" in w for w in words)
            if "experiments/run.py" in words and not sweep_or_user_dir:
                arguments = (words[words.index("experiments/run.py") + 1:], LOSES_SEEDS in line)
                if arguments not in commands:
                    commands.append(arguments)
    return commands


@pytest.mark.parametrize("arguments, loses_seeds", _plain_run_commands(), ids=lambda a: " ".join(a)[:60]
                         if isinstance(a, list) else str(a))
def test_the_readme_runs_track_over_their_whole_duration(tmp_path, arguments, loses_seeds):
    """Each single run the documentation prints, as printed (into a temporary directory, without the
    dashboards and figures): it finishes and keeps every seed on track, and says nothing about
    lost seeds; one the documentation marks as losing seeds says so, a line per cell that lost some."""
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "run.py"), *arguments, f"hydra.run.dir={out}",
                           "logger=none", "figures=false"], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["execution"]["path"] == "fused"
    runs = metrics.get("cells", [metrics])  # a grid's cells, each a run's metrics
    lost = [run for run in runs if run["track"]["on_track_fraction"] != 1.0]
    warnings = [line for line in proc.stderr.splitlines() if line.startswith("warning:")]
    assert len(warnings) == len(lost), proc.stderr
    assert bool(lost) == loses_seeds, proc.stderr
