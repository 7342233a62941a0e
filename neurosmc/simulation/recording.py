"""Full time histories of a few seeds, for figures."""

from __future__ import annotations

from collections.abc import Sequence

import torch

from neurosmc.simulation.closed_loop import Sample


class TrajectoryRecorder:
    """Records selected seeds every ``every`` samples.

    After a run, ``data`` maps names to tensors of shape (T', R, ...) with R = len(seeds):
    time (T',), q, q_d, e, tau, q_n (if any), position, position_d (if any).
    """

    def __init__(self, seeds: Sequence[int] = (0,), every: int = 1):
        self.seeds = list(seeds)
        self.every = max(1, int(every))

    def start(self, num_samples: int, batch: int, n_joints: int) -> None:
        bad = [s for s in self.seeds if not 0 <= s < batch]
        if bad:
            raise ValueError(f"cannot record seed indices {bad} of a {batch}-seed run")
        self._rows: dict[str, list] = {}

    def on_sample(self, s: Sample) -> None:
        if s.index % self.every:
            return
        idx = self.seeds
        rows = {
            "time": torch.tensor(s.time),
            "q": s.q[idx],
            "q_d": s.q_d.expand_as(s.q)[idx],
            "e": s.e[idx],
            "tau": s.control.tau[idx],
            "position": s.position[idx],
        }
        if s.q_n is not None:
            rows["q_n"] = s.q_n[idx]
        if s.position_d is not None:
            rows["position_d"] = s.position_d
        for key, value in rows.items():
            self._rows.setdefault(key, []).append(value.detach().cpu().clone())

    @property
    def data(self) -> dict[str, torch.Tensor]:
        return {k: torch.stack(v) for k, v in self._rows.items()}
