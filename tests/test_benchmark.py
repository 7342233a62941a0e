"""The benchmark script runs and writes its table (timings are not asserted: machines are noisy)."""

from __future__ import annotations

import json

import pytest
import torch

from benchmarks import benchmark, records, roofline
from docs_tools import pages as docs_pages
from neurosmc.codegen import cpu_kernel

pytestmark = pytest.mark.slow  # processes end to end: left out of make test-fast


def test_benchmark_logging_section_writes_table(tmp_path, capsys):
    code = benchmark.main(["--section", "logging", "--duration", "0.01", "--num-seeds", "2", "--repeats", "1",
                           "--every", "5", "--out", str(tmp_path), "--record", str(tmp_path / "records")])
    assert code == 0
    results = json.loads((tmp_path / "benchmark.json").read_text())
    rows = results[0]["rows"]
    assert [r["variant"] for r in rows] == ["no logger", "tensorboard, every 5"]
    assert all(r["median_s"] > 0 for r in rows) and rows[0]["overhead"] == 0.0
    assert "| tensorboard, every 5 |" in (tmp_path / "benchmark.md").read_text()
    assert "overhead" in capsys.readouterr().out


def test_benchmark_monitors_section_writes_its_table_and_a_record_of_its_machine(tmp_path):
    """One run of the monitors section: its table, and the record a benchmark run keeps of its
    machine, versions and numbers."""
    code = benchmark.main(["--section", "monitors", "--duration", "0.01", "--num-seeds", "2", "--repeats", "1",
                           "--out", str(tmp_path), "--record", str(tmp_path / "records")])
    assert code == 0
    (result,) = json.loads((tmp_path / "benchmark.json").read_text())
    assert [r["variant"] for r in result["rows"]] == ["metrics.stability=false", "metrics.stability=true"]
    assert result["setup"]["path"] == "fused" and all(r["median_s"] > 0 for r in result["rows"])
    assert "| metrics.stability=true |" in (tmp_path / "benchmark.md").read_text()
    (path,) = (tmp_path / "records").glob("*.json")
    record = json.loads(path.read_text())
    assert path.name.startswith(record["date"][:10]) and record["machine"]["isa"] in path.name
    assert record["machine"]["cores"] >= 1 and record["machine"]["doubles_per_vector"] in (1, 2, 4, 8)
    assert record["versions"]["torch"] and record["versions"]["python"]
    assert record["results"] == json.loads((tmp_path / "benchmark.json").read_text())


def test_benchmark_memory_section_measures_run_py_processes(tmp_path, capsys):
    """Each run is run.py in a process of its own: its peak resident memory (torch alone holds
    hundreds of MiB) and what it wrote (metrics, figures, events) are reported per duration."""
    code = benchmark.main(["--section", "memory", "--memory-durations", "0.02", "0.05", "--memory-seeds", "2",
                           "--out", str(tmp_path), "--record", str(tmp_path / "records")])
    assert code == 0
    (result,) = json.loads((tmp_path / "benchmark.json").read_text())
    rows = result["rows"]
    assert [(r["duration_s"], r["samples"], r["num_seeds"]) for r in rows] == [(0.02, 20, 2), (0.05, 50, 2)]
    assert all(r["peak_rss_mib"] > 100 and r["written_mib"] > 0.01 and r["path"] == "fused" for r in rows)
    assert rows[0]["rss_ratio_to_first"] == 1.0
    assert rows[1]["rss_ratio_to_first"] == rows[1]["peak_rss_mib"] / rows[0]["peak_rss_mib"]
    table = (tmp_path / "benchmark.md").read_text()
    assert "| 0.05 | 50 |" in table and "peak RSS" in capsys.readouterr().out


def test_the_networks_section_builds_each_network_from_empty_caches(tmp_path, monkeypatch):
    """One network (the paper's) at 8 seeds: its learned weights, the flops of its products (forward
    6 x 9 + 6 x 3 multiply-adds, the VJP's outer product 6 x 3, 2 flops each), a build and a rate."""
    monkeypatch.setattr(benchmark, "NETWORKS", benchmark.NETWORKS[:1])
    code = benchmark.main(["--section", "networks", "--network-seeds", "8", "--network-seconds", "0.05",
                           "--repeats", "1", "--out", str(tmp_path), "--record", str(tmp_path / "records")])
    assert code == 0
    (result,) = json.loads((tmp_path / "benchmark.json").read_text())
    (row,) = result["rows"]
    assert row["learned_parameters"] == 6 * 3 + 3 and row["product_flops_per_sample"] == 2 * (6 * 9 + 6 * 3 + 6 * 3)
    assert row["kernel"] == "built" and row["build_s"] > 0 and row["samples_per_s"] > 0 and row["diverged"] == 0
    assert row["samples"] >= 50  # at least the probe's: long enough for a rate
    assert 0 < row["peak_share"] < 1 and result["setup"]["flops_per_s"] > 0
    assert result["setup"]["threads"] == 1  # B = 8: one thread
    each = result["setup"]["measured_flops_per_s_each"]  # before the network and after it; the highest counts
    assert len(each) == 2 and min(each) > 0 and result["setup"]["measured_flops_per_s"] == max(each)
    for floor in (row["floor_kernel_passes"], row["floor_fewest_passes"]):
        assert floor["samples_per_s"] > 0 and floor["peak_share"] == pytest.approx(
            floor["samples_per_s"] * row["product_flops_per_sample"] / result["setup"]["measured_flops_per_s"])
    table = (tmp_path / "benchmark.md").read_text()
    assert "| the paper's RBF-like network (6 hidden) | 21 |" in table and "| 0 of 8 |" in table
    assert "traffic floor, the kernel's 4 passes" in table and "measured on 1 threads" in table


def test_the_peak_kernel_does_every_multiply_add():
    """Each chain j of every thread holds a = j m^k + c (m^k − 1)/(m − 1) after k steps a ← a m + c:
    the compiler kept every multiply-add the peak is counted from."""
    got = roofline.peak_values(9, threads=2, m=2.0, c=1.0)
    chains = torch.arange(roofline.ACCUMULATORS, dtype=torch.float64)[None, :, None]
    assert torch.equal(got, (chains * 2.0**9 + (2.0**9 - 1)).expand_as(got))
    assert roofline.measured_peak(1, seconds=0.05, repeats=1) > 0


def test_the_traffic_kernel_moves_the_arrays_through_its_passes():
    """A pass reading W and M and writing their sum into both doubles them every sample; a pass
    that only reads leaves them as they were and sums them into the output."""
    width, groups, elements = cpu_kernel.vector_width("double"), 3, 2 * roofline.CHAINS
    arrays = torch.cat([torch.full((groups, 1, elements, width), 1.0), torch.full((groups, 1, elements, width), 2.0)],
                       1).double().reshape(-1)
    out = torch.zeros(groups * width, dtype=torch.float64)
    roofline.traffic_kernel((((0, 1), (0, 1)),), elements)(arrays, out, groups, 3, 1)
    assert torch.equal(arrays, torch.full_like(arrays, 3.0 * 2**2))
    roofline.traffic_kernel((((0,), ()), ((1,), ())), elements)(arrays, out, groups, 2, 2)
    assert torch.equal(arrays, torch.full_like(arrays, 12.0))
    torch.testing.assert_close(out, torch.full_like(out, 2 * 2 * elements * 12.0 * 1e-300), rtol=1e-12, atol=0)
    assert roofline.traffic_floor(roofline.EXACT_PASSES, 21, 8, 1, seconds=0.02, repeats=1) > 0


def test_the_readme_benchmark_tables_are_the_committed_records():
    """Every benchmark block of the documentation (README and docs/) is what --readme generates
    from benchmarks/results/, and names the record it comes from."""
    blocks = {}
    for page in docs_pages.pages():
        blocks.update(records.readme_blocks(page.read_text()))
    assert {"throughput", "networks", "memory", "targets", "reproduce", "grid"} <= set(blocks)
    for name, content in blocks.items():
        assert content == records.block(name), f"the documentation's {name} block differs from its record: " \
                                               "python -m benchmarks.benchmark --readme"
        named = [p for p in records.RESULTS.glob("*.json") if f"benchmarks/results/{p.name}" in content]
        assert named, f"the {name} block names no committed record"


def test_benchmark_rejects_bad_arguments(tmp_path, capsys):
    recorded = ["--out", str(tmp_path), "--record", str(tmp_path / "records")]
    assert benchmark.main(["--repeats", "0", *recorded]) == 2
    assert benchmark.main(["--memory-durations", "10", "-1", *recorded]) == 2
    assert capsys.readouterr().err.startswith("error:")


def test_mujoco_model_from_the_same_urdf_matches_ours():
    """The benchmark's MuJoCo peer simulates the same arm: its M(q) and C q̇ + G agree with ours
    (and so with Pinocchio) up to the 1e-9 kg m² MuJoCo needs for a slender rod's axial moment."""
    pytest.importorskip("mujoco")
    from benchmarks import throughput

    check = throughput.mujoco_matches(samples=8)
    assert check["max_mass_matrix_difference"] < 1e-7
    assert check["max_bias_difference"] < 1e-6


def test_benchmark_throughput_section_fills_every_row(tmp_path, capsys):
    pytest.importorskip("mujoco")
    code = benchmark.main(["--section", "throughput", "--batch-sizes", "2", "--seconds", "0.02", "--dtypes", "float64",
                           "--max-python-seeds", "2", "--out", str(tmp_path), "--record", str(tmp_path / "records")])
    assert code == 0
    (result,) = json.loads((tmp_path / "benchmark.json").read_text())
    rows = result["rows"]
    methods = [r["method"] for r in rows]
    # neurosmc: (SMC, neuro-SMC) x (fast, fast observed as run.py, eager); four peers
    assert len(methods) == 6 + 4
    assert {"neurosmc neuro-SMC fast float64 observed", "neurosmc SMC fast float64 observed"} <= set(methods)
    assert all(r["path"] == "fused" for r in rows if " fast " in r["method"])
    assert {"MuJoCo rollout RK4 (open loop)", "MuJoCo + Python SMC", "Pinocchio abaInParallel + NumPy SMC",
            "Python/NumPy one seed"} <= set(methods)
    assert all(r["samples_per_s"] > 0 for r in rows)
    best = max(r["samples_per_s"] for r in rows if r["method"].startswith("neurosmc"))
    assert max(r["ratio_to_best_neurosmc_f64"] for r in rows if r["method"].startswith("neurosmc")) == 1.0
    for r in rows:
        assert r["ratio_to_best_neurosmc_f64"] == pytest.approx(r["samples_per_s"] / best)
    fast = [r for r in rows if "fast" in r["method"]]
    assert any(r["compile_s"] > 0 for r in fast)  # compiled once, reported on its own
    table = (tmp_path / "benchmark.md").read_text()
    assert table.count("\n| 2 |") == len(rows) and "MuJoCo's model against ours" in table
    assert (tmp_path / "throughput.png").stat().st_size > 10_000
    assert "samples/s" in capsys.readouterr().out


def test_peer_loops_run_the_same_closed_loop(monkeypatch):
    """The Pinocchio and one-seed NumPy loops end where neurosmc's SMC does after 40 samples; MuJoCo's
    Python loop does too once friction is off (with friction its Coulomb term is updated once per
    plant step rather than at every RK4 stage, which sliding mode amplifies)."""
    pytest.importorskip("mujoco")
    import numpy as np
    import torch

    from benchmarks import throughput

    num_samples = 40
    _, reference = throughput.reference_arrays(num_samples)
    ours = np.array(throughput.neurosmc_rate("smc", False, torch.float64, 2, num_samples)["final_q"])
    assert np.abs(ours - throughput.PAPER_Q0).max() > 1e-3  # the arm moved: the comparison has teeth
    pin = throughput.pinocchio_rate(2, num_samples, reference, 1)["final_q"]
    one_seed = throughput.numpy_one_seed_rate(num_samples, reference)["final_q"]
    np.testing.assert_allclose(pin, ours, rtol=0, atol=1e-9)
    np.testing.assert_allclose(one_seed, ours, rtol=0, atol=1e-9)
    monkeypatch.setattr(throughput, "K1", 0.0)
    monkeypatch.setattr(throughput, "K2", 0.0)
    pin_frictionless = throughput.pinocchio_rate(2, num_samples, reference, 1)["final_q"]
    mujoco_frictionless = throughput.mujoco_python_smc_rate(2, num_samples, reference, 2)["final_q"]
    np.testing.assert_allclose(mujoco_frictionless, pin_frictionless, rtol=0, atol=1e-9)
    assert np.abs(np.array(pin_frictionless) - pin).max() > 1e-6  # friction did matter above


def test_benchmark_gpu_without_a_gpu_is_one_error_line(tmp_path, capsys):
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has a GPU")
    assert benchmark.main(["--section", "throughput", "--gpu", "yes", "--out", str(tmp_path),
                           "--record", str(tmp_path / "records")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --gpu yes") and err.count("\n") == 1
    assert not (tmp_path / "benchmark.md").exists()


def test_the_baselines_section_runs_each_baseline_beside_smc_fused():
    from benchmarks.benchmark import BASELINES, baselines_section
    from benchmarks.render import baselines_markdown

    result = baselines_section(2, 1, echo=lambda line: None)
    rows = {row["controller"]: row for row in result["rows"]}
    assert list(rows) == ["smc", *BASELINES] and rows["smc"]["ratio_to_smc"] == 1.0
    assert all(row["samples_per_s"] > 0 for row in rows.values())
    table = baselines_markdown(result)
    assert "| tde |" in table and "≥ 70% of SMC's" in table and "≥ 1e+06 samples/s" in table
