"""Per-seed metrics of the actuator (:mod:`neurosmc.simulation.actuators`), accumulated online from
each sample's applied torque and saturation, beside the commanded torque's."""

from __future__ import annotations

import torch

from neurosmc.simulation import Sample

State = dict[str, torch.Tensor]


class ActuationMetrics:
    """The accumulating part of :class:`~neurosmc.metrics.TrackingMetrics` for a run with an
    actuator, per seed and joint over the run (active samples only):

    - ``max_abs_applied_torque``: max |τ_a|, the torque the motors apply;
    - ``applied_chattering``: mean |τ_a,k − τ_a,k−1| per sample (the commanded torque's is
      ``chattering``);
    - ``max_applied_torque_rate``: max |τ_a,k − τ_a,k−1| / (t_k − t_k−1), N·m/s;
    - ``saturated_fraction``: the fraction of samples at which the saturation cut the torque.

    A run without an actuator reports none of these.
    """

    def initial_state(self, batch: int, n_joints: int, device="cpu") -> State:
        """(B,) and (B, n) float64 accumulators before the first sample."""
        def zeros(*shape):
            return torch.zeros(batch, *shape, dtype=torch.float64, device=device)

        return {"present": zeros(), "max": zeros(n_joints), "previous": zeros(n_joints), "steps": zeros(n_joints),
                "max_rate": zeros(n_joints), "saturated": zeros(n_joints), "previous_time": zeros()}

    def accumulate(self, state: State, s: Sample, later: torch.Tensor) -> State:
        """The accumulators after sample ``s`` (pure); ``later``: (B,) 1.0 where the seed is active
        and a previous sample exists to difference against."""
        if s.applied is None:
            return state
        w = s.active.to(torch.float64)
        applied = s.applied.to(torch.float64)
        now = torch.as_tensor(s.time, dtype=torch.float64)
        step = (applied - state["previous"]).abs()
        elapsed = (now - state["previous_time"]).clamp_min(1e-300)
        out = dict(state)
        out["present"] = torch.ones_like(w)
        out["max"] = torch.maximum(state["max"], w[:, None] * applied.abs())
        out["steps"] = state["steps"] + later[:, None] * step
        out["max_rate"] = torch.maximum(state["max_rate"], later[:, None] * step / elapsed)
        out["saturated"] = state["saturated"] + w[:, None] * s.saturated.to(torch.float64)
        out["previous"] = applied
        out["previous_time"] = now.expand_as(w)
        return out

    def per_seed(self, state: State, count: torch.Tensor, steps: torch.Tensor) -> dict[str, torch.Tensor]:
        """The metrics, (B, n) each ({} where no sample had an actuator); ``count``: (B,) active
        samples, ``steps``: (B,) samples differenced."""
        if not bool(state["present"].any()):
            return {}
        return {"max_abs_applied_torque": state["max"].clone(),
                "applied_chattering": state["steps"] / steps.clamp_min(1.0)[:, None],
                "max_applied_torque_rate": state["max_rate"].clone(),
                "saturated_fraction": state["saturated"] / count.clamp_min(1.0)[:, None]}
