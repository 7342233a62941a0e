"""A TensorBoard observer of the closed loop: scalars over simulated time, figures, hparams.

Each logged quantity q (over the seeds) becomes the scalars ``<tag>/mean``, ``<tag>/p05`` and
``<tag>/p95`` (a 5–95% band) and ``<tag>/seed<b>`` for a few individual seeds; the step is the
control-sample index. Everything goes into the one directory given (the run's own), so the
HParams dashboard compares the jobs of a sweep when pointed at the sweep directory.

A logged sample is cheap next to the fused loop's ten samples of every seed only if every step is:
the samples come in blocks (a tap, :mod:`neurosmc.simulation.observers`); the mean and band over
the seeds come from a C++ routine (:mod:`neurosmc.loggers.band`); the event of a sample is one
serialized template with its floats written in for a whole block at once; the file is written in
this thread (:class:`EventFile`, with tensorboard's record writer and protos). Without TensorFlow,
tensorboard's record writer checksums every record (CRC-32C) in pure Python, about 0.8 ms an
event; when the ``google-crc32c`` C extension is installed (a dependency), :func:`use_fast_checksums`
points the record writer at it: the same checksums (tested), the same files.
"""

from __future__ import annotations

import itertools
import os
import socket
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

from neurosmc.loggers import tags
from neurosmc.loggers.band import mean_and_band
from neurosmc.simulation.fused_loop import available_cores
from neurosmc.simulation.observers import Tap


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


_FIELDS = ("e", "tau", "switching", "surface", "q_n", "position", "position_d", "update_norm", "weight_norm",
           "active")


_FILES = itertools.count()


class EventFile:
    """One TensorBoard event file, written in the calling thread with tensorboard's own record
    writer and protos. (tensorboard's writer hands every event to a thread of its own through a
    queue; handing one over costs more than building it, on every logged sample.)"""

    def __init__(self, directory: Path):
        name = f"events.out.tfevents.{int(time.time()):010d}.{socket.gethostname()}.{os.getpid()}.{next(_FILES)}"
        self.path = Path(directory) / name
        self._records = RecordWriter(open(self.path, "wb"))  # noqa: SIM115 - closed by close()
        self.write(Event(wall_time=time.time(), file_version="brain.Event:2"))

    def write(self, event: Event) -> None:
        self._records.write(event.SerializeToString())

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
    """

    def __init__(self, log_dir: str | Path, every: int = 10, seeds_shown: Sequence[int] = (0, 1, 2)):
        if int(every) < 1:
            raise ValueError(f"logger every must be a positive number of samples, got {every}")
        self.log_dir = Path(log_dir)
        self.every = int(every)
        self.seeds_shown = list(seeds_shown)
        self.writer: EventFile | None = None

    def start(self, num_samples: int, batch: int, n_joints: int) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        use_fast_checksums()
        if self.writer is None:
            self.writer = EventFile(self.log_dir)
        self._shown = [b for b in self.seeds_shown if 0 <= b < batch]
        self._threads = available_cores()

    def tap(self) -> Tap:
        return Tap(fields=_FIELDS, every=self.every)

    def _table(self, records: dict) -> tuple[torch.Tensor, list[str]]:
        """(R, C, S) float64 values of the C logged quantities for R samples and S seeds (seeds
        last: each quantity's seeds contiguous, as the band wants them), and their names."""
        n = records["e"].shape[-1]
        blocks = {tags.JOINT_ERROR: records["e"].abs(), tags.TORQUE: records["tau"],
                  tags.SWITCHING: records["switching"], tags.SURFACE: records["surface"]}
        if "q_n" in records:
            blocks[tags.COMPENSATION] = records["q_n"]
        singles = {}
        if "position_d" in records:  # ‖x_d − x‖ over the seeds' contiguous rows (R, 3, S)
            gap = records["position_d"][:, :, None] - records["position"].transpose(1, 2)
            singles[tags.CARTESIAN_ERROR] = gap.square().sum(1).sqrt()
        for tag, name in ((tags.UPDATE_NORM, "update_norm"), (tags.WEIGHT_NORM, "weight_norm")):
            if name in records:
                singles[tag] = records[name]
        columns = [v.transpose(1, 2) for v in blocks.values()] + [v[:, None, :] for v in singles.values()]  # (R, ·, S)
        table = torch.cat([c.detach().to("cpu", torch.float64) for c in columns], dim=1)  # one copy
        names = [template.format(j=j + 1) for template in blocks for j in range(n)] + list(singles)
        return table, names

    def _stats(self, table: torch.Tensor, active: np.ndarray) -> np.ndarray:
        """table: (R, C, S), active: (R, S) -> (R, 3 + shown, C): mean, p05, p95 over the active
        seeds (all seeds when none is), then the shown seeds."""
        rows, quantities, seeds = table.shape
        out = np.empty((rows, 3 + len(self._shown), quantities))
        out[:, 3:] = table[:, :, self._shown].numpy().transpose(0, 2, 1)
        threads = self._threads if seeds >= 256 else 1  # a parallel region costs more than a few hundred seeds
        full = active.all(1) | ~active.any(1)
        if full.any():
            picked = table if full.all() else table[torch.from_numpy(full)]
            out[full, :3] = mean_and_band(picked.reshape(-1, seeds), 0.05, 0.95, threads).reshape(
                -1, quantities, 3).transpose(0, 2, 1)
        for r in np.flatnonzero(~full):  # some seeds diverged: the statistics of the others
            good = table[r][:, torch.from_numpy(active[r])]
            out[r, :3] = mean_and_band(good, 0.05, 0.95, threads).T
        return out

    def _events(self, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """The serialized Summary of one logged sample with every tag, as a template, and the byte
        offsets of its float values (protobuf writes a float field as its tag byte and 4 bytes)."""
        labels = [tags.MEAN, tags.LOW, tags.HIGH] + [f"seed{b}" for b in self._shown]
        tag_list = [f"{name}/{label}" for label in labels for name in names] + [tags.DIVERGED]
        marker = np.float32(1.0).tobytes()
        template = Summary(value=[Summary.Value(tag=t, simple_value=1.0) for t in tag_list]).SerializeToString()
        offsets = [i + 1 for i in range(len(template) - 4) if template[i] == 0x15 and template[i + 1: i + 5] == marker]
        if len(offsets) != len(tag_list):  # a tag holding those bytes: cannot happen with printable tags
            raise ValueError("could not lay out the TensorBoard event template")
        return np.frombuffer(template, dtype=np.uint8), np.asarray(offsets)

    def on_records(self, records: dict) -> None:
        table, names = self._table(records)
        active = records["active"].cpu().numpy()
        stats = self._stats(table, active)  # (R, 3 + shown, C)
        key = tuple(names)
        if key != getattr(self, "_tag_key", None):  # the template, built once per layout
            self._tag_key = key
            self._template, self._offsets = self._events(names)
        rows = stats.shape[0]
        values = np.concatenate([stats.reshape(rows, -1), (~active).sum(1, keepdims=True)], 1).astype("<f4")
        events = np.tile(self._template, (rows, 1))
        columns = (self._offsets[:, None] + np.arange(4)).reshape(-1)
        events[:, columns] = values.view(np.uint8).reshape(rows, -1)  # every float of every row at once
        for index, event in zip(records["index"].tolist(), events, strict=True):
            # one event per logged sample carrying every scalar: far cheaper than one event per scalar
            self.writer.add_summary(Summary.FromString(event.tobytes()), index)
        self.writer.flush()  # a dashboard open during the run sees each block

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
