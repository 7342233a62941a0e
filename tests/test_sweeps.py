"""Multirun sweeps through a real Hydra launcher, and the sweep summary written at the end."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # processes end to end: left out of make test-fast

ROOT = Path(__file__).resolve().parent.parent


def test_submitit_local_sweep_writes_a_summary_with_a_failed_row(tmp_path):
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, str(ROOT / "experiments" / "run.py"), "--multirun", "hydra/launcher=submitit_local",
           "controller=smc,nsmc", "controller.Ks=-1,50", "sim.duration=0.01", "sim.num_seeds=2", "figures=false",
           "logger=none", f"hydra.sweep.dir={sweep}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    # the jobs with Ks = -1 fail on bad input: the sweep says so and exits non-zero, the others are kept
    assert proc.returncode == 1, proc.stderr
    assert "error: 2 of 4 jobs failed" in proc.stderr
    with open(sweep / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["controller"], r["controller.Ks"]) for r in rows] == [
        ("smc", "-1"), ("smc", "50"), ("nsmc", "-1"), ("nsmc", "50")]
    for row in rows:
        if row["controller.Ks"] == "-1":
            assert row["status"].startswith("failed: gain Ks must be finite and non-negative")
            assert row["rms_cartesian_error_mean"] == ""
        else:
            assert row["status"] == "ok" and float(row["rms_cartesian_error_mean"]) > 0
            assert float(row["rms_joint_error_2_mean"]) > 0 and row["num_seeds"] == "2"
    smc, nsmc = (float(r["rms_cartesian_error_ci95"]) for r in rows if r["controller.Ks"] == "50")
    assert smc == 0.0 and nsmc > 0.0  # SMC seeds are all the same run; the networks differ per seed
    md = (sweep / "summary.md").read_text()
    assert "4 jobs, 2 failed" in md and md.count("\n| ") == 5
    assert (sweep / "sweep_controller.Ks.png").stat().st_size > 5_000
    for job in ("1", "3"):
        assert (sweep / job / "metrics.json").is_file()


def test_joblib_sweep_over_gains_builds_one_kernel(tmp_path):
    """Two jobs running at once in joblib workers, different gains and λ: the same kernel source
    (gains are run-time data), built by one of them, into an empty kernel cache; the other waits and
    loads it. Each job's metrics.json records how it executed."""
    import json
    import os

    sweep = tmp_path / "sweep"
    cmd = [sys.executable, str(ROOT / "experiments" / "run.py"), "--multirun", "hydra/launcher=joblib",
           "hydra.launcher.n_jobs=2", "controller.Ks=37.5,62.5", "controller.lam=7.25", "sim.duration=0.01",
           "sim.num_seeds=3", "figures=false", "logger=none", f"hydra.sweep.dir={sweep}"]
    env = {**os.environ, "NEUROSMC_CACHE_DIR": str(tmp_path / "kernels")}  # empty: a warm cache would build none
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    executions = [json.loads((sweep / job / "metrics.json").read_text())["execution"] for job in ("0", "1")]
    assert [e["path"] for e in executions] == ["fused", "fused"]
    assert sorted(e["kernel"] for e in executions) == ["built", "cached"]
    assert all(e["threads"] >= 1 and e["build_s"] >= 0 for e in executions)


def test_a_multirun_of_grids_summarises_every_cell_of_every_job(tmp_path):
    """What changes structure swept by the multirun (the controller), the gain inside each job's
    batch (grid=): the sweep's summary has a row per job and cell, the cell's value a column."""
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, str(ROOT / "experiments" / "run.py"), "--multirun", "controller=smc,nsmc",
           "grid={controller.Ks: [20, 100]}", "sim.duration=0.01", "sim.num_seeds=2", "figures=false", "logger=none",
           f"hydra.sweep.dir={sweep}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    with open(sweep / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["job"], r["controller"], r["controller.Ks"]) for r in rows] == [
        ("0.0", "smc", "20"), ("0.1", "smc", "100"), ("1.0", "nsmc", "20"), ("1.1", "nsmc", "100")]
    assert "grid" not in rows[0] and all(r["status"] == "ok" and r["num_seeds"] == "2" for r in rows)
    assert len({r["rms_cartesian_error_mean"] for r in rows}) == 4
    assert (sweep / "sweep_controller.Ks.png").is_file()


def test_a_grid_cut_into_shards_gives_the_summary_of_one_job_that_ran_it_all(tmp_path):
    """Ten cells (Ks x momentum) as one job, and as three jobs of 4, 3 and 3 cells
    (grid_shards=3, grid_shard=range(3)): the two sweeps' summary.csv and summary.md are the same
    bytes, cell for cell; each shard job ran its own block."""
    grid = "grid={controller.Ks: [10, 20, 50, 100, 200], learning.momentum: [0, 0.9]}"
    common = [sys.executable, str(ROOT / "experiments" / "run.py"), "--multirun", grid, "controller=nsmc",
              "sim.duration=0.05", "sim.num_seeds=2", "figures=false", "logger=none"]
    whole, sharded = tmp_path / "whole", tmp_path / "sharded"
    for sweep, extra in ((whole, []), (sharded, ["grid_shards=3", "grid_shard=range(3)"])):
        proc = subprocess.run([*common, *extra, f"hydra.sweep.dir={sweep}"], capture_output=True, text=True,
                              timeout=600, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
    for name in ("summary.csv", "summary.md"):
        assert (sharded / name).read_bytes() == (whole / name).read_bytes(), name
    documents = [json.loads((sharded / str(j) / "metrics.json").read_text()) for j in range(3)]
    assert [[c["cell"] for c in d["cells"]] for d in documents] == [[0, 1, 2, 3], [4, 5, 6], [7, 8, 9]]
    assert [d["shard"] for d in documents] == [{"index": i, "count": 3, "first_cell": f}
                                               for i, f in enumerate((0, 4, 7))]
    with open(sharded / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["job"] for r in rows] == [f"0.{c}" for c in range(10)] and "grid_shard" not in rows[0]


def test_a_shard_without_its_count_or_grid_is_refused_in_one_line(tmp_path):
    for overrides, words in ((["grid_shards=2", "grid_shard=0"], "this run has no grid"),
                             (["grid={controller.Ks: [1, 2]}", "grid_shards=2"], "go together"),
                             (["grid={controller.Ks: [1, 2]}", "grid_shards=3", "grid_shard=0"], "1 to 2 shards")):
        proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "run.py"), *overrides, "sim.duration=0.01",
                               "sim.num_seeds=2", f"hydra.run.dir={tmp_path / 'run'}"], capture_output=True, text=True,
                              timeout=300, cwd=tmp_path)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
        assert proc.stderr.count("error:") == 1 and words in proc.stderr, proc.stderr
        assert not (tmp_path / "run").exists()


def test_a_study_of_readings_writes_a_paired_row_per_reading_and_copies_its_findings(tmp_path):
    """The readings study at tiny size (two of its readings, the nominal plant): reproduce.py's
    multirun, a paired_summary row per job with the job's own paired ratios, and its tables and
    figure copied to ``findings``."""
    import json

    sweep, findings = tmp_path / "sweep", tmp_path / "docs" / "readings"
    cmd = [sys.executable, str(ROOT / "experiments" / "reproduce.py"), "--multirun", "experiment=readings",
           "variant=readings/paper_default,readings/hidden_identical", "perturbation=none", "sim.duration=0.05",
           "sim.backend=eager",  # the study's code path, not the kernel's (tested elsewhere): no kernel to build
           "sim.num_seeds=2", "logger=none", f"hydra.sweep.dir={sweep}", f"findings={findings}",
           "comparisons=[{name: readings, a: 0.nsmc, b: 1.nsmc}]"]  # a study's paired table at its end
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Sweep summary (4 rows" in proc.stdout  # the short table, a row per half
    compared = (findings / "compare_readings.md").read_text()
    assert "0.nsmc: job 0.nsmc (variant=readings/paper_default, half=nsmc)" in compared
    with open(sweep / "paired_summary.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["variant"] for r in rows] == ["readings/paper_default", "readings/hidden_identical"]
    for job, row in enumerate(rows):
        paired = json.loads((sweep / str(job) / "metrics.json").read_text())["paired"]
        assert float(row["cartesian_ratio"]) == paired[0]["ratio"] and row["num_seeds"] == "2"
    assert {p.name for p in findings.iterdir()} >= {"paired_summary.md", "paired_summary.csv", "summary.md",
                                                     "summary.csv", "tradeoff_chattering.png"}
    assert (findings / "paired_summary.md").read_text() == (sweep / "paired_summary.md").read_text()


def test_optuna_tunes_through_run_pys_objective_and_tune_py_evaluates_on_held_out_seeds(tmp_path):
    """The tuning study at tiny size: Optuna's trials are run.py jobs minimising its objective (the
    best value is the best trial's Cartesian RMS error), and the held-out runs of the default and
    the best setting are paired in tuning.md / tuning.csv, with the figure."""
    import json

    from omegaconf import OmegaConf

    out = tmp_path / "tune"
    cmd = [sys.executable, str(ROOT / "experiments" / "tune.py"), "trials=2", "studies=[rbf_like]",
           'overrides=["sim.duration=0.05","sim.backend=eager"]', "tuning_seeds=2", "held_out.num_seeds=3",
           f"hydra.run.dir={out}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    search = out / "rbf_like" / "search"
    found = OmegaConf.load(search / "optimization_results.yaml")
    trials = [json.loads((search / str(k) / "metrics.json").read_text())["rms_cartesian_error"]["mean"]
              for k in range(2)]
    assert float(found.best_value) == min(trials)
    with open(out / "tuning.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["study"], r["setting"]) for r in rows] == [("rbf_like", "default"), ("rbf_like", "tuned")]
    tuned = json.loads((out / "rbf_like" / "tuned" / "metrics.json").read_text())
    assert float(rows[1]["held_out_rms_cartesian_mean"]) == tuned["rms_cartesian_error"]["mean"]
    assert float(rows[1]["learning.learning_rate"]) == found.best_params["learning.learning_rate"]
    assert rows[0]["learning.learning_rate"] == "0.002" and rows[1]["num_seeds"] == "3" and rows[1]["ratio"]
    assert (out / "tuning.png").is_file() and "| rbf_like | tuned |" in (out / "tuning.md").read_text()


def test_a_controllers_gains_are_tuned_on_plants_that_differ_per_seed_and_the_best_is_a_variant(tmp_path):
    """The baselines' tuning at tiny size: experiment=tuning/smc searches SMC's gains on tuning seeds
    each with its own arm (plant=model_error), and the tuned.yaml tune.py writes is a variant file
    that, on the study's own variant, runs the best gains: composed from a config directory of its
    own, it gives the controller exactly the best parameters (and keeps the study's controller)."""
    import shutil

    from omegaconf import OmegaConf

    out = tmp_path / "tune"
    cmd = [sys.executable, str(ROOT / "experiments" / "tune.py"), "trials=2", "studies=[smc]",
           'overrides=["sim.duration=0.05"]', "tuning_seeds=2", "held_out.num_seeds=2", f"hydra.run.dir={out}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    search = out / "smc" / "search"
    trial = OmegaConf.load(search / "0" / ".hydra" / "config.yaml")
    assert trial.perturbation.mass_scale_std > 0 and trial.controller._target_.endswith("SlidingModeController")
    found = OmegaConf.load(search / "optimization_results.yaml")
    assert set(found.best_params) == {"controller.lam", "controller.Kc", "controller.Ks"}
    extra = tmp_path / "configs" / "variant" / "baselines"
    extra.mkdir(parents=True)
    text = (out / "smc" / "tuned.yaml").read_text()
    assert text.startswith("# @package _global_\n") and "defaults:" not in text  # (no tuned_variants: standalone)
    shutil.copy(out / "smc" / "tuned.yaml", extra / "smc_best.yaml")
    composed = subprocess.run([sys.executable, str(ROOT / "experiments" / "run.py"), "controller=smc",
                               "variant=baselines/smc_best", f"hydra.searchpath=[file://{tmp_path / 'configs'}]",
                               "--cfg", "job"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert composed.returncode == 0, composed.stderr
    controller = OmegaConf.create(composed.stdout).controller
    assert {f"controller.{k}": controller[k] for k in ("lam", "Kc", "Ks")} == dict(found.best_params)
    with open(out / "tuning.csv") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[1]["controller.Ks"]) == found.best_params["controller.Ks"] and rows[0]["controller.Ks"] == "100.0"


@pytest.mark.slow  # two searches of 12 trials and their held-out runs: minutes
def test_three_searches_on_one_shared_study_find_what_one_search_finds(tmp_path):
    """SMC's Ks alone (lam and Kc fixed by the overrides; its error has a narrow valley near 60),
    12 trials: one search, and three at once on one SQLite study (workers=3, 4 trials each, seeds
    0, 1, 2). Every trial is in the shared study and each worker ran its share of different
    settings; the best the workers found is the best of all their trials, and within 5% of the
    single search's best (the tuning tolerance: the valley's floor)."""
    import optuna
    from omegaconf import OmegaConf

    common = [sys.executable, str(ROOT / "experiments" / "tune.py"), "trials=12", "studies=[smc]",
              'overrides=["sim.duration=0.3","controller.lam=10","controller.Kc=1"]', "tuning_seeds=2",
              "held_out.num_seeds=2"]
    best = {}
    for workers in (1, 3):
        out = tmp_path / f"workers{workers}"
        proc = subprocess.run([*common, f"workers={workers}", f"hydra.run.dir={out}"], capture_output=True, text=True,
                              timeout=900, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr[-3000:]
        best[workers] = OmegaConf.load(out / "smc" / "search" / "optimization_results.yaml")
    search = tmp_path / "workers3" / "smc" / "search"
    study = optuna.load_study(study_name="smc", storage=f"sqlite:///{search / 'study.db'}")
    assert len(study.trials) == 12 and all(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
    tried = []
    for i in range(3):
        with open(search / f"worker{i}" / "summary.csv") as f:
            tried += [(float(r["controller.Ks"]), float(r["rms_cartesian_error_mean"])) for r in csv.DictReader(f)]
    assert len(tried) == 12 and len({ks for ks, _ in tried}) == 12  # each worker its own settings
    assert float(best[3].best_value) == min(error for _, error in tried) and best[3].workers == 3
    assert abs(float(best[3].best_value) / float(best[1].best_value) - 1) < 0.05
    assert set(best[3].best_params) == {"controller.Ks"}


def test_tune_py_refuses_a_variant_directory_without_the_studies_files(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "tune.py"), "studies=[smc]",
                           "tuned_variants=nowhere", f"hydra.run.dir={tmp_path / 'tune'}"], capture_output=True,
                          text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.strip().startswith("error: tuned_variants=nowhere: no configs/variant/")
    assert "\n" not in proc.stderr.strip() and not (tmp_path / "tune" / "smc").exists()
