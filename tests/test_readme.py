"""The README's worked example of a new network runs as printed, on the fused kernel: as a module
and a YAML file of the user's own, through run.py and Hydra's search path, and from Python."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"
ROOT = README.parent


def _blocks(language: str) -> list[str]:
    section = README.read_text().split("### A new network, from the user's own code", 1)[1].split("\n### ", 1)[0]
    return re.findall(rf"```{language}\n(.*?)```", section, re.S)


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
    """The README's module as the user's package my_networks.fourier, under tmp_path."""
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
        exec(compile(blocks[1], str(README), "exec"), namespace)  # noqa: S102 - the README's own code
    out = namespace["out"]
    assert out.metrics["execution"]["path"] == "fused"
    assert "'path': 'fused'" in printed.getvalue()
    assert out.metrics["diverged"] == 0 and out.metrics["rms_cartesian_error"]["mean"] < 0.05
    assert out.metrics["network"] == {"architecture": "FourierFeatures", "learned_parameters": 16 * 3 + 3}


def test_the_sequential_command_runs_fused(tmp_path):
    """The README's network=sequential command, its layers as printed."""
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
    assert metrics["network"] == {"architecture": "Sequential", "learned_parameters": 9 * 32 + 32 + 2 * 32 + 32 * 3 + 3}
