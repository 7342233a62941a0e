"""The paired statistics of two controllers on the same seeds, against scipy and by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from neurosmc.metrics.paired import (
    paired_comparison,
    paired_sweep_rows,
    paired_tables,
    write_paired,
    write_paired_sweep,
)


def test_a_paired_comparison_is_the_ratio_its_interval_and_the_signed_rank_test():
    rng = np.random.default_rng(3)
    baseline = rng.uniform(1.0, 2.0, 40)
    other = baseline * np.exp(rng.normal(np.log(0.5), 0.1, 40))  # half the error, seed by seed
    out = paired_comparison(list(baseline), list(other))
    assert out["seeds"] == 40 and out["better_fraction"] == 1.0
    assert out["ratio"] == pytest.approx(math.exp(np.mean(np.log(other / baseline))), rel=1e-12)
    low, high = out["ratio_ci95"]
    assert low < out["ratio"] < high and 0.45 < low and high < 0.55
    assert out["signed_rank_p"] == pytest.approx(stats.wilcoxon(other, baseline).pvalue, rel=1e-12)
    assert out["signed_rank_p"] < 1e-6


def test_seeds_a_run_lost_are_left_out_and_equal_runs_have_no_test():
    out = paired_comparison([1.0, None, 2.0, 4.0], [0.5, 1.0, None, 8.0])
    assert out["seeds"] == 2 and out["better_fraction"] == 0.5
    assert out["ratio"] == pytest.approx(1.0)  # sqrt(0.5 * 2)
    same = paired_comparison([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    assert same["signed_rank_p"] is None and same["ratio"] == 1.0 and same["ratio_ci95"] == [1.0, 1.0]
    assert same["better_fraction"] == 0.0
    none = paired_comparison([None], [None])
    assert none == {"seeds": 0, "ratio": None, "ratio_ci95": None, "better_fraction": None, "signed_rank_p": None}


def test_the_paired_table_has_a_row_per_metric_of_the_papers_tables(tmp_path):
    def run(cartesian, joints):
        return {"rms_cartesian_error": {"mean": float(np.mean(cartesian)), "ci95": 0.1, "per_seed": cartesian},
                "max_cartesian_error": {"mean": 2.0, "ci95": None, "per_seed": [2 * c for c in cartesian]},
                "rms_joint_error": {"mean": [1.0, 2.0, 3.0], "ci95": [0.1, 0.2, 0.3], "per_seed": joints}}

    smc = run([1.0, 2.0, 3.0], [[1.0, 2.0, 3.0]] * 3)
    nsmc = run([0.5, 1.0, 4.0], [[0.5, 2.0, 6.0]] * 3)
    rows = paired_tables(smc, nsmc)
    assert [r["metric"] for r in rows] == ["Cartesian RMS error (m)", "Cartesian max error (m)",
                                           "joint 1 RMS error (rad)", "joint 2 RMS error (rad)",
                                           "joint 3 RMS error (rad)"]
    assert rows[0]["better_fraction"] == pytest.approx(2 / 3) and rows[0]["SMC mean"] == 2.0
    assert rows[2]["ratio"] == pytest.approx(0.5) and rows[4]["ratio"] == pytest.approx(2.0)
    p = [r["signed_rank_p"] for r in rows]
    assert [r["holm_p"] for r in rows] == [None if v is None else pytest.approx(h)
                                           for v, h in zip(p, _holm(p), strict=True)]
    text = write_paired(tmp_path, rows)
    assert "| joint 3 RMS error (rad) |" in text and (tmp_path / "paired.csv").read_text().count("\n") == 6
    assert (tmp_path / "paired.csv").read_text().splitlines()[0].endswith("signed_rank_p,holm_p")


def _holm(p: list) -> list:
    """Holm's step-down adjustment written out (the i-th smallest of m times m − i, running max,
    capped at 1), None left out of the family and kept in its place."""
    present = sorted((v, i) for i, v in enumerate(p) if v is not None)
    out, running = [None] * len(p), 0.0
    for rank, (v, i) in enumerate(present):
        running = max(running, min(1.0, (len(present) - rank) * v))
        out[i] = running
    return out


def test_a_sweep_of_reproductions_has_a_paired_row_per_job(tmp_path, monkeypatch):
    """The sweep-level table: each job's ratios as its own paired comparison gives them, the swept
    override a column (the one every job shares left out), each half's diverged seeds."""
    def run(cartesian, joints, diverged=0):
        return {"rms_cartesian_error": {"mean": float(np.mean(cartesian)), "ci95": 0.1, "per_seed": cartesian},
                "rms_joint_error": {"mean": [1.0, 2.0, 3.0], "ci95": None, "per_seed": joints},
                "diverged": diverged, "num_seeds": 3, "track": {"on_track_fraction": 1.0}}

    smc = run([1.0, 2.0, 3.0], [[1.0, 2.0, 3.0]] * 3)
    jobs = []
    for name, nsmc in (("a", run([0.5, 1.0, 1.5], [[0.5, 1.0, 6.0]] * 3)),
                       ("b", run([2.0, 4.0, 6.0], [[2.0] * 3] * 3, 1))):
        jobs.append({"job": str(len(jobs)), "overrides": {"variant": f"readings/{name}", "experiment": "readings"},
                     "document": {"smc": smc, "nsmc": nsmc, "paired": paired_tables(smc, nsmc)}})
    header, table = paired_sweep_rows(jobs)
    assert header[:2] == ["job", "variant"] and "experiment" not in header
    at = {h: i for i, h in enumerate(header)}
    assert [line[at["cartesian_ratio"]] for line in table] == [pytest.approx(0.5), pytest.approx(2.0)]
    assert table[0][at["joint_3_ratio"]] == pytest.approx(2.0) and table[0][at["cartesian_better_fraction"]] == 1.0
    assert [line[at["nsmc_diverged"]] for line in table] == [0, 1]
    names = ("cartesian", "joint_1", "joint_2", "joint_3")  # Holm over every ratio of the table: one family
    p = [line[at[f"{n}_p"]] for line in table for n in names]
    assert p[0] == jobs[0]["document"]["paired"][0]["signed_rank_p"]
    assert [line[at[f"{n}_holm_p"]] for line in table for n in names] == [
        None if v is None else pytest.approx(h) for v, h in zip(p, _holm(p), strict=True)]
    text = write_paired_sweep(tmp_path, jobs)
    assert "| 1 | readings/b | 2 [" in text and "0 / 1 of 3" in text
    assert (tmp_path / "paired_summary.csv").read_text().count("\n") == 3
    one = write_paired_sweep(tmp_path, jobs[:1]).splitlines()  # one job: no swept key, the columns still agree
    assert [line.count("|") for line in one[4:]] == [10, 10, 10]
    # the figure: a row per job, labelled by its swept value, each ratio with its interval
    import matplotlib

    matplotlib.use("Agg")
    from neurosmc.plots import paired as paired_plots

    drawn = []
    monkeypatch.setattr(paired_plots, "save", lambda fig, path: drawn.append(fig) or path)
    assert paired_plots.figure_paired_sweep(header, table, tmp_path / "p.png") == tmp_path / "p.png"
    cartesian = drawn[0].axes[0]
    assert [t.get_text() for t in cartesian.get_yticklabels()] == ["a", "b"]
    assert sorted(c.lines[0].get_xdata()[0] for c in cartesian.containers) == [pytest.approx(0.5), pytest.approx(2.0)]
    assert paired_plots.figure_paired_sweep(header, [], tmp_path / "none.png") is None


def test_a_seven_joint_arm_has_every_joint_in_its_paired_tables(tmp_path):
    """The Panda's reproduction: a row per joint of its seven, not the paper's three, in the
    reproduction's table and the sweep's, Holm over all of them."""
    rng = np.random.default_rng(7)

    def run(scale):
        joints = [list(scale * rng.uniform(1, 2, 7)) for _ in range(6)]
        cartesian = [scale * float(rng.uniform(1, 2)) for _ in range(6)]
        return {"rms_cartesian_error": {"mean": float(np.mean(cartesian)), "ci95": 0.1, "per_seed": cartesian},
                "rms_joint_error": {"mean": list(np.mean(joints, axis=0)), "ci95": None, "per_seed": joints},
                "diverged": 0, "num_seeds": 6, "track": {"on_track_fraction": 1.0}}

    smc, nsmc = run(1.0), run(0.5)
    rows = paired_tables(smc, nsmc)
    assert [r["metric"] for r in rows][1:] == [f"joint {j} RMS error (rad)" for j in range(1, 8)]
    assert rows[-1]["ratio"] == pytest.approx(math.exp(np.mean(np.log(
        np.array(nsmc["rms_joint_error"]["per_seed"])[:, 6] / np.array(smc["rms_joint_error"]["per_seed"])[:, 6]))))
    jobs = [{"job": "0", "overrides": {"plant": "nominal"}, "document": {"smc": smc, "nsmc": nsmc, "paired": rows}},
            {"job": "1", "overrides": {"plant": "panda_real"}, "document": {"smc": smc, "nsmc": nsmc, "paired": rows}}]
    header, table = paired_sweep_rows(jobs)
    assert "joint_7_ratio" in header and "joint_8_ratio" not in header
    text = write_paired_sweep(tmp_path, jobs)
    assert "joint 7 RMS error ratio" in text and "(Cartesian / joint 1 / joint 2 / joint 3 / joint 4" in text
    p = [line[header.index(f"{n}_p")] for line in table for n in ["cartesian", *(f"joint_{j}" for j in range(1, 8))]]
    assert [line[header.index(f"{n}_holm_p")] for line in table
            for n in ["cartesian", *(f"joint_{j}" for j in range(1, 8))]] == [pytest.approx(h) for h in _holm(p)]
