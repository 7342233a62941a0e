"""The desired trajectory as the controller sees it: joint references on the control grid."""

from __future__ import annotations

import dataclasses

import torch


@dataclasses.dataclass(frozen=True)
class JointReference:
    """Desired motion sampled at the control instants t_k = k dt, k = 0 .. T-1.

    time: (T,); q, qd, qdd: (T, n) desired joint angles, velocities, accelerations;
    position: (T, 3) desired end-effector position, or None for a joint-space reference.
    """

    time: torch.Tensor
    q: torch.Tensor
    qd: torch.Tensor
    qdd: torch.Tensor
    position: torch.Tensor | None = None

    @property
    def num_samples(self) -> int:
        return self.time.shape[0]

    def to(self, dtype: torch.dtype | None = None, device=None) -> JointReference:
        return JointReference(
            *(x.to(dtype=dtype, device=device) for x in (self.time, self.q, self.qd, self.qdd)),
            position=None if self.position is None else self.position.to(dtype=dtype, device=device),
        )

    def starting_at(self, k: int) -> JointReference:
        """The reference from sample k on (what a run resumed at sample k follows: its sample 0 is
        this one's k, its ``time`` still t_k, t_k+1, ...)."""
        if not 0 <= k < self.num_samples:
            raise ValueError(f"a reference of {self.num_samples} samples has no sample {k}")
        return JointReference(*(x[k:] for x in (self.time, self.q, self.qd, self.qdd)),
                              position=None if self.position is None else self.position[k:])
