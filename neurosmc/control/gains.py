"""Gains given as a scalar (the same for every joint) or one value per joint."""

from __future__ import annotations

from collections.abc import Sequence

import torch


def checked_gain(value: float | Sequence[float], name: str) -> float | Sequence[float]:
    """``value`` unchanged if it is a finite non-negative number or a list of them; else a clear
    ``ValueError``. Called by the controllers' constructors, so a bad gain stops a run before it starts."""
    try:
        t = torch.as_tensor(value, dtype=torch.float64).flatten()
    except (TypeError, ValueError, RuntimeError):
        raise ValueError(f"gain {name} must be a number or one number per joint, got {value!r}") from None
    if t.numel() == 0 or not bool(torch.isfinite(t).all()) or bool((t < 0).any()):
        raise ValueError(f"gain {name} must be finite and non-negative, got {t.tolist()}")
    return value


def gain_vector(value: float | Sequence[float], n: int, name: str, dtype, device) -> torch.Tensor:
    """(n,) tensor of a diagonal gain matrix; a clear ``ValueError`` for a wrong length or value."""
    checked_gain(value, name)
    t = torch.as_tensor(value, dtype=dtype, device=device).flatten()
    if t.numel() == 1:
        t = t.expand(n).clone()
    if t.numel() != n:
        raise ValueError(f"gain {name} has {t.numel()} entries, the arm has {n} joints")
    return t
