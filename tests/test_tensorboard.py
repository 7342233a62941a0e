"""The TensorBoard logger, read back through a real TensorBoard server's HTTP API."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(port: int, path: str, **params):
    query = f"?{urllib.parse.urlencode(params)}" if params else ""
    with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}{query}", timeout=10) as response:
        return json.loads(response.read())


@pytest.fixture(scope="module")
def logged_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tb") / "run"
    cmd = [sys.executable, str(ROOT / "experiments" / "run.py"), f"hydra.run.dir={out}", "controller=nsmc",
           "sim.duration=0.05", "sim.num_seeds=4", "logger.every=5", "logger.seeds_shown=[0,2]"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=out.parent)
    assert proc.returncode == 0, proc.stderr
    return out


def test_tensorboard_server_serves_the_logged_scalars(logged_run):
    tensorboard = Path(sys.executable).with_name("tensorboard")
    port = _free_port()
    server = subprocess.Popen(
        [str(tensorboard), "--logdir", str(logged_run.parent), "--host", "127.0.0.1", "--port", str(port),
         "--load_fast", "false", "--reload_interval", "1"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 90
        tags = {}
        while time.monotonic() < deadline:
            try:
                tags = _get(port, "/data/plugin/scalars/tags")
                if tags.get("run"):
                    break
            except OSError:
                pass
            time.sleep(1)
        assert "run" in tags, f"TensorBoard listed no run: {tags}"
        assert "run" in _get(port, "/data/runs")
        run_tags = set(tags["run"])
        for expected in ("tracking/joint_error/joint1/mean", "tracking/joint_error/joint3/p95",
                         "tracking/cartesian_error/p05", "control/tau/joint2/seed2", "control/switching/joint1/mean",
                         "control/s/joint3/mean", "network/q_n/joint2/seed0", "network/update_norm/mean",
                         "network/weight_norm/mean", "final/rms_cartesian_error"):
            assert expected in run_tags, f"{expected} missing from {sorted(run_tags)[:10]}..."
        assert "control/tau/joint2/seed1" not in run_tags  # only the seeds asked for
        steps = _get(port, "/data/plugin/scalars/scalars", run="run", tag="tracking/joint_error/joint1/mean")
        assert [row[1] for row in steps] == [0, 5, 10, 15, 20, 25, 30, 35, 40, 45]  # every 5 of 50 samples
        final = _get(port, "/data/plugin/scalars/scalars", run="run", tag="final/rms_cartesian_error")
        metrics = json.loads((logged_run / "metrics.json").read_text())
        assert final[0][2] == pytest.approx(metrics["rms_cartesian_error"]["mean"], rel=1e-6)
        images = _get(port, "/data/plugin/images/tags")
        assert {"figures/tracking", "figures/compensation"} <= set(images["run"])
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=30)


def test_hparams_are_in_the_run_directory_itself(logged_run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    assert not [p for p in logged_run.iterdir() if p.is_dir() and p.name != ".hydra"]  # no timestamped sub-run
    acc = EventAccumulator(str(logged_run), size_guidance={"tensors": 0})
    acc.Reload()
    plugins = acc.PluginTagToContent("hparams")
    assert "_hparams_/experiment" in plugins and "_hparams_/session_start_info" in plugins
    start = plugins["_hparams_/session_start_info"]
    assert b"logger.every" in start and b"controller" in start


def test_fast_checksums_equal_tensorboards_own():
    """The C CRC-32C the logger hands tensorboard's record writer gives its pure-Python checksums."""
    from tensorboard.compat.tensorflow_stub.pywrap_tensorflow import masked_crc32c
    from tensorboard.summary.writer import record_writer

    from neurosmc.loggers import tensorboard as tb

    crc = pytest.importorskip("google_crc32c")
    if crc.implementation != "c":
        pytest.skip("google-crc32c without its C extension: the logger keeps tensorboard's own")
    for size in (0, 1, 12, 1000, 5000):
        data = os.urandom(size)
        assert tb._masked_crc32c(data) == masked_crc32c(data)
    assert tb.use_fast_checksums() is True
    assert record_writer.masked_crc32c is tb._masked_crc32c


def test_the_band_equals_numpys_mean_and_quantiles():
    """The logger's C++ band against NumPy: ties (a switching term takes three values), constant
    rows, a handful of seeds, thousands of seeds, and a NaN (NaN, as NumPy)."""
    import numpy as np
    import torch

    from neurosmc.loggers.band import mean_and_band

    rng = np.random.default_rng(0)
    cases = [rng.choice([-100.0, 0.0, 100.0], size=(40, 1024)), rng.choice([-1.0, 1.0], size=(3, 5000)),
             np.full((3, 2000), 7.0), rng.normal(size=(7, 3)), rng.normal(size=(4, 2)), rng.normal(size=(4, 1)),
             np.round(rng.normal(size=(10, 5000)), 1), rng.standard_cauchy(size=(6, 777))]
    for values in cases:
        got = mean_and_band(torch.tensor(values), 0.05, 0.95, threads=2)
        expected = np.stack([values.mean(1), *np.quantile(values, (0.05, 0.95), axis=1)], 1)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    values = rng.normal(size=(3, 1000))
    values[1, 5] = np.nan
    got = mean_and_band(torch.tensor(values))
    assert np.isnan(got[1]).all() and np.isfinite(got[[0, 2]]).all()
