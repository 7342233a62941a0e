"""The tuning laws of Lewis, Yesildirek & Liu's multilayer NN robot controller (IEEE TNN 7(2), 1996,
Theorem 3.1, the augmented backpropagation laws with e-modification), for any architecture whose
output layer is declared.

For their two-layer network f̂ = Ŵᵀσ(V̂ᵀx), with r the filtered tracking error (here the surface s
weighed by the gain the network's output enters τ through, 1 at the torque level):

Ŵ̇ = F σ̂ rᵀ − F σ̂' V̂ᵀx rᵀ − κ F ‖r‖ Ŵ
V̂̇ = G x (σ̂'ᵀ Ŵ r)ᵀ − κ G ‖r‖ V̂

The first terms are backpropagation of r: the network's VJP (∂f̂/∂θ)ᵀ r for every parameter. The
second term of Ŵ̇ is the gradient in the output layer of rᵀ(∂f̂/∂V̂)V̂, the first-order Taylor term
of f̂ in the inner weights along themselves (σ̂'V̂ᵀx); taken here by a JVP along the inner
parameters and its VJP in the output layer, it is Lewis's term for a two-layer network and its
extension for a deeper one, and 0 where the inner layer is fixed (the RBF-like network: the law is
then the one-layer net's). κ ≥ 0 is the e-modification. Discretised over the control period,
θ(k + 1) = θ(k) + dt rate θ̇ with F for the output layer and G for the others. The robustifying term
−K_z(‖Ẑ‖_F + Z_B) r is in the controller (:class:`~neurosmc.control.LewisController`).

The learning-rule protocol is :mod:`neurosmc.learning.momentum`'s, with one addition:
``tuning_terms(forward, params, signal, grads) -> {name: θ̇ / rate}`` (control_sample calls it
after the VJP when a rule has it); the rule knows the output layer once bound to the run's network
(:meth:`seeing_network`).
"""

from __future__ import annotations

import math

import torch

from neurosmc.control import ControlOutput
from neurosmc.learning.rule import LearningRule, Tensors, masked_step


def _rate(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"learning.{name} must be a positive number (a positive definite rate F or G times I), "
                         f"got {value!r}")
    return float(value)


class LewisLearning(LearningRule):
    """Lewis, Yesildirek & Liu 1996's tuning laws over the control period ``dt``.

    Args:
        output_rate: F (times I), the output layer's rate, positive.
        hidden_rate: G (times I), the inner layers' rate, positive.
        kappa: κ, the e-modification, non-negative.
        dt: the control period in seconds (the config passes ``sim.dt``).
    """

    def __init__(self, output_rate: float = 1000.0, hidden_rate: float = 100.0, kappa: float = 0.1, dt: float = 1e-3):
        super().__init__()
        self.output_rate = _rate(output_rate, "output_rate")
        self.hidden_rate = _rate(hidden_rate, "hidden_rate")
        if isinstance(kappa, bool) or not isinstance(kappa, int | float) or not math.isfinite(kappa) or kappa < 0:
            raise ValueError(f"learning.kappa must be a non-negative number, got {kappa!r}")
        self.kappa = float(kappa)
        if isinstance(dt, bool) or not isinstance(dt, int | float) or not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"learning.dt must be a positive number of seconds, got {dt!r}")
        self.dt = float(dt)
        self.output: tuple[str, ...] | None = None  # the network's output-layer parameters, once bound

    def seeing_network(self, output: tuple[str, ...]) -> LewisLearning:
        """This rule for a network whose output layer is the parameters ``output`` (by name)."""
        rule = LewisLearning(self.output_rate, self.hidden_rate, self.kappa, self.dt)
        rule.output = tuple(output)
        return rule

    def signal(self, control: ControlOutput) -> torch.Tensor:
        """(B, K) r: the surface weighed by the gain q_n enters τ through."""
        if control.compensation_gain is None:
            raise ValueError("the controller gives no compensation gain for the network (no network in its law)")
        return control.compensation_gain * control.surface

    def tuning_terms(self, forward, params: Tensors, signal: torch.Tensor, grads: Tensors) -> Tensors:
        """θ̇ / rate per parameter: the backpropagated r (``grads``), less the Taylor term in the output
        layer, less κ ‖r‖ θ. forward: params -> (B, K); signal: (B, K) r."""
        if self.output is None:
            raise ValueError("LewisLearning is not bound to a network's output layer (seeing_network)")
        outer = {k: params[k] for k in self.output}
        inner = {k: v for k, v in params.items() if k not in outer}
        taylor: Tensors = {}
        if inner:
            def along_inner(o):  # (∂f̂/∂θ_inner) θ_inner: σ̂' V̂ᵀx through the output layer o
                return torch.func.jvp(lambda i: forward({**i, **o}), (inner,), (inner,))[1]

            _, pullback = torch.func.vjp(along_inner, outer)
            (taylor,) = pullback(signal)
        size = signal.norm(dim=-1)  # ‖r‖ per seed, (B,)
        return {k: g - taylor.get(k, torch.zeros_like(g)) - self.kappa * size.view(-1, *([1] * (g.dim() - 1)))
                * params[k] for k, g in grads.items()}

    def initial_memory(self, params: Tensors) -> Tensors:
        """The last step Δθ, zero before the first (kept for the update norm only)."""
        return {name: torch.zeros_like(p) for name, p in params.items()}

    def update(self, params: Tensors, grads: Tensors, memory: Tensors,
               active: torch.Tensor | None = None) -> tuple[Tensors, Tensors]:
        """θ += dt F θ̇/F in the output layer, dt G θ̇/G elsewhere (``grads``: :meth:`tuning_terms`);
        seeds marked False in ``active`` keep their weights."""
        new_params, new_memory = {}, {}
        for name, p in params.items():
            rate = self.output_rate if name in (self.output or ()) else self.hidden_rate
            delta = masked_step(rate * self.dt * grads[name], active)
            new_params[name] = p + delta
            new_memory[name] = delta
        return new_params, new_memory

    def per_seed_scaled(self, scale: torch.Tensor) -> LewisLearning:
        """Lewis's rates are shared by the seeds: a per-seed scale is refused in one line."""
        raise ValueError("learning=lewis has one F and G for all seeds: a comparison that scales the rate per seed "
                         "(the SMC half of the paper's comparison) is not available with it")

    def extra_repr(self) -> str:
        return f"output_rate={self.output_rate}, hidden_rate={self.hidden_rate}, kappa={self.kappa}, dt={self.dt}"
