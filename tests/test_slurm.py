"""Sweeps through Hydra's submitit launcher on a real SLURM scheduler: a one-node cluster on
localhost (tests/slurm_cluster.py), started only where NEUROSMC_SLURM=1 asks for it (.ci/run), as
root, with Debian's packages; elsewhere these tests skip and say why."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import slurm_cluster

pytestmark = [pytest.mark.slow,  # a scheduler and processes end to end: left out of make test-fast
              pytest.mark.xdist_group("slurm")]  # one worker, one cluster (make test: --dist loadgroup)

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    why = slurm_cluster.unavailable()
    if why is not None:
        pytest.skip(why)
    started = slurm_cluster.start(tmp_path_factory.mktemp("slurm"))
    yield started
    started.stop()


def test_a_sweep_through_slurm_writes_its_summary_with_the_failed_job_named(cluster, tmp_path):
    """Two SLURM jobs of run.py, one refusing its bad gain: the summary has both rows, the failed
    one with its one-line reason, the sweep exits non-zero, and each job was a SLURM task (one array
    submitted to the partition, each task's log under the sweep's .submitit folder, its allocation
    and completion in the scheduler's log)."""
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, str(ROOT / "experiments" / "run.py"), "--multirun", "hydra/launcher=submitit_slurm",
           f"hydra.launcher.partition={cluster.partition}", "hydra.launcher.timeout_min=10",
           "controller=smc", "controller.Ks=-1,50", "sim.duration=0.01", "sim.num_seeds=2", "figures=false",
           "logger=none", f"hydra.sweep.dir={sweep}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path, env=cluster.env)
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert "error: 1 of 2 jobs failed" in proc.stderr
    with open(sweep / "summary.csv") as f:
        rows = {r["controller.Ks"]: r for r in csv.DictReader(f)}
    assert rows["-1"]["status"].startswith("failed: gain Ks must be finite and non-negative")
    assert rows["50"]["status"] == "ok" and float(rows["50"]["rms_cartesian_error_mean"]) > 0
    (script,) = (sweep / ".submitit").glob("*/*_submission.sh")  # one job array of two tasks
    text = script.read_text()
    assert "#SBATCH --array=0-1" in text and f"#SBATCH --partition={cluster.partition}" in text
    array = script.parent.name
    log = (cluster.directory / "slurmctld.log").read_text()
    for task in (f"{array}_0", f"{array}_1"):  # each task ran on the node and ended with its job's status
        assert (sweep / ".submitit" / task / f"{task}_0_log.out").is_file()
        assert f"sched: Allocate JobId={task}(" in log and f"_job_complete: JobId={task}(" in log


def _sweep(cluster, sweep: Path, *overrides: str) -> list[str]:
    return [sys.executable, str(ROOT / "experiments" / "run.py"), "--multirun", "hydra/launcher=slurm",
            f"hydra.launcher.partition={cluster.partition}", "hydra.launcher.timeout_min=10", "controller=smc",
            "figures=false", "logger=none", f"hydra.sweep.dir={sweep}", *overrides]


def _task_ids(sweep: Path, jobs: int) -> list[str]:
    """The SLURM ids of a sweep's jobs, by job number, once submitted (its .submitit folders)."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        scripts = list((sweep / ".submitit").glob("*/*_submission.sh")) if (sweep / ".submitit").is_dir() else []
        if scripts:
            array = scripts[0].parent.name
            return [f"{array}_{i}" for i in range(jobs)] if jobs > 1 else [array]
        time.sleep(0.5)
    raise AssertionError(f"no job of {sweep} was submitted in 120 s")


def _wait_for(what: str, predicate, timeout: float = 300.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"{what}: not within {timeout:.0f} s"
        time.sleep(0.5)


def _state(cluster, job: str) -> str:
    return cluster.run("squeue", "-h", "-j", job, "-o", "%T", check=False).stdout.strip()


def _start_now(cluster, job: str) -> None:
    """A requeued job waits two minutes before it is eligible again (SLURM's requeue delay): now."""
    _wait_for(f"job {job} pending again", lambda: _state(cluster, job) == "PENDING", 60)
    cluster.run("scontrol", "update", f"jobid={job}", "StartTime=now")


def test_a_cancelled_job_is_a_failed_row_a_requeued_one_runs_again_and_resume_finishes_the_sweep(cluster, tmp_path):
    """Three jobs: the first finishes; the second is cancelled (scancel) and the third requeued
    (scontrol requeue) while they run. The sweep does not stop at the cancelled job: it waits for
    the others, writes every row (the cancelled one failed, with its SLURM state) and exits 1, with
    no submitit warning in its output; the requeued job ran twice and its row is whole. The same
    command with resume=true then runs the cancelled job only, and the sweep exits 0."""
    sweep = tmp_path / "sweep"
    command = _sweep(cluster, sweep, "sim.num_seeds=2", "sim.duration=0.01,100,101")  # 100 s: seconds of path
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            env=cluster.env)
    ids = _task_ids(sweep, 3)
    for task in ids[1:]:  # both under way: solving their path's inverse kinematics (seconds)
        log = sweep / ".submitit" / task / f"{task}_0_log.err"
        _wait_for(f"job {task} running", lambda log=log: "solving the path's inverse kinematics" in _text(log))
    cluster.run("scancel", ids[1])
    cluster.run("scontrol", "requeue", ids[2])
    _start_now(cluster, ids[2])
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 1, stderr[-3000:]
    assert "error: 1 of 3 jobs failed" in stderr and "WARNING" not in stdout + stderr
    assert f"#1 ended (SLURM job {ids[1]}: CANCELLED" in stdout + stderr  # (Hydra's log: stdout)
    rows = _rows(sweep)
    assert rows["1"]["status"].startswith(f"failed: the scheduler ended SLURM job {ids[1]} (CANCELLED")
    for job in ("0", "2"):
        assert not rows[job]["status"].startswith("failed") and float(rows[job]["rms_cartesian_error_mean"]) > 0
    assert f"Requeuing JobId={ids[2]}" in (cluster.directory / "slurmctld.log").read_text()
    resumed = subprocess.run([*command, "resume=true"], capture_output=True, text=True, timeout=600, cwd=tmp_path,
                             env=cluster.env)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert all(not r["status"].startswith("failed") for r in _rows(sweep).values())
    for job in ("0", "2"):
        assert f"{sweep / job} is complete, skipped" in (sweep / job / "run.log").read_text()
    assert "is run again (failed before: the scheduler ended" in (sweep / "1" / "run.log").read_text()


def test_a_preempted_job_leaves_its_samples_whole_and_is_requeued_to_finish(cluster, tmp_path):
    """A job of the low-priority partition in its loop is preempted by a job of the urgent one
    that needs every CPU: SLURM sends SIGTERM (SIGKILL after the grace time); the run stops at a
    sample boundary, its metrics of the samples done whole and marked interrupted, no file half
    written (no temporary file left), and the job requeues itself. Run again, it finishes and the
    sweep exits 0 with its row whole."""
    sweep = tmp_path / "sweep"
    command = _sweep(cluster, sweep, "sim.num_seeds=512", "sim.duration=60")  # its loop: tens of seconds
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            env=cluster.env)
    (job,) = _task_ids(sweep, 1)
    log = sweep / ".submitit" / job / f"{job}_0_log.err"
    _wait_for("the loop running", lambda: "% (t=" in _text(log))
    cpus = str(os.cpu_count() or 1)
    cluster.run("sbatch", "-p", cluster.urgent_partition, "-c", cpus, "-o", str(tmp_path / "urgent.out"), "--wrap",
                "sleep 1")
    _wait_for("the job requeued", lambda: "requeued, it runs again from its start" in _text(log.with_suffix(".out")))
    _start_now(cluster, job)  # (pending: what the preempted attempt left is as it stays)
    metrics = json.loads((sweep / "0" / "metrics.json").read_text())
    assert metrics["interrupted"] is True and 0 < metrics["samples_done"] < 60_000
    assert "error: stopped by SIGTERM after" in _text(log)
    assert not [p.name for p in (sweep / "0").iterdir() if ".tmp" in p.name]
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr[-3000:]
    row = _rows(sweep)["0"]
    assert not row["status"].startswith("failed") and float(row["rms_cartesian_error_mean"]) > 0
    assert "interrupted" not in json.loads((sweep / "0" / "metrics.json").read_text())
    assert f"Requeuing JobId={job}" in (cluster.directory / "slurmctld.log").read_text()


def test_a_grid_sharded_over_slurm_jobs_gives_the_summary_of_one_process(cluster, tmp_path):
    """Eight cells cut into three SLURM jobs (one array of three tasks): the merged summary is the
    bytes of the same grid run in one local process."""
    grid = "grid={controller.Ks: [10, 20, 50, 100], learning.momentum: [0, 0.9]}"
    common = [grid, "controller=nsmc", "sim.duration=0.05", "sim.num_seeds=2"]
    sharded, whole = tmp_path / "sharded", tmp_path / "whole"
    proc = subprocess.run(_sweep(cluster, sharded, *common, "grid_shards=3", "grid_shard=range(3)"),
                          capture_output=True, text=True, timeout=600, cwd=tmp_path, env=cluster.env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    local = [a for a in _sweep(cluster, whole, *common) if not a.startswith(("hydra/launcher", "hydra.launcher"))]
    proc = subprocess.run(local, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (sharded / "summary.csv").read_bytes() == (whole / "summary.csv").read_bytes()
    (script,) = (sharded / ".submitit").glob("*/*_submission.sh")
    assert "#SBATCH --array=0-2" in script.read_text()


def _text(path: Path) -> str:
    try:
        return path.read_text()
    except OSError:
        return ""


def _rows(sweep: Path) -> dict[str, dict]:
    with open(sweep / "summary.csv") as f:
        return {r["job"]: r for r in csv.DictReader(f)}
