"""resume=true: a re-run of an interrupted or partly failed sweep continues its newest sweep
directory, skips the complete jobs and runs the others again; the summary covers every job.
The sweeps run as real processes; the file logic is also checked on its own."""

from __future__ import annotations

import csv
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from neurosmc.resume import PREVIOUS_ATTEMPT, latest_sweep, run_state, set_aside

pytestmark = pytest.mark.slow  # processes end to end: left out of make test-fast

ROOT = Path(__file__).resolve().parent.parent
CONFIG = {"seed": 0, "sim": {"duration": 1.0, "num_seeds": 2}, "resume": False}


def _sweep_record(root: Path, name: str, task: list[str], config_name: str = "run") -> Path:
    directory = root / name
    directory.mkdir(parents=True)
    lines = ["hydra:", "  job:", f"    config_name: {config_name}", "  overrides:", "    task:"]
    lines += [f"    - {item}" for item in task]
    (directory / "multirun.yaml").write_text("\n".join(lines) + "\n")
    return directory


def _complete_run(directory: Path, config: dict = CONFIG, **metrics) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "metrics.json").write_text(json.dumps({"num_seeds": 2, **metrics}))
    (directory / "run_info.json").write_text(json.dumps({"config": config}))
    return directory


def test_the_last_sweep_of_the_same_command_is_found(tmp_path):
    task = ["controller.lam=5,10", "sim.duration=0.5", "controller.Kc=${controller.lam}"]
    _sweep_record(tmp_path, "2026-01-01_10-00-00", task)
    time.sleep(0.01)
    last = _sweep_record(tmp_path, "2026-01-02_10-00-00", [*task, "resume=true"])  # an earlier resume of it
    time.sleep(0.01)
    _sweep_record(tmp_path, "2026-01-03_10-00-00", ["controller.lam=5,10"])  # another command
    _sweep_record(tmp_path, "2026-01-04_10-00-00", task, config_name="reproduce")  # another script
    (tmp_path / "2026-01-05_10-00-00").mkdir()  # not a sweep (no multirun.yaml)
    assert latest_sweep(tmp_path, "run", [*task, "resume=true"]) == last
    assert latest_sweep(tmp_path, "run", task) == last
    assert latest_sweep(tmp_path, "run", task[1:]) is None
    assert latest_sweep(tmp_path, "run", [task[1], task[0], task[2]]) is None  # order matters (job numbers)
    assert latest_sweep(tmp_path / "absent", "run", task) is None
    time.sleep(0.01)
    hand_named = _sweep_record(tmp_path, "a_name", task)  # the one written last, whatever its name
    assert latest_sweep(tmp_path, "run", task) == hand_named


def test_a_run_directory_is_complete_only_with_whole_uninterrupted_results_of_the_same_config(tmp_path):
    assert run_state(_complete_run(tmp_path / "ok"), CONFIG).complete
    assert run_state(tmp_path / "ok", {**CONFIG, "resume": True}).complete  # the resume key aside
    changed = run_state(tmp_path / "ok", {**CONFIG, "seed": 1})
    assert not changed.complete and "config differs (seed)" in changed.reason
    interrupted = run_state(_complete_run(tmp_path / "cut", interrupted=True, samples_done=12), CONFIG)
    assert not interrupted.complete and interrupted.reason == "interrupted after 12 samples"
    half = run_state(_complete_run(tmp_path / "half", smc={"interrupted": True}), CONFIG)  # a comparison's half
    assert not half.complete and half.reason.startswith("interrupted")
    (tmp_path / "failed").mkdir()
    (tmp_path / "failed" / "error.txt").write_text("gain Ks must be finite\n")
    assert run_state(tmp_path / "failed", CONFIG).reason == "failed before: gain Ks must be finite"
    unfinished = _complete_run(tmp_path / "unfinished")
    (unfinished / "run_info.json").unlink()  # the run's last file: the figures were being drawn
    assert not run_state(unfinished, CONFIG).complete
    torn = _complete_run(tmp_path / "torn")
    (torn / "metrics.json").write_text('{"num_seeds": ')
    assert not run_state(torn, CONFIG).complete
    assert run_state(tmp_path / "missing", CONFIG).reason == "no metrics.json"


def test_an_earlier_attempt_is_set_aside_and_nothing_else_is_touched(tmp_path):
    job = _complete_run(tmp_path / "job", interrupted=True)
    (job / ".hydra").mkdir()
    (job / ".hydra" / "config.yaml").write_text("seed: 0\n")
    (job / "run.log").write_text("first attempt\n")
    (job / "notes.txt").write_text("mine\n")  # not a run's output
    (job / "tracking.png").write_bytes(b"png")
    (job / "events.out.tfevents.1.host").write_bytes(b"tb")
    (job / PREVIOUS_ATTEMPT).mkdir()
    (job / PREVIOUS_ATTEMPT / "metrics.json").write_text("{}")  # an older attempt: replaced
    assert set_aside(job) == ["events.out.tfevents.1.host", "metrics.json", "run_info.json", "tracking.png"]
    assert sorted(p.name for p in job.iterdir()) == [".hydra", "notes.txt", PREVIOUS_ATTEMPT, "run.log"]
    assert sorted(p.name for p in (job / PREVIOUS_ATTEMPT).iterdir()) == [
        "events.out.tfevents.1.host", "metrics.json", "run_info.json", "tracking.png"]
    assert json.loads((job / PREVIOUS_ATTEMPT / "metrics.json").read_text())["interrupted"] is True
    assert set_aside(job) == []  # nothing left to move: the previous attempt stays


def test_the_file_a_killed_attempt_was_writing_is_removed_when_it_is_run_again(tmp_path):
    """SIGKILL inside files.replacing leaves its hidden temporary file (never a torn metrics.json):
    the next attempt removes it; a user's hidden file of another name stays."""
    from neurosmc.files import replacing

    job = _complete_run(tmp_path / "job")
    with pytest.raises(KeyboardInterrupt), replacing(job / "metrics.json") as tmp:  # (removed when it raises)
        tmp.write_text('{"num_')
        stale = tmp.with_name(tmp.name.replace(".tmp", "1.tmp"))  # another process's, killed: left behind
        stale.write_text('{"num_')
        raise KeyboardInterrupt
    (job / ".notes").write_text("mine\n")
    assert stale.is_file() and json.loads((job / "metrics.json").read_text())["num_seeds"]
    set_aside(job)
    assert not stale.exists() and (job / ".notes").is_file()


def _sweep_command(*overrides: str) -> list[str]:
    return [sys.executable, str(ROOT / "experiments" / "run.py"), "--multirun", "figures=false", "logger=none",
            *overrides]


def _summary(sweep: Path) -> list[dict]:
    with open(sweep / "summary.csv") as f:
        return list(csv.DictReader(f))


def test_an_interrupted_sweep_resumed_with_the_same_command_skips_the_complete_jobs(tmp_path):
    """Job 1 of 3 is stopped by SIGINT mid-run (the sweep ends there, job 2 never starts). The
    same command with resume=true finds the sweep directory by itself (no hydra.sweep.dir given),
    leaves job 0 as it was, runs jobs 1 and 2, and writes a summary of all three."""
    # job 1: some seconds of work; an interpolation among the overrides is matched as written
    command = _sweep_command("sim.duration=4", "sim.num_seeds=2,2048,3", "seed=${sim.num_seeds}")
    errors = tmp_path / "stderr.txt"
    with open(errors, "w") as stream:
        proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=stream, cwd=tmp_path)
        deadline, log_file, seen = time.monotonic() + 240, None, 0
        while time.monotonic() < deadline and proc.poll() is None:
            logs = list((tmp_path / "outputs" / "multirun").glob("*/1/run.log"))
            if log_file is None and logs and "seeds" in logs[0].read_text():  # job 1 is about to loop
                log_file, seen = logs[0], len(errors.read_text())
            if log_file is not None and "% (t=" in errors.read_text()[seen:]:  # job 1's first progress line
                break
            time.sleep(0.02)
        assert log_file is not None and proc.poll() is None, errors.read_text()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=120)
    stderr = errors.read_text()
    assert proc.returncode == 130, stderr
    sweep = log_file.parent.parent
    assert json.loads((sweep / "1" / "metrics.json").read_text())["interrupted"] is True
    assert not (sweep / "2").exists() and not (sweep / "summary.csv").exists()
    job0 = (sweep / "0" / "metrics.json").read_bytes(), (sweep / "0" / "metrics.json").stat().st_mtime_ns

    resumed = subprocess.run([*command, "resume=true"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert [p.name for p in (tmp_path / "outputs" / "multirun").iterdir()] == [sweep.name]  # no new sweep
    assert ((sweep / "0" / "metrics.json").read_bytes(), (sweep / "0" / "metrics.json").stat().st_mtime_ns) == job0
    log = resumed.stdout + resumed.stderr
    assert f"{sweep / '0'} is complete, skipped" in log
    assert f"{sweep / '1'} is run again (interrupted after" in log
    assert json.loads((sweep / "1" / "previous_attempt" / "metrics.json").read_text())["interrupted"] is True
    again = json.loads((sweep / "1" / "metrics.json").read_text())
    assert "interrupted" not in again and again["num_seeds"] == 2048
    assert json.loads((sweep / "1" / "run_info.json").read_text())["config"]["seed"] == 2048
    rows = _summary(sweep)
    assert [(r["job"], r["sim.num_seeds"], r["status"]) for r in rows] == [
        ("0", "2", "ok"), ("1", "2048", "ok"), ("2", "3", "ok")]


def test_a_failed_job_is_run_again_on_resume(tmp_path):
    """A job that failed (its URDF was not there yet) is run again; the one that succeeded is not."""
    late = tmp_path / "late.urdf"
    command = _sweep_command("sim.duration=0.02", "sim.num_seeds=2", f"hydra.sweep.dir={tmp_path / 'sweep'}",
                             f"robot.model.path=three_link_rods.urdf,{late}")
    first = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert first.returncode == 1 and "error: 1 of 2 jobs failed" in first.stderr, first.stderr
    assert [r["status"][:7] for r in _summary(tmp_path / "sweep")] == ["ok", "failed:"]
    shutil.copy(ROOT / "neurosmc" / "assets" / "three_link_rods.urdf", late)
    resumed = subprocess.run([*command, "resume=true"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert "is complete, skipped" in resumed.stdout + resumed.stderr
    assert not (tmp_path / "sweep" / "1" / "error.txt").exists()  # set aside with the failure's record
    assert (tmp_path / "sweep" / "1" / "previous_attempt" / "error.txt").is_file()
    assert [r["status"] for r in _summary(tmp_path / "sweep")] == ["ok", "ok"]


def test_the_sweep_directory_handed_to_the_jobs_survives_hydras_override_parser():
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from neurosmc.run.config import override_value

    parser = OverridesParser.create()
    for path in ["outputs/multirun/2026-12-15_19-35-04", "my sweeps/it's, a=b"]:
        assert parser.parse_override(f"hydra.sweep.dir={override_value(path)}").value() == path
