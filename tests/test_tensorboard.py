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
                         "network/weight_norm/mean", "stability/lyapunov/mean", "stability/margin/p05",
                         "final/rms_cartesian_error"):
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


def _numpy_band(values, active=None):
    """(R, C, S) -> (R, 3, C): NumPy's mean and 5/95% quantiles over the active seeds of each row."""
    import numpy as np

    out = np.empty((values.shape[0], 3, values.shape[1]))
    for r, row in enumerate(values):
        if active is not None and active[r].any():
            row = row[:, active[r]]
        out[r] = np.stack([row.mean(1), *np.quantile(row, (0.05, 0.95), axis=1)])
    return out


def test_the_band_follows_quantities_over_logged_samples_exactly():
    """The band that starts from where the quantiles were: quantities that drift, jump, tie across
    a quantile (a switching term) and hold still; seeds that diverge; a table read in place as a
    strided view of a wider buffer (the fused loop's tap buffer); blocks one after another."""
    import numpy as np
    import torch

    from neurosmc.loggers.band import SeedBand

    rng = np.random.default_rng(1)
    rows, seeds = 60, 1000
    drift = np.cumsum(rng.normal(scale=0.02, size=(rows, 1, seeds)), 0) + rng.normal(size=(1, 1, seeds))
    jumps = drift + np.where(np.arange(rows)[:, None, None] % 17 == 0, 5.0, 0.0)
    fraction = np.linspace(0.02, 0.2, rows)[:, None, None]  # the share of +100 crosses 5%
    switching = np.where(rng.random((rows, 1, seeds)) < fraction, 100.0, -100.0)
    still = np.full((rows, 1, seeds), 3.0)
    heavy = rng.standard_cauchy(size=(rows, 1, seeds))
    values = np.concatenate([drift, jumps, switching, still, heavy], 1)  # (R, 5, S)
    active = np.ones((rows, seeds), dtype=bool)
    active[20:, :40] = False  # 40 seeds diverge at row 20
    active[50:] = False  # then all of them: the statistics of every seed
    buffer = torch.zeros(rows, 7, seeds + 8, dtype=torch.float64)  # wider rows and columns, as the tap buffer
    buffer[:, 1:6, :seeds] = torch.from_numpy(values)
    buffer[:, 6, :seeds] = torch.from_numpy(active.astype(np.float64))
    band = SeedBand(5)
    got = np.concatenate([band(buffer[r0:r0 + 15, 1:6, :seeds], buffer[r0:r0 + 15, 6, :seeds], threads=2)
                          for r0 in range(0, rows, 15)])
    np.testing.assert_allclose(got, _numpy_band(values, active), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="active must be"):
        SeedBand(5)(buffer[:4, 1:6, :seeds], buffer[:3, 6, :seeds])
    few = SeedBand(5)(torch.from_numpy(values[:, :, :7].copy()))  # a handful of seeds, no mask
    np.testing.assert_allclose(few, _numpy_band(values[:, :, :7]), rtol=1e-12, atol=1e-12)


def test_event_records_are_tensorboards_own_bytes(tmp_path):
    """The C++ event records: byte for byte what tensorboard's record writer writes for the same
    events, and read back by TensorBoard's event loader."""
    import io

    import numpy as np
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    from tensorboard.summary.writer.record_writer import RecordWriter

    from neurosmc.loggers import event_records as er
    from neurosmc.loggers import tensorboard as tb

    if not er.available():
        pytest.skip("no C++ tool chain: the logger writes through tensorboard's record writer")
    logger = tb.TensorBoardLogger("unused", seeds_shown=[0, 1])
    logger._shown = [0, 1]
    names = ["tracking/joint_error/joint1", "tracking/cartesian_error"]
    template, offsets = logger._events(names)
    rng = np.random.default_rng(0)
    values = rng.normal(size=(6, len(offsets))).astype("<f4")
    steps = np.array([0, 1, 127, 128, 300000, 2**40])  # steps of one to six varint bytes
    block = er.event_records(values, offsets, template, steps, 1765000000.25)
    stream = io.BytesIO()
    writer = RecordWriter(stream)
    for step, row in zip(steps.tolist(), values, strict=True):
        summary = template.copy()
        summary[(offsets[:, None] + np.arange(4)).reshape(-1)] = row.view(np.uint8)
        writer.write(tb.event_bytes(1765000000.25, step, summary.tobytes()))
    assert block == stream.getvalue()
    from tensorboard.compat.proto.event_pb2 import Event
    from tensorboard.compat.proto.summary_pb2 import Summary

    for step in (0, 1, 2**40):  # the hand-written event bytes parse as protobuf's own Event
        event = Event.FromString(tb.event_bytes(1765000000.25, step, template.tobytes()))
        assert event == Event(wall_time=1765000000.25, step=step, summary=Summary.FromString(template.tobytes()))
    (tmp_path / "events.out.tfevents.0.test").write_bytes(block)
    scalars = EventAccumulator(str(tmp_path)).Reload().Scalars("tracking/cartesian_error/p05")
    assert [s.step for s in scalars] == steps.tolist()
    np.testing.assert_array_equal([s.value for s in scalars], values[:, 3])  # mean of both, then p05 of the first
    assert scalars[0].wall_time == 1765000000.25



def test_the_logger_without_its_cpp_routines_writes_the_same_scalars(tmp_path, monkeypatch):
    """Where the C++ band and event records cannot be built, NumPy and tensorboard's record writer
    give the same scalars (to float32 round-off), diverged seeds left out of the statistics."""
    import numpy as np
    import torch
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from neurosmc.loggers import band, event_records
    from neurosmc.loggers import tensorboard as tb

    rng = np.random.default_rng(3)
    rows, seeds = 8, 300
    derived = torch.from_numpy(rng.normal(size=(rows, 4, seeds)))
    active = torch.ones(rows, seeds, dtype=torch.bool)
    active[5:, :30] = False
    records = {"index": torch.arange(rows) * 10, "derived": derived, "active": active,
               "columns": [("joint_error", 3), ("cartesian_error", 1)]}

    def logged(directory):
        logger = tb.TensorBoardLogger(directory, every=10, seeds_shown=[0, 7])
        logger.start(rows * 10, seeds, 3)
        logger.on_records(records)
        logger.close()
        accumulator = EventAccumulator(str(directory)).Reload()
        return {tag: [s.value for s in accumulator.Scalars(tag)] for tag in accumulator.Tags()["scalars"]}

    fast = logged(tmp_path / "fast")
    monkeypatch.setattr(band, "_kernel", lambda: None)
    monkeypatch.setattr(event_records, "_kernel", lambda: None)
    slow = logged(tmp_path / "slow")
    assert fast.keys() == slow.keys() and "tracking/cartesian_error/p95" in fast and len(fast) == 4 * 5 + 1
    for tag, values in fast.items():
        np.testing.assert_allclose(values, slow[tag], rtol=1e-6, atol=1e-7, err_msg=tag)
    assert fast["tracking/diverged"] == [0.0] * 5 + [30.0] * 3
    kept = derived[6, 3][active[6]].numpy()
    assert fast["tracking/cartesian_error/p05"][6] == pytest.approx(np.quantile(kept, 0.05), rel=1e-6)
    assert fast["tracking/joint_error/joint2/seed7"] == pytest.approx(derived[:, 1, 7].tolist(), rel=1e-6)
