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
        self.writer: SummaryWriter | None = None

    def start(self, num_samples: int, batch: int, n_joints: int) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        use_fast_checksums()
        if self.writer is None:
            self.writer = SummaryWriter(log_dir=str(self.log_dir))
        self._shown = [b for b in self.seeds_shown if 0 <= b < batch]

    def tap(self) -> Tap:
        return Tap(fields=_FIELDS, every=self.every)

    def _table(self, records: dict) -> tuple[np.ndarray, list[str]]:
        """(R, S, C) values of the logged quantities for R samples and S seeds, and their names."""
        n = records["e"].shape[-1]
        blocks = {tags.JOINT_ERROR: records["e"].abs(), tags.TORQUE: records["tau"],
                  tags.SWITCHING: records["switching"], tags.SURFACE: records["surface"]}
        if "q_n" in records:
            blocks[tags.COMPENSATION] = records["q_n"]
        singles = {}
        if "position_d" in records:
            singles[tags.CARTESIAN_ERROR] = (records["position_d"][:, None, :] - records["position"]).norm(dim=-1)
        for tag, name in ((tags.UPDATE_NORM, "update_norm"), (tags.WEIGHT_NORM, "weight_norm")):
            if name in records:
                singles[tag] = records[name]
        columns = list(blocks.values()) + [v[..., None] for v in singles.values()]
        table = torch.cat(columns, dim=-1).detach().to("cpu", torch.float64).numpy()  # one copy to the host
        names = [template.format(j=j + 1) for template in blocks for j in range(n)] + list(singles)
        return table, names

    def _stats(self, table: np.ndarray, active: np.ndarray) -> np.ndarray:
        """table: (R, S, C), active: (R, S) -> (R, 3 + shown, C): mean, p05, p95 over the active
        seeds (all seeds when none is), then the shown seeds. NumPy's quantile (the same linear
        interpolation as torch's) over a whole block at once."""
        rows = []
        if active.all():
            band = np.quantile(table, (0.05, 0.95), axis=1)  # (2, R, C)
            return np.concatenate([table.mean(1)[:, None], band.transpose(1, 0, 2), table[:, self._shown]], axis=1)
        for values, mask in zip(table, active, strict=True):
            good = values if mask.all() or not mask.any() else values[mask]
            band = np.quantile(good, (0.05, 0.95), axis=0)
            rows.append(np.concatenate([good.mean(0, keepdims=True), band, values[self._shown]], axis=0))
        return np.stack(rows)

    def on_records(self, records: dict) -> None:
        table, names = self._table(records)
        active = records["active"].cpu().numpy()
        stats = self._stats(table, active)
        key = tuple(names)
        if key != getattr(self, "_tag_key", None):  # the full tag list, built once per layout
            labels = [tags.MEAN, tags.LOW, tags.HIGH] + [f"seed{b}" for b in self._shown]
            self._tag_key = key
            self._tags = [f"{name}/{label}" for label in labels for name in names]
        diverged = (~active).sum(1).tolist()
        file_writer = self.writer.file_writer
        for index, row, lost in zip(records["index"].tolist(), stats.reshape(stats.shape[0], -1).tolist(), diverged,
                                    strict=True):
            values = [Summary.Value(tag=tag, simple_value=value) for tag, value in zip(self._tags, row, strict=True)]
            values.append(Summary.Value(tag=tags.DIVERGED, simple_value=float(lost)))
            # one event per logged sample carrying every scalar: far cheaper than one event per scalar
            file_writer.add_summary(Summary(value=values), index)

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
