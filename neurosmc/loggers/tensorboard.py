"""A TensorBoard observer of the closed loop: scalars over simulated time, figures, hparams.

Each logged quantity q (over the seeds) becomes the scalars ``<tag>/mean``, ``<tag>/p05`` and
``<tag>/p95`` (a 5–95% band) and ``<tag>/seed<b>`` for a few individual seeds; the step is the
control-sample index. Everything goes into the one directory given (the run's own), so the
HParams dashboard compares the jobs of a sweep when pointed at the sweep directory.

A logged sample is cheap next to the fused loop's ten samples of every seed only if every step is:
the logger's tap derives what it shows (|e|, ‖x_d − x‖, ...: :func:`logged_quantities`) inside the
kernel, which stores only those, seeds last; the mean and band over the seeds come from a C++
routine that reads that buffer in place and starts each quantile from where it was at the last
logged sample (:mod:`neurosmc.loggers.band`); a block's events are one serialized template with its
floats written in, framed as TFRecords by a C++ routine (:mod:`neurosmc.loggers.event_records`),
and written in this thread (:class:`EventFile`). Without the C++ tool chain tensorboard's own
record writer writes them; without TensorFlow it checksums every record (CRC-32C) in pure Python,
about 0.8 ms an event, so when the ``google-crc32c`` C extension is installed (a dependency),
:func:`use_fast_checksums` points the record writer at it: the same checksums (tested), the same
files.
"""

from __future__ import annotations

import itertools
import os
import socket
import struct
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from tensorboard.compat.proto.event_pb2 import Event
from tensorboard.compat.proto.summary_pb2 import Summary
from tensorboard.summary.writer.record_writer import RecordWriter
from torch.utils.tensorboard.summary import hparams as hparams_summary
from torch.utils.tensorboard.summary import image as image_summary
from torch.utils.tensorboard.summary import scalar as scalar_summary

from neurosmc.codegen.cpu_kernel import available_cores
from neurosmc.loggers import tags
from neurosmc.loggers.band import SeedBand
from neurosmc.loggers.csv_file import ScalarsCsv
from neurosmc.loggers.event_records import event_records
from neurosmc.metrics.tracking import cartesian_error
from neurosmc.simulation.observers import Sample, Tap


def _masked_crc32c(data: bytes) -> int:
    """The masked CRC-32C of a TFRecord (as tensorboard's own), on the C implementation."""
    import google_crc32c

    x = google_crc32c.value(data)
    return ((((x >> 15) | (x << 17)) & 0xFFFFFFFF) + 0xA282EAD8) & 0xFFFFFFFF


def use_fast_checksums() -> bool:
    """Make tensorboard's record writer checksum with google-crc32c's C code (process-wide, once);
    False (and nothing changed) without the C extension."""
    try:
        import google_crc32c
    except ImportError:
        return False
    if google_crc32c.implementation != "c":
        return False
    from tensorboard.summary.writer import record_writer

    record_writer.masked_crc32c = _masked_crc32c
    return True


_TAGS = {"joint_error": tags.JOINT_ERROR, "tau": tags.TORQUE, "switching": tags.SWITCHING,
         "surface": tags.SURFACE, "q_n": tags.COMPENSATION, "cartesian_error": tags.CARTESIAN_ERROR,
         "update_norm": tags.UPDATE_NORM, "weight_norm": tags.WEIGHT_NORM, "lyapunov": tags.LYAPUNOV,
         "margin": tags.MARGIN}  # quantity -> tag (per joint: {j})


def logged_quantities(sample: Sample) -> dict[str, torch.Tensor]:
    """What the logger shows of a sample, per seed ((B, n) or (B,)): the derive of its tap, so
    the fused kernel computes it and stores only these."""
    out = {"joint_error": sample.true_error.abs(), "tau": sample.control.tau,
           "switching": sample.control.switching, "surface": sample.control.surface}
    if sample.q_n is not None:
        out["q_n"] = sample.q_n
    if sample.position_d is not None:
        out["cartesian_error"] = cartesian_error(sample.position, sample.position_d)
    if sample.update_norm is not None:
        out["update_norm"], out["weight_norm"] = sample.update_norm, sample.weight_norm
    if sample.lyapunov is not None:  # the stability monitors (neurosmc.simulation.stability)
        out["lyapunov"], out["margin"] = sample.lyapunov, sample.margin
    return out


def _varint(value: int) -> bytes:
    out = bytearray()
    while True:
        byte, value = value & 0x7F, value >> 7
        if value:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def event_bytes(wall_time: float, step: int, summary: bytes) -> bytes:
    """The wire bytes of an ``Event`` (wall_time = 1, a double; step = 2, an int64 >= 0; summary =
    5, a message) holding the serialized ``summary``, written directly: protobuf's own parse and
    serialize of a summary of a hundred scalars costs more than their statistics."""
    return b"\x09" + struct.pack("<d", wall_time) + b"\x10" + _varint(step) + b"\x2a" + _varint(len(summary)) + summary


_FILES = itertools.count()


class EventFile:
    """One TensorBoard event file, written in the calling thread with tensorboard's own record
    writer and protos. (tensorboard's writer hands every event to a thread of its own through a
    queue; handing one over costs more than building it, on every logged sample.)"""

    def __init__(self, directory: Path):
        name = f"events.out.tfevents.{int(time.time()):010d}.{socket.gethostname()}.{os.getpid()}.{next(_FILES)}"
        self.path = Path(directory) / name
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed by close()
        self._records = RecordWriter(self._file)
        self.write(Event(wall_time=time.time(), file_version="brain.Event:2"))

    def write(self, event: Event | bytes) -> None:
        """An Event, or its serialized bytes."""
        self._records.write(event if isinstance(event, bytes) else event.SerializeToString())

    def write_records(self, records: bytes) -> None:
        """Records already framed (:func:`neurosmc.loggers.event_records.event_records`)."""
        self._file.write(records)

    def add_summary(self, summary: Summary, step: int | None = None) -> None:
        event = Event(wall_time=time.time(), summary=summary)
        if step is not None:
            event.step = int(step)
        self.write(event)

    def flush(self) -> None:
        self._records.flush()

    def close(self) -> None:
        if not self._records.closed:
            self._records.close()


class TensorBoardLogger:
    """A tap observer of the closed loop (:mod:`neurosmc.simulation.observers`): every ``every``-th
    sample of every seed, handed over in blocks (by the fused kernel, without one call per sample).

    Args:
        log_dir: the run directory to write event files into.
        every: log every k-th control sample.
        seeds_shown: batch indices of the seeds logged individually.
        csv: also write the same scalars to ``scalars.csv`` in ``log_dir``
            (:class:`~neurosmc.loggers.csv_file.ScalarsCsv`).
    """

    def __init__(self, log_dir: str | Path, every: int = 10, seeds_shown: Sequence[int] = (0, 1, 2),
                 csv: bool = False):
        if int(every) < 1:
            raise ValueError(f"logger every must be a positive number of samples, got {every}")
        self.log_dir = Path(log_dir)
        self.every = int(every)
        self.seeds_shown = list(seeds_shown)
        self.writer: EventFile | None = None
        self.csv = ScalarsCsv(self.log_dir / "scalars.csv") if csv else None
        self._band: SeedBand | None = None

    def start(self, num_samples: int, batch: int, n_joints: int) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        use_fast_checksums()
        if self.writer is None:
            self.writer = EventFile(self.log_dir)
        self._shown = [b for b in self.seeds_shown if 0 <= b < batch]
        self._threads = available_cores()

    def tap(self) -> Tap:
        return Tap(fields=("active",), every=self.every, derive=logged_quantities)

    def _stats(self, records: dict) -> tuple[np.ndarray, list[str]]:
        """The values of each logged sample's event, (R, 3 + shown, C): the mean, p05 and p95 over the
        active seeds (all seeds when none is), then the shown seeds, of the C logged scalars; and
        the scalars' names."""
        table, columns = records["derived"], records["columns"]  # (R, C, S), seeds contiguous
        names = [_TAGS[name].format(j=j + 1) for name, size in columns for j in range(size)]
        if self._band is None or self._band.quantities != len(names):
            self._band = SeedBand(len(names), 0.05, 0.95)
        active = records["active"]
        mask = None if bool(active.all()) else active.to(torch.float64)
        threads = self._threads if table.shape[2] >= 256 else 1  # a parallel region costs more than a few seeds
        stats = self._band(table, mask, threads)
        shown = table[:, :, self._shown].to(torch.float64).transpose(1, 2).numpy()  # (R, shown, C)
        return np.concatenate([stats, shown], 1), names

    def tag_list(self, names: list[str]) -> list[str]:
        """Every scalar tag of a logged sample, in the order of its values: each quantity's
        ``mean``, ``p05``, ``p95`` and ``seed<b>``, then ``tracking/diverged``."""
        labels = [tags.MEAN, tags.LOW, tags.HIGH] + [f"seed{b}" for b in self._shown]
        return [f"{name}/{label}" for label in labels for name in names] + [tags.DIVERGED]

    def _events(self, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """The serialized Summary of one logged sample with every tag, as a template, and the byte
        offsets of its float values (protobuf writes a float field as its tag byte and 4 bytes)."""
        tag_list = self.tag_list(names)
        marker = np.float32(1.0).tobytes()
        template = Summary(value=[Summary.Value(tag=t, simple_value=1.0) for t in tag_list]).SerializeToString()
        offsets = [i + 1 for i in range(len(template) - 4) if template[i] == 0x15 and template[i + 1: i + 5] == marker]
        if len(offsets) != len(tag_list):  # a tag holding those bytes: cannot happen with printable tags
            raise ValueError("could not lay out the TensorBoard event template")
        return np.frombuffer(template, dtype=np.uint8).copy(), np.asarray(offsets)

    def on_records(self, records: dict) -> None:
        stats, names = self._stats(records)  # (R, 3 + shown, C)
        key = tuple(names)
        if key != getattr(self, "_tag_key", None):  # the template, built once per layout
            self._tag_key = key
            self._tags = self.tag_list(names)
            self._template, self._offsets = self._events(names)
        rows = stats.shape[0]
        diverged = (~records["active"]).sum(1, keepdim=True).numpy()
        values = np.concatenate([stats.reshape(rows, -1), diverged], 1).astype("<f4")
        steps = records["index"].numpy()
        # one event per logged sample carrying every scalar: far cheaper than one event per scalar
        block = event_records(values, self._offsets, self._template, steps, time.time())
        if block is not None:
            self.writer.write_records(block)
        else:  # without the C++ routine: the same events through tensorboard's record writer
            events = np.tile(self._template, (rows, 1))
            columns = (self._offsets[:, None] + np.arange(4)).reshape(-1)
            events[:, columns] = values.view(np.uint8).reshape(rows, -1)  # every float of every row at once
            for index, summary in zip(steps.tolist(), events, strict=True):
                self.writer.write(event_bytes(time.time(), index, summary.tobytes()))
        self.writer.flush()  # a dashboard open during the run sees each block
        if self.csv is not None:
            self.csv.write(self._tags, steps, values)

    def log_figures(self, figures: dict[str, Path]) -> None:
        """PNG files as images, tagged ``figures/<name>``."""
        import matplotlib.image as mpimg

        for name, path in figures.items():
            image = mpimg.imread(str(path))[..., :3].copy()  # (H, W, 3) floats in [0, 1]
            self.writer.add_summary(image_summary(f"figures/{name}", image, dataformats="HWC"))
        self.writer.flush()

    def log_hparams(self, hparams: dict, metrics: dict[str, float]) -> None:
        """The job's hyperparameters and final metrics, in this run's own directory."""
        clean = {k: (v if isinstance(v, (int, float, str, bool)) else str(v)) for k, v in hparams.items()}
        finite = {k: float(v) for k, v in metrics.items() if v is not None}
        for summary in hparams_summary(clean, finite):
            self.writer.add_summary(summary)
        for k, v in finite.items():
            self.writer.add_summary(scalar_summary(k, v), 0)
        self.writer.flush()

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
        if self.csv is not None:
            self.csv.close()
