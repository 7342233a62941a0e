"""Two jobs or cells of a sweep compared on their common seeds (neurosmc.metrics.compare and
experiments/compare.py), the sweep's short end summary, and a study's comparisons."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from neurosmc.metrics.compare import SelectionError, compare, select, write_comparisons
from neurosmc.metrics.paired import holm
from neurosmc.metrics.sweep import collect_jobs, short_summary

ROOT = Path(__file__).resolve().parents[1]


def _stat(per_seed):
    kept = [v for v in per_seed if v is not None]
    if kept and isinstance(kept[0], list):
        mean = list(np.mean(kept, axis=0))
    else:
        mean = float(np.mean(kept)) if kept else None
    return {"mean": mean, "ci95": None, "per_seed": per_seed}


def _job(sweep: Path, number: int, overrides: list[str], seed: int, cartesian: list, cells: list | None = None):
    """A job directory as a run leaves it: its overrides, its resolved seeds and metrics.json (a grid's
    cells where ``cells`` gives each cell's values and Cartesian errors)."""
    job = sweep / str(number)
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    (job / ".hydra" / "config.yaml").write_text(f"seed: {seed}\nsim:\n  num_seeds: {len(cartesian)}\n")

    def document(errors):
        return {"num_seeds": len(errors), "diverged": sum(e is None for e in errors),
                "rms_cartesian_error": _stat(errors), "max_cartesian_error": _stat([2 * e for e in errors]),
                "rms_joint_error": _stat([[e, 2 * e] for e in errors]),
                "chattering": _stat([[100 * e, 50.0] for e in errors])}

    if cells is None:
        metrics = document(cartesian)
    else:
        metrics = {"cells": [{"cell": i, "values": values, **document(errors)}
                             for i, (values, errors) in enumerate(cells)]}
    (job / "metrics.json").write_text(json.dumps(metrics))


@pytest.fixture
def sweep(tmp_path):
    """Job 0: SMC, a grid of Ks 20 and 100 on seeds 0-3; job 1: neuro-SMC the same grid on seeds 2-5."""
    _job(tmp_path, 0, ["controller=smc"], 0, [0] * 4,
         cells=[({"controller.Ks": 20.0}, [0.9, 0.8, 0.7, 0.6]), ({"controller.Ks": 100.0}, [6e-3, 6e-3, 6e-3, 6e-3])])
    _job(tmp_path, 1, ["controller=nsmc"], 2, [0] * 4,
         cells=[({"controller.Ks": 20.0}, [1e-3, 2e-3, 3e-3, 4e-3]), ({"controller.Ks": 100.0}, [2e-3] * 4)])
    return tmp_path


def test_a_selector_picks_one_row_by_its_label_or_its_values_and_says_why_it_cannot(sweep):
    rows = collect_jobs(sweep)
    assert [r["job"] for r in rows] == ["0.0", "0.1", "1.0", "1.1"]
    assert rows[2]["seeds"] == [2, 3, 4, 5]
    assert select(rows, "1.1")["job"] == "1.1"
    assert select(rows, "controller=nsmc, controller.Ks=20")["job"] == "1.0"  # 20 matches the cell's 20.0
    with pytest.raises(SelectionError, match="picks 2 jobs: 0.1 .*1.1"):
        select(rows, "controller.Ks=100")
    with pytest.raises(SelectionError, match="picks no job.*its keys: controller, controller.Ks"):
        select(rows, "controller=pd")
    with pytest.raises(SelectionError, match="neither a job"):
        select(rows, "7")


def test_two_cells_are_compared_on_the_seeds_both_ran_with_holm_adjusted_p_values(sweep):
    rows = collect_jobs(sweep)
    table, seeds = compare(select(rows, "0.1"), select(rows, "1.0"), ("SMC", "neuro-SMC"))
    assert seeds == 2  # seeds 2 and 3 only
    cartesian = table[0]
    assert cartesian["metric"] == "Cartesian RMS error (m)" and cartesian["seeds"] == 2
    # seed 2: 1e-3 / 6e-3, seed 3: 2e-3 / 6e-3 (job 1's first two seeds are seeds 2 and 3)
    assert cartesian["ratio"] == pytest.approx(math.sqrt((1e-3 / 6e-3) * (2e-3 / 6e-3)))
    assert cartesian["better_fraction"] == 1.0
    labels = [r["metric"] for r in table]
    assert labels == ["Cartesian RMS error (m)", "Cartesian max error (m)", "joint 1 RMS error (rad)",
                      "joint 2 RMS error (rad)", "joint 1 chattering (N·m a sample)",
                      "joint 2 chattering (N·m a sample)"]
    assert table[5]["ratio"] == pytest.approx(1.0)  # joint 2's chattering is 50 in both


def test_holm_adjusts_as_the_step_down_procedure_says():
    p = [0.01, 0.04, None, 0.03, 0.5]
    # sorted 0.01, 0.03, 0.04, 0.5 times 4, 3, 2, 1, made monotone: 0.04, 0.09, 0.09, 0.5
    assert holm(p) == pytest.approx([0.04, 0.09, None, 0.09, 0.5])


def test_the_command_writes_the_table_and_refuses_a_bad_selector_writing_nothing(sweep):
    command = [sys.executable, str(ROOT / "experiments" / "compare.py"), str(sweep)]
    bad = subprocess.run([*command, "controller.Ks=100", "1.0"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("error: 'controller.Ks=100' picks 2 jobs")
    assert "Traceback" not in bad.stderr and not list(sweep.glob("compare_*"))
    good = subprocess.run([*command, "controller=smc,controller.Ks=100", "1.0", "--names", "SMC", "neuro-SMC",
                           "--name", "claim"], capture_output=True, text=True)
    assert good.returncode == 0, good.stderr
    text = (sweep / "compare_claim.md").read_text()
    assert "SMC: job 0.1 (controller=smc, controller.Ks=100.0)" in text and "2 seeds in common" in text
    assert "Holm p" in text and "| Cartesian RMS error (m) |" in good.stdout
    assert (sweep / "compare_claim.csv").read_text().splitlines()[0].endswith("holm_p")


def test_the_end_summary_is_short_and_shows_what_varies(sweep):
    text = short_summary(collect_jobs(sweep))
    lines = text.splitlines()
    assert lines[1].split() == ["job", "controller", "controller.Ks", "on", "track", "RMS", "(mm)", "max", "(mm)",
                                "chattering"]
    assert lines[3].split()[:5] == ["0.1", "smc", "100.0", "—", "6"]  # 6e-3 m as mm
    assert len(lines) == 2 + 4


def test_the_end_summary_shows_a_drawn_number_to_four_digits(tmp_path):
    """An Optuna trial's value (11.701414134690253) as 11.7; a word or a short number as given."""
    _job(tmp_path, 0, ["controller.lam=11.701414134690253", "gain_scaling=effective_inertia"], 0, [0.01])
    _job(tmp_path, 1, ["controller.lam=7.5", "gain_scaling=inertia"], 0, [0.02])
    table = [line.split() for line in short_summary(collect_jobs(tmp_path)).splitlines()[2:]]
    assert [line[:3] for line in table] == [["0", "11.7", "effective_inertia"], ["1", "7.5", "inertia"]]


def test_a_studys_comparisons_are_written_and_a_bad_one_is_named(sweep):
    rows = collect_jobs(sweep)
    specs = OmegaConf.create([{"name": "claim", "a": "controller=smc,controller.Ks=100",
                               "b": "controller=nsmc,controller.Ks=20", "names": ["SMC", "NSMC"]},
                              {"name": "bad", "a": "controller.Ks=100", "b": "1.0", "names": None}])
    problems = write_comparisons(sweep, rows, specs)
    assert "2 seeds in common" in (sweep / "compare_claim.md").read_text()
    assert "SMC (mean ± 95% CI) | NSMC (mean ± 95% CI)" in (sweep / "compare_claim.md").read_text()
    assert len(problems) == 1 and problems[0].startswith("comparisons bad: 'controller.Ks=100' picks 2 jobs")
    assert not (sweep / "compare_bad.md").exists()


def test_a_comparison_has_the_last_laps_error_where_the_runs_judged_one():
    """The rows of a comparison: the last lap's Cartesian error after the whole run's, where the
    metrics have it (a run long enough for a lap), not otherwise; then each joint's."""
    from neurosmc.metrics.compare import comparison_metrics

    base = {"rms_cartesian_error": _stat([1.0]), "rms_joint_error": _stat([[1.0, 2.0]]),
            "chattering": _stat([[1.0, 1.0]])}
    labels = [label for _, _, label in comparison_metrics(base)]
    assert "last lap's Cartesian RMS error (m)" not in labels and labels[2] == "joint 1 RMS error (rad)"
    long = {**base, "steady_rms_cartesian_error": _stat([0.5])}
    assert comparison_metrics(long)[2] == ("steady_rms_cartesian_error", None, "last lap's Cartesian RMS error (m)")


def test_a_job_that_left_an_error_beside_its_metrics_or_was_interrupted_is_a_failed_row(tmp_path):
    """A job cancelled by the scheduler after its loop wrote the samples done (the launcher's
    error.txt beside them), and one whose metrics are of an interrupted run, are failed rows with
    the reason; a whole one is not."""
    for number in range(3):
        _job(tmp_path, number, [f"controller.Ks={number}"], 0, [1e-3, 2e-3])
    (tmp_path / "1" / "error.txt").write_text("the scheduler ended SLURM job 7_1 (CANCELLED by 0)\n")
    cut = json.loads((tmp_path / "2" / "metrics.json").read_text())
    (tmp_path / "2" / "metrics.json").write_text(json.dumps({**cut, "interrupted": True, "samples_done": 40}))
    rows = collect_jobs(tmp_path)
    assert [r["status"] for r in rows] == [
        "ok", "failed: the scheduler ended SLURM job 7_1 (CANCELLED by 0)",
        "failed: interrupted after 40 samples; resume=true runs it again"]
    assert rows[1]["metrics"] is None


def test_the_shards_of_a_grid_merge_by_cell_and_a_failed_shard_keeps_its_own_row(tmp_path):
    """Jobs (controller x grid_shard) in the order Hydra made them, shard-slowest: the rows of each
    controller's shards come together, by cell, at its first job's place; a failed shard is its own
    row with its grid_shard."""
    jobs = [("0", "smc", [0, 1]), ("0", "nsmc", [0, 1]), ("1", "smc", [2]), ("1", "nsmc", None)]
    for number, (shard, controller, cells) in enumerate(jobs):
        overrides = [f"grid_shard={shard}", "grid_shards=2", f"controller={controller}"]
        _job(tmp_path, number, overrides, 0, [1e-3],
             cells=[({"controller.Ks": 10.0 * c}, [1e-3 * (c + 1)]) for c in cells or []])
        if cells is None:
            (tmp_path / str(number) / "error.txt").write_text("gain Ks must be finite\n")
    for number, (_, _, cells) in enumerate(jobs):  # each cell numbered as in the whole grid
        if cells:
            document = json.loads((tmp_path / str(number) / "metrics.json").read_text())
            for cell, c in zip(document["cells"], cells, strict=True):
                cell["cell"] = c
            (tmp_path / str(number) / "metrics.json").write_text(json.dumps(document))
    rows = collect_jobs(tmp_path)
    assert [r["job"] for r in rows] == ["0.0", "0.1", "0.2", "1.0", "1.1", "3"]
    assert [r["overrides"].get("controller") for r in rows] == ["smc"] * 3 + ["nsmc"] * 3
    assert "grid_shard" not in rows[0]["overrides"] and rows[-1]["overrides"]["grid_shard"] == "1"
    assert rows[-1]["status"] == "failed: gain Ks must be finite"
