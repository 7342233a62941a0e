"""The benchmark script runs and writes its table (timings are not asserted: machines are noisy)."""

from __future__ import annotations

import json

from experiments import benchmark


def test_benchmark_logging_section_writes_table(tmp_path, capsys):
    code = benchmark.main(["--section", "logging", "--duration", "0.01", "--num-seeds", "2", "--repeats", "1",
                           "--every", "5", "--out", str(tmp_path)])
    assert code == 0
    results = json.loads((tmp_path / "benchmark.json").read_text())
    rows = results[0]["rows"]
    assert [r["variant"] for r in rows] == ["no logger", "tensorboard, every 5"]
    assert all(r["median_s"] > 0 for r in rows) and rows[0]["overhead"] == 0.0
    assert "| tensorboard, every 5 |" in (tmp_path / "benchmark.md").read_text()
    assert "overhead" in capsys.readouterr().out


def test_benchmark_rejects_bad_arguments(tmp_path, capsys):
    assert benchmark.main(["--repeats", "0", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("error:")
