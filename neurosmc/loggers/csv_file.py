"""The logger's scalars as a CSV file, for analysis in pandas: one row per logged sample, a
column per scalar, the same tags and values as the TensorBoard events."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


class ScalarsCsv:
    """``scalars.csv``: a ``step`` column (the control-sample index), then one column per tag.
    Rows are appended block by block and flushed after each, so a file read during the run is
    whole up to its last row."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file = None
        self._tags: list[str] | None = None

    def write(self, tags: list[str], steps: np.ndarray, values: np.ndarray) -> None:
        """steps: (R,) sample indices; values: (R, len(tags))."""
        if self._file is None:
            self._file = open(self.path, "w", newline="")  # noqa: SIM115 - closed by close()
            self._writer = csv.writer(self._file)
        if tags != self._tags:
            if self._tags is not None:
                raise ValueError(f"{self.path.name}: the logged scalars changed during the run")
            self._tags = list(tags)
            self._writer.writerow(["step", *tags])
        for step, row in zip(steps.tolist(), values.tolist(), strict=True):
            self._writer.writerow([step, *(f"{v:.9g}" for v in row)])
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
