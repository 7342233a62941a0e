"""Gains given as a scalar (the same for every joint) or one value per joint."""

from __future__ import annotations

from collections.abc import Sequence

import torch


def gain_vector(value: float | Sequence[float], n: int, name: str, dtype, device) -> torch.Tensor:
    """(n,) tensor of a diagonal gain matrix; a clear ``ValueError`` for a wrong length or sign."""
    t = torch.as_tensor(value, dtype=dtype, device=device).flatten()
    if t.numel() == 1:
        t = t.expand(n).clone()
    if t.numel() != n:
        raise ValueError(f"gain {name} has {t.numel()} entries, the arm has {n} joints")
    if not bool(torch.isfinite(t).all()) or bool((t < 0).any()):
        raise ValueError(f"gain {name} must be finite and non-negative, got {t.tolist()}")
    return t
