"""A TensorBoard observer of the closed loop: scalars over simulated time, figures, hparams.

Each logged quantity q (over the seeds) becomes the scalars ``<tag>/mean``, ``<tag>/p05`` and
``<tag>/p95`` (a 5–95% band) and ``<tag>/seed<b>`` for a few individual seeds; the step is the
control-sample index. Everything goes into the one directory given (the run's own), so the
HParams dashboard compares the jobs of a sweep when pointed at the sweep directory.

Without TensorFlow, tensorboard's record writer checksums every record (CRC-32C) in pure Python:
about 0.8 ms for one logged sample's event of some 140 scalars, more than the fast path spends on
a whole sample of a thousand seeds. When the ``google-crc32c`` C extension is installed (a dependency),
:func:`use_fast_checksums` points the record writer at it: the same checksums (tested), the same
files, a thousand times faster.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from tensorboard.compat.proto.summary_pb2 import Summary
from torch.utils.tensorboard import SummaryWriter
from torch.utils.tensorboard.summary import hparams as hparams_summary

from neurosmc.loggers import tags
from neurosmc.simulation import Sample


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


class TensorBoardLogger:
    """Args:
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
        self.writer: SummaryWriter | None = None

    def start(self, num_samples: int, batch: int, n_joints: int) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        use_fast_checksums()
        if self.writer is None:
            self.writer = SummaryWriter(log_dir=str(self.log_dir))
        self._shown = [b for b in self.seeds_shown if 0 <= b < batch]

    def _stats(self, values: torch.Tensor, active: torch.Tensor) -> list[list[float]]:
        """values: (B, k) -> 3 + len(shown) rows of k: mean, p05, p95 over the active seeds (all
        seeds when none is), then the shown seeds. In NumPy on the host: its quantile (the same
        linear interpolation as torch's) is 4-5x faster than torch's on the CPU."""
        table = values.detach().to("cpu", torch.float64).numpy()
        mask = active.cpu().numpy()
        good = table if mask.all() or not mask.any() else table[mask]
        band = np.quantile(good, (0.05, 0.95), axis=0)
        return np.concatenate([good.mean(0, keepdims=True), band, table[self._shown]], axis=0).tolist()

    def on_sample(self, s: Sample) -> None:
        if s.index % self.every:
            return
        n = s.q.shape[1]
        blocks = {
            tags.JOINT_ERROR: s.e.abs(),
            tags.TORQUE: s.control.tau,
            tags.SWITCHING: s.control.switching,
            tags.SURFACE: s.control.surface,
        }
        if s.q_n is not None:
            blocks[tags.COMPENSATION] = s.q_n
        singles = {}
        if s.position_d is not None:
            singles[tags.CARTESIAN_ERROR] = (s.position_d - s.position).norm(dim=-1)
        if s.update_norm is not None:
            singles[tags.UPDATE_NORM] = s.update_norm
        if s.weight_norm is not None:
            singles[tags.WEIGHT_NORM] = s.weight_norm
        columns = [v for v in blocks.values()] + [v[:, None] for v in singles.values()]
        table = self._stats(torch.cat(columns, dim=1), s.active)  # one copy to the host
        names = [template.format(j=j + 1) for template in blocks for j in range(n)] + list(singles)
        key = tuple(names)
        if key != getattr(self, "_tag_key", None):  # the full tag list, built once per layout
            labels = [tags.MEAN, tags.LOW, tags.HIGH] + [f"seed{b}" for b in self._shown]
            self._tag_key = key
            self._tags = [[f"{name}/{label}" for name in names] for label in labels]
        values = [Summary.Value(tag=tag, simple_value=value)
                  for row_tags, row in zip(self._tags, table, strict=True)
                  for tag, value in zip(row_tags, row, strict=True)]
        values.append(Summary.Value(tag=tags.DIVERGED, simple_value=float((~s.active).sum())))
        # one event per logged sample carrying every scalar: far cheaper than one event per scalar
        self.writer.file_writer.add_summary(Summary(value=values), s.index)

    def log_figures(self, figures: dict[str, Path]) -> None:
        """PNG files as images, tagged ``figures/<name>``."""
        import matplotlib.image as mpimg

        for name, path in figures.items():
            image = torch.from_numpy(mpimg.imread(str(path))[..., :3].copy())  # (H, W, 3) floats in [0, 1]
            self.writer.add_image(f"figures/{name}", image, dataformats="HWC")

    def log_hparams(self, hparams: dict, metrics: dict[str, float]) -> None:
        """The job's hyperparameters and final metrics, in this run's own directory."""
        clean = {k: (v if isinstance(v, (int, float, str, bool)) else str(v)) for k, v in hparams.items()}
        finite = {k: float(v) for k, v in metrics.items() if v is not None}
        exp, ssi, sei = hparams_summary(clean, finite)
        file_writer = self.writer.file_writer
        for summary in (exp, ssi, sei):
            file_writer.add_summary(summary)
        for k, v in finite.items():
            self.writer.add_scalar(k, v)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.flush()
            self.writer.close()
