"""Sweeps through Hydra's submitit launcher on a real SLURM scheduler: a one-node cluster on
localhost (tests/slurm_cluster.py), started only where NEUROSMC_SLURM=1 asks for it (.ci/run), as
root, with Debian's packages; elsewhere these tests skip and say why."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest
import slurm_cluster

pytestmark = pytest.mark.slow  # a scheduler and processes end to end: left out of make test-fast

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
