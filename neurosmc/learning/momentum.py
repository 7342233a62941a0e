"""The paper's online learning rule (eqs. 22–26), applied by hand every control sample.

Δw(t) = η' (∂q_n/∂w)ᵀ Kc v       (eq. 25; v = Kc s + Ks sgn(s), eq. 22; η' = η λ)
w(t+1) = w(t) + Δw(t) + α Δw(t−1) (eq. 26; the momentum term reuses the previous raw step)

The vector–Jacobian product is taken by torch autograd through whatever network produced q_n, so
every architecture learns by the same rule. Each seed's q_n depends only on its own weights, so
one VJP over the batch gives every seed its own gradient. No ``torch.optim``.
"""

from __future__ import annotations

import torch
from torch import nn


class MomentumFeedbackLearning:
    """Eqs. (25)–(26) for a network whose parameters all have a leading seed dimension B.

    Args:
        learning_rate: η' (default 0.002 = η λ with the paper's η = 0.0002 and λ = 10;
            0.0002 is the literal reading of the paper's "learning rate of 0.0002"). A (B,) tensor
            gives every seed its own rate (configurations batched in one run; 0 keeps a seed's
            network at its initial weights).
        momentum: α (default 0.9).
    """

    def __init__(self, learning_rate: float | torch.Tensor = 0.002, momentum: float = 0.9):
        rate = torch.as_tensor(learning_rate, dtype=torch.float64)
        if not bool(torch.isfinite(rate).all()) or bool((rate < 0).any()):
            raise ValueError(f"learning_rate must be finite and non-negative, got {learning_rate}")
        if not 0 <= momentum < 1:
            raise ValueError(f"momentum must be in [0, 1), got {momentum}")
        self.learning_rate = float(rate) if rate.dim() == 0 else rate
        self.momentum = float(momentum)
        self._previous: list[torch.Tensor] | None = None
        self.last_update_norm: torch.Tensor | None = None  # (B,) ‖Δw(t)‖ of the last step
        self.last_weight_norm: torch.Tensor | None = None  # (B,) ‖w(t+1)‖ after the last step

    def reset(self, network: nn.Module) -> None:
        """Forget Δw(t−1) (zeros, as at the start of a run)."""
        self._previous = [torch.zeros_like(p) for p in network.parameters()]

    def step(
        self,
        network: nn.Module,
        q_n: torch.Tensor,
        error_signal: torch.Tensor,
        active: torch.Tensor | None = None,
    ) -> None:
        """Update the network in place.

        Args:
            network: the network that produced ``q_n`` (its graph must still be alive).
            q_n: (B, K) network output of this sample, with autograd graph.
            error_signal: (B, K) Kc v of this sample (no graph).
            active: (B,) bool; seeds marked False keep their weights (diverged seeds).
        """
        params = list(network.parameters())
        if self._previous is None:
            self.reset(network)
        grads = torch.autograd.grad(q_n, params, grad_outputs=error_signal.detach())
        with torch.no_grad():
            for i, (p, g) in enumerate(zip(params, grads, strict=True)):
                delta = self._rate(g) * g  # Δw(t), eq. (25)
                increment = delta + self.momentum * self._previous[i]  # eq. (26)
                if active is not None:
                    keep = active.view(-1, *([1] * (delta.dim() - 1)))
                    delta, increment = delta * keep, increment * keep
                p.add_(increment)
                self._previous[i] = delta
        self._set_norms(params)

    def restore(self, network: nn.Module, previous: list[torch.Tensor]) -> None:
        """Take up the rule where a run outside this object (the fused loop) left it: Δw(t−1), one
        tensor per parameter of ``network``, shapes as the parameters; the last norms follow."""
        params = list(network.parameters())
        if [p.shape for p in previous] != [p.shape for p in params]:
            raise ValueError("previous updates must match the network's parameters")
        self._previous = [p.detach().clone() for p in previous]
        self._set_norms(params)

    def _set_norms(self, params: list[torch.Tensor]) -> None:
        """(B,) ‖Δw(t)‖ over every parameter's last step and ‖w(t+1)‖ over the parameters."""
        with torch.no_grad():
            self.last_update_norm = _squared_norm(self._previous).sqrt()
            self.last_weight_norm = _squared_norm(params).sqrt()

    def _rate(self, like: torch.Tensor):
        if isinstance(self.learning_rate, float):
            return self.learning_rate
        if self.learning_rate.shape[0] != like.shape[0]:
            raise ValueError(f"{self.learning_rate.shape[0]} learning rates for {like.shape[0]} seeds")
        return self.learning_rate.to(like).view(-1, *([1] * (like.dim() - 1)))

    def __repr__(self) -> str:
        return f"MomentumFeedbackLearning(learning_rate={self.learning_rate}, momentum={self.momentum})"


def _squared_norm(tensors: list[torch.Tensor]) -> torch.Tensor:
    """(B,) sum of squares over every entry of tensors with a leading seed dimension."""
    return sum(t.detach().flatten(1).square().sum(-1) for t in tensors)
