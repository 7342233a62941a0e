"""The learning law of the paper's stability proof (eq. 35), for any architecture.

Ẇ = Γ λ Kc ψ sᵀ                   (eq. 35, the Ŵ that makes L̇ of eq. 34 lose its Tr{...} term)
w(t+1) = w(t) + Γ dt (∂q_n/∂w)ᵀ (λ Kc s)   (discretised over the control sample)

For the paper's network (q_n = Wᵀψ + b) the VJP (∂q_n/∂W)ᵀ σ is ψ σᵀ, so with σ = λ Kc s this is
eq. (35) itself; for any other network it is the same law through that network's own VJP. λ Kc is
what the controller says q_n enters τ through (``compensation_gain``), s its sliding surface. No
momentum: the rule is driven by s alone. Γ = 0 keeps the network at its initial weights (the
``fixed`` rule), and a (B,) Γ gives every seed its own.

The learning-rule protocol is :mod:`neurosmc.learning.momentum`'s.
"""

from __future__ import annotations

import math

import torch

from neurosmc.control import ControlOutput
from neurosmc.learning.rule import LearningRule, Tensors, masked_step, per_seed


class LyapunovLearning(LearningRule):
    """Eq. (35) over the control period ``dt``.

    Args:
        gamma: Γ, a non-negative number, or one per seed ((B,) tensor).
        dt: the control period in seconds (the config passes ``sim.dt``).
    """

    def __init__(self, gamma: float | torch.Tensor = 1.0, dt: float = 1e-3):
        super().__init__()
        rate = torch.as_tensor(gamma, dtype=torch.float64).detach().clone()
        if rate.dim() > 1 or not bool(torch.isfinite(rate).all()) or bool((rate < 0).any()):
            raise ValueError(f"gamma must be finite and non-negative (a number or one per seed), got {gamma}")
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt}")
        self.dt = float(dt)
        if rate.dim() == 1:
            self.register_buffer("gamma", rate)  # per seed: (B,)
        else:
            self.gamma = rate  # shared: 0-d

    def signal(self, control: ControlOutput) -> torch.Tensor:
        """(B, K) λ Kc s: the surface weighed by the gain q_n enters τ through."""
        if control.compensation_gain is None:
            raise ValueError("the controller gives no compensation gain for the network (no network in its law)")
        return control.compensation_gain * control.surface

    def initial_memory(self, params: Tensors) -> Tensors:
        """The last step Δw, zero before the first (kept for the update norm only)."""
        return {name: torch.zeros_like(p) for name, p in params.items()}

    def update(self, params: Tensors, grads: Tensors, memory: Tensors,
               active: torch.Tensor | None = None) -> tuple[Tensors, Tensors]:
        """w += Γ dt (∂q_n/∂w)ᵀ λ Kc s; seeds marked False in ``active`` keep their weights."""
        new_params, new_memory = {}, {}
        for name, p in params.items():
            g = grads[name]
            delta = masked_step(per_seed(self.gamma, g) * self.dt * g, active)
            new_params[name] = p + delta
            new_memory[name] = delta
        return new_params, new_memory

    def per_seed_scaled(self, scale: torch.Tensor) -> LyapunovLearning:
        """The same rule with Γ times ``scale`` (B,) per seed (0: that seed does not learn)."""
        return LyapunovLearning(self.gamma * scale.to(torch.float64), self.dt)

    def extra_repr(self) -> str:
        gamma = self.gamma
        shown = float(gamma) if gamma.dim() == 0 else f"per seed ({gamma.shape[0]})"
        return f"gamma={shown}, dt={self.dt}"
