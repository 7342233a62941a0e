"""What every learning rule shares: its state between runs, the norms observers see, and the
per-seed rate and diverged-seed masking of a step. The protocol itself is described in
:mod:`neurosmc.learning.momentum`.

Shapes: params, grads, memory: dicts of (B, ...) tensors keyed by parameter name.
"""

from __future__ import annotations

import torch
from torch import nn

Tensors = dict[str, torch.Tensor]


class LearningRule(nn.Module):
    """The state a rule keeps outside the closed loop (the loop itself runs its pure functions):
    its memory after the last step and the last norms, written back by :meth:`restore`.
    ``memory`` holds the last step Δw per parameter (what ``norms`` reports the size of)."""

    def __init__(self):
        super().__init__()
        self._memory: Tensors | None = None
        self.last_update_norm: torch.Tensor | None = None  # (B,) ‖Δw(t)‖ of the last step
        self.last_weight_norm: torch.Tensor | None = None  # (B,) ‖w(t+1)‖ after the last step

    def norms(self, params: Tensors, memory: Tensors) -> tuple[torch.Tensor, torch.Tensor]:
        """(B,) ‖Δw(t)‖ over every parameter's last step and (B,) ‖w(t+1)‖ over the parameters."""
        return squared_norm(memory.values()).sqrt(), squared_norm(params.values()).sqrt()

    def restore(self, network: nn.Module, memory: Tensors) -> None:
        """Take up the rule where a run outside this object (the closed loop) left it: its memory
        per parameter of ``network`` (the last step), shapes as the parameters; the last norms
        follow."""
        params = dict(network.named_parameters())
        if {n: m.shape for n, m in memory.items()} != {n: p.shape for n, p in params.items()}:
            raise ValueError("previous updates must match the network's parameters")
        self._memory = {n: m.detach().clone() for n, m in memory.items()}
        with torch.no_grad():
            self.last_update_norm, self.last_weight_norm = self.norms(
                {n: p.detach() for n, p in params.items()}, self._memory)

    @property
    def memory(self) -> Tensors | None:
        """The rule's memory per parameter after the last step (None before any)."""
        return self._memory


def per_seed(rate: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """A shared (0-d) or per-seed ((B,)) rate, shaped to multiply ``like`` (B, ...)."""
    rate = rate.to(like)
    if rate.dim() == 0:
        return rate
    if rate.shape[0] != like.shape[0]:
        raise ValueError(f"{rate.shape[0]} per-seed values (a rate or a momentum) for {like.shape[0]} seeds")
    return rate.view(-1, *([1] * (like.dim() - 1)))


def masked_step(step: torch.Tensor, active: torch.Tensor | None) -> torch.Tensor:
    """step (B, ...) where ``active`` (B,) holds, else 0: diverged seeds keep their weights."""
    if active is None:
        return step
    keep = active.view(-1, *([1] * (step.dim() - 1)))
    return torch.where(keep, step, torch.zeros_like(step))


def squared_norm(tensors) -> torch.Tensor:
    """(B,) sum of squares over every entry of tensors with a leading seed dimension."""
    total = None
    for t in tensors:
        part = t.flatten(1).square().sum(-1)
        total = part if total is None else total + part
    return total
