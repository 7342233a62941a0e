"""The run as a value (neurosmc.run): the documentation's notebook example runs as printed, a spec
built in code equals the config's, and the library runs what run.py runs, number for number."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from docs_tools import pages as docs_pages
from neurosmc.run import ConfigError, from_overrides, run

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = "The paper's comparison in a notebook"
IN_CODE = "Built in code"
TIMES = ("wall_time_s", "build_s", "kernel")  # what differs between two runs of the same numbers


def _exec(title: str, cwd: Path, monkeypatch) -> tuple[dict, str]:
    """The section's one Python block, run as printed in ``cwd``: its namespace and what it printed."""
    blocks = docs_pages.code_blocks("python", docs_pages.section(title))
    assert len(blocks) == 1, title
    monkeypatch.chdir(cwd)
    namespace: dict = {}
    with contextlib.redirect_stdout(io.StringIO()) as printed:
        exec(compile(blocks[0], title, "exec"), namespace)  # noqa: S102 - the documentation's own code
    return namespace, printed.getvalue()


def _numbers(document):
    """A metrics document less the times that differ between runs of the same numbers."""
    if isinstance(document, dict):
        return {k: _numbers(v) for k, v in document.items() if k not in TIMES}
    if isinstance(document, list):
        return [_numbers(v) for v in document]
    return document


@pytest.fixture(scope="module")
def notebook(tmp_path_factory):
    directory, monkeypatch = tmp_path_factory.mktemp("notebook"), pytest.MonkeyPatch()
    try:
        yield directory, *_exec(NOTEBOOK, directory, monkeypatch)
    finally:
        monkeypatch.undo()


def test_the_notebook_example_runs_as_printed_and_saves_what_reproduce_writes(notebook):
    directory, namespace, printed = notebook
    report = namespace["report"]
    assert [part.label for part in report.slices] == ["smc", "nsmc"] and len(namespace["spec"].seeds) == 8
    assert "Table 1" in printed and "Paired: neuro-SMC against SMC" in printed
    ratio = float(printed.strip().rsplit(" ", 1)[-1])
    assert 0 < ratio < 1  # neuro-SMC tracks better than SMC on these seeds, as the paper says
    out = directory / "outputs" / "notebook"
    for name in ("metrics.json", "run_info.json", "tables.md", "paired.md", "paired.csv", "paired.png",
                 "fig4_trajectory.png", "fig5_smc.png", "fig6_nsmc.png", "fig7_compensation.png", "arm.gif"):
        assert (out / name).is_file(), name
    saved = json.loads((out / "metrics.json").read_text())
    assert saved == json.loads(json.dumps(report.document()))
    assert set(saved) == {"smc", "nsmc", "paired", "paper"} and saved["nsmc"]["num_seeds"] == 8
    info = json.loads((out / "run_info.json").read_text())
    assert info["config"]["compare"] is True and info["config"]["sim"]["num_seeds"] == 8 and info["seeds"] == list(
        range(8))
    assert (out / "run_info.json").stat().st_mtime_ns >= (out / "fig7_compensation.png").stat().st_mtime_ns


def test_a_spec_built_in_code_equals_the_configs(notebook, tmp_path, monkeypatch):
    """The classes' defaults are the configs' defaults: the comparison built from them gives the
    config's numbers (the reference solved the same way, the same seeds and gains)."""
    _, from_config, _ = notebook
    namespace, printed = _exec(IN_CODE, tmp_path, monkeypatch)
    ours, theirs = namespace["report"], from_config["report"]
    assert float(printed) == pytest.approx(theirs["nsmc"].metrics["rms_cartesian_error"]["mean"], rel=1e-12)
    for half in ("smc", "nsmc"):
        a, b = ours[half].metrics, theirs[half].metrics
        assert torch.tensor(a["rms_joint_error"]["per_seed"]).allclose(torch.tensor(b["rms_joint_error"]["per_seed"]),
                                                                       rtol=1e-12, atol=0)
        assert a["diverged"] == b["diverged"] == 0


@pytest.mark.slow
def test_the_library_runs_what_run_py_runs(tmp_path):
    """run(from_overrides(X)) gives the metrics.json `python experiments/run.py X` writes, and
    saves the same files."""
    overrides = ["controller=smc", "sim.num_seeds=2", "sim.duration=0.2", "logger=none"]
    script = subprocess.run([sys.executable, "experiments/run.py", *overrides, f"hydra.run.dir={tmp_path / 'cli'}"],
                            cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert script.returncode == 0, script.stderr
    report = run(from_overrides(overrides), tmp_path / "lib", progress=False)
    cli = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    assert _numbers(cli) == _numbers(json.loads(json.dumps(report.document())))
    written = {p.name for p in (tmp_path / "cli").iterdir()} - {"run.log", ".hydra"}  # (Hydra's own files)
    assert {p.name for p in (tmp_path / "lib").iterdir()} == written


def test_from_overrides_refuses_what_the_scripts_refuse_in_one_line():
    with pytest.raises(ConfigError, match=r"^sim\.delay is read by nothing"):
        from_overrides(["+sim.delay=0.001"])
    with pytest.raises(ConfigError, match="sim.num_threads must be auto or a positive integer"):
        from_overrides(["sim.num_threads=0"])
    with pytest.raises(ConfigError, match="uses no network"):  # the comparison needs a network's law
        from_overrides(["controller=smc"], config_name="reproduce")
    for override, words in (("controller=nope", "Could not find 'controller/nope'"), ("sim.dt=abc", "sim.dt")):
        with pytest.raises(ConfigError, match=words) as refusal:  # Hydra's own refusals, one line too
            from_overrides([override])
        assert "\n" not in str(refusal.value)


def test_building_a_spec_leaves_torchs_threads_alone():
    before = torch.get_num_threads()
    torch.set_num_threads(max(1, before - 1) if before > 1 else 2)
    try:
        chosen = torch.get_num_threads()
        from_overrides(["sim.num_seeds=1", "sim.duration=0.01", "sim.num_threads=1"])
        assert torch.get_num_threads() == chosen
    finally:
        torch.set_num_threads(before)


def test_a_stopped_run_reports_it_and_saves_its_metrics_without_figures(tmp_path):
    spec = from_overrides(["controller=smc", "sim.num_seeds=2", "sim.duration=0.2", "logger=none"])
    asked = []

    def stop() -> bool:  # True from the fifth sample boundary on
        asked.append(1)
        return len(asked) > 4

    report = run(spec.replace(settings=dataclasses.replace(spec.settings, backend="eager")), tmp_path, stop=stop,
                 progress=False)
    assert report.interrupted and 0 < report.document()["samples_done"] < spec.settings.num_samples
    assert json.loads((tmp_path / "metrics.json").read_text())["interrupted"] is True
    assert not list(tmp_path.glob("*.png")) and (tmp_path / "run_info.json").is_file()


def test_a_grid_reports_a_slice_per_cell_each_a_run_of_its_own():
    spec = from_overrides(["controller=smc", "sim.num_seeds=2", "sim.duration=0.2", "logger=none",
                           "grid={controller.Ks: [50, 100]}"])
    assert len(spec.batch_seeds()) == 4 and spec.controller.Ks.shape == (4, 1)
    report = run(spec, progress=False)
    assert [(part.label, dict(part.values)) for part in report.slices] == [
        ("cell0", {"controller.Ks": 50}), ("cell1", {"controller.Ks": 100})]
    alone = run(from_overrides(["controller=smc", "sim.num_seeds=2", "sim.duration=0.2", "logger=none",
                                "controller.Ks=50"]), progress=False)
    assert torch.tensor(report.slices[0].metrics["rms_joint_error"]["per_seed"]).allclose(
        torch.tensor(alone.slices[0].metrics["rms_joint_error"]["per_seed"]), rtol=1e-12, atol=0)
    assert report.slices[1].recording is None and report.document()["num_cells"] == 2
    with pytest.raises(ValueError, match="a grid's components hold a number per seed"):
        spec.replace(seeds=range(3))


def test_a_changed_spec_records_no_config_it_no_longer_is():
    spec = from_overrides(["controller=smc", "sim.num_seeds=2", "sim.duration=0.01"])
    assert spec.config["sim"]["num_seeds"] == 2
    assert spec.replace(seeds=range(3)).config is None and spec.replace(reference=spec.reference).config is not None
    per_seed = spec.replace(perturbation={"payload_mass_max": torch.tensor([0.5, 1.0])})  # one amount per seed
    assert run(per_seed, progress=False).slices[0].metrics["num_seeds"] == 2
