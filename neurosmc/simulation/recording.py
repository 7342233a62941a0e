"""Full time histories of a few seeds, for figures."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from neurosmc.simulation.closed_loop import Sample


class TrajectoryRecorder:
    """Records selected seeds every ``every`` samples into buffers preallocated on the run's device.

    After a run, ``data`` maps names to CPU tensors: time (T',), q, e, tau, position, q_n (if
    any): (T', R, ...) with R = len(seeds); q_d (T', n) and position_d (T', 3) (if any), shared
    by all seeds.
    """

    def __init__(self, seeds: Sequence[int] = (0,), every: int = 1):
        if int(every) < 1:
            raise ValueError(f"record every must be a positive number of samples, got {every}")
        self.seeds = list(seeds)
        self.every = int(every)

    def start(self, num_samples: int, batch: int, n_joints: int) -> None:
        bad = [s for s in self.seeds if not 0 <= s < batch]
        if bad:
            raise ValueError(f"cannot record seed indices {bad} of a {batch}-seed run")
        self._rows = math.ceil(num_samples / self.every)
        self._buffers: dict[str, torch.Tensor] | None = None
        self._count = 0

    def _allocate(self, s: Sample) -> None:
        rows, device = self._rows, s.q.device
        self._index = torch.tensor(self.seeds, dtype=torch.long, device=device)
        fields = {"q": s.q, "e": s.e, "tau": s.control.tau, "position": s.position}
        if s.q_n is not None:
            fields["q_n"] = s.q_n
        buffers = {k: torch.empty(rows, len(self.seeds), *v.shape[1:], dtype=v.dtype, device=device)
                   for k, v in fields.items()}
        buffers["q_d"] = torch.empty(rows, *s.q_d.shape, dtype=s.q_d.dtype, device=device)
        if s.position_d is not None:
            buffers["position_d"] = torch.empty(rows, 3, dtype=s.position_d.dtype, device=device)
        buffers["time"] = torch.empty(rows, dtype=torch.float64)
        self._buffers = buffers

    def on_sample(self, s: Sample) -> None:
        if s.index % self.every:
            return
        if self._buffers is None:
            self._allocate(s)
        row, buf, idx = self._count, self._buffers, self._index
        buf["time"][row] = s.time
        buf["q"][row] = s.q.index_select(0, idx)
        buf["e"][row] = s.e.index_select(0, idx)
        buf["tau"][row] = s.control.tau.index_select(0, idx)
        buf["position"][row] = s.position.index_select(0, idx)
        buf["q_d"][row] = s.q_d
        if "q_n" in buf:
            buf["q_n"][row] = s.q_n.index_select(0, idx)
        if "position_d" in buf:
            buf["position_d"][row] = s.position_d
        self._count += 1

    @property
    def data(self) -> dict[str, torch.Tensor]:
        if self._buffers is None:
            return {}
        return {k: v[: self._count].cpu().clone() for k, v in self._buffers.items()}
