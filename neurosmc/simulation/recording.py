"""Full time histories of a few seeds, for figures."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from neurosmc.simulation.observers import Tap

_FIELDS = ("q", "e", "tau", "applied", "external", "position", "active", "q_n", "q_d", "position_d", "state")


class TrajectoryRecorder:
    """A tap observer (:mod:`neurosmc.simulation.observers`): records the seeds ``seeds`` every
    ``every`` samples into buffers preallocated on the CPU, as the fused kernel hands them over.

    After a run, ``data`` maps names to CPU tensors: time (T',), q, e, tau, applied (with an
    actuator), external (with a disturbance), position, q_n (if any): (T', R, ...) with R = len(seeds);
    active (T', R) bool (False from the sample a seed diverged at); q_d (T', n) and
    position_d (T', 3) (if any), shared by all seeds; the components' state (if any) as
    ``state.<kind>.<name>``: (T', R, ...).
    """

    def __init__(self, seeds: Sequence[int] = (0,), every: int = 1):
        if int(every) < 1:
            raise ValueError(f"record every must be a positive number of samples, got {every}")
        self.seeds = tuple(int(s) for s in seeds)
        self.every = int(every)

    def start(self, num_samples: int, batch: int, n_joints: int) -> None:
        bad = [s for s in self.seeds if not 0 <= s < batch]
        if bad:
            raise ValueError(f"cannot record seed indices {bad} of a {batch}-seed run")
        self._rows = math.ceil(num_samples / self.every)
        self._buffers: dict[str, torch.Tensor] | None = None
        self._count = 0

    def tap(self) -> Tap:
        return Tap(fields=_FIELDS, every=self.every, seeds=self.seeds)

    def on_records(self, records: dict[str, torch.Tensor]) -> None:
        if not self.seeds:
            return
        rows = records["index"].shape[0]
        if self._buffers is None:
            self._buffers = {k: torch.empty(self._rows, *v.shape[1:], dtype=v.dtype)
                             for k, v in records.items() if k != "index"}
        for name, buffer in self._buffers.items():
            buffer[self._count: self._count + rows] = records[name]
        self._count += rows

    @property
    def data(self) -> dict[str, torch.Tensor]:
        if self._buffers is None:
            return {}
        return {k: v[: self._count].clone() for k, v in self._buffers.items()}
