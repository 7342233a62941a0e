"""Per-seed tracking metrics, accumulated online (memory stays flat with run length)."""

from __future__ import annotations

import torch

from neurosmc.metrics.statistics import summarize
from neurosmc.simulation import Sample


class TrackingMetrics:
    """An observer of the closed loop that accumulates, per seed:

    - RMS joint error per joint over the run (the paper's Table 2);
    - Cartesian error ‖x_d − FK(q)‖ as RMS and as max (Table 1; the paper does not say which);
    - max |τ| per joint; chattering = mean |τ_k − τ_{k−1}| per sample, per joint.

    Diverged seeds stop accumulating at the sample they diverge and are reported as invalid.
    Accumulators live on the run's device in float64; nothing leaves it until :meth:`per_seed`.
    """

    def start(self, num_samples: int, batch: int, n_joints: int) -> None:
        self.batch, self.n_joints = batch, n_joints
        self._prev_tau: torch.Tensor | None = None
        self.has_cartesian = False
        self.count = None  # allocated on the first sample, on its device

    def _allocate(self, device) -> None:
        def zeros(*shape):
            return torch.zeros(*shape, dtype=torch.float64, device=device)

        b, n = self.batch, self.n_joints
        self.count, self.sq_cart, self.max_cart, self.dtau_count = zeros(b), zeros(b), zeros(b), zeros(b)
        self.sq_joint, self.max_tau, self.abs_dtau = zeros(b, n), zeros(b, n), zeros(b, n)
        self.active = torch.ones(b, dtype=torch.bool, device=device)

    def on_sample(self, s: Sample) -> None:
        if self.count is None:
            self._allocate(s.q.device)
        w = s.active.to(torch.float64)
        self.active = s.active
        tau = s.control.tau.detach().to(torch.float64)
        self.count += w
        self.sq_joint += w[:, None] * s.e.to(torch.float64).square()
        if s.position_d is not None:
            self.has_cartesian = True
            err = (s.position_d - s.position).to(torch.float64).norm(dim=-1)
            self.sq_cart += w * err.square()
            self.max_cart = torch.maximum(self.max_cart, w * err)
        self.max_tau = torch.maximum(self.max_tau, w[:, None] * tau.abs())
        if self._prev_tau is not None:
            self.abs_dtau += w[:, None] * (tau - self._prev_tau).abs()
            self.dtau_count += w
        self._prev_tau = tau

    def per_seed(self) -> dict[str, torch.Tensor]:
        """Per-seed values on the CPU: (B, n) or (B,) tensors."""
        if self.count is None:
            raise ValueError("no sample was observed")
        count = self.count.clamp_min(1.0)
        out = {
            "rms_joint_error": (self.sq_joint / count[:, None]).sqrt(),
            "max_abs_torque": self.max_tau.clone(),
            "chattering": self.abs_dtau / self.dtau_count.clamp_min(1.0)[:, None],
        }
        if self.has_cartesian:
            out["rms_cartesian_error"] = (self.sq_cart / count).sqrt()
            out["max_cartesian_error"] = self.max_cart.clone()
        return {k: v.cpu() for k, v in out.items()}

    def summary(self, seeds: slice | torch.Tensor | None = None) -> dict:
        """JSON-ready aggregates over the seeds that never diverged, restricted to ``seeds``
        (indices or a slice of the batch; default all)."""
        pick = slice(None) if seeds is None else seeds
        valid = self.active.cpu()[pick]
        return {name: summarize(value[pick], valid) for name, value in self.per_seed().items()}
