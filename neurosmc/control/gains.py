"""Gains given as a scalar (the same for every joint) or one value per joint."""

from __future__ import annotations

import math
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


def positive_gain(value: float | Sequence[float], name: str) -> float | Sequence[float]:
    """``value`` unchanged if it is a positive finite number or a list of them; else a one-line
    ``ValueError`` naming the gain (a law whose stability needs the gain positive definite)."""
    checked_gain(value, name)
    if min(torch.as_tensor(value, dtype=torch.float64).flatten().tolist()) <= 0:
        raise ValueError(f"gain {name} must be positive, got {value}")
    return value


def control_period(dt) -> float:
    """A law's control period (``controller.dt``, what it integrates or differences over) as a
    float; a one-line ``ValueError`` unless it is a positive finite number of seconds."""
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"controller.dt must be a positive control period in seconds, got {dt!r}")
    return float(dt)


def gain_vector(value: float | Sequence[float] | torch.Tensor, n: int, name: str, dtype, device) -> torch.Tensor:
    """(n,) tensor of a diagonal gain matrix, or (B, n) for a gain per seed (a (B, 1) or (B, n)
    tensor: configurations batched in one run); a clear ``ValueError`` for a wrong length or value."""
    checked_gain(value, name)
    t = torch.as_tensor(value, dtype=dtype, device=device)
    if t.dim() == 2:  # per seed
        if t.shape[1] not in (1, n):
            raise ValueError(f"gain {name} per seed has {t.shape[1]} entries a seed, the arm has {n} joints")
        return t.expand(-1, n).clone()
    t = t.flatten()
    if t.numel() == 1:
        t = t.expand(n).clone()
    if t.numel() != n:
        raise ValueError(f"gain {name} has {t.numel()} entries, the arm has {n} joints")
    return t


def positive_scalar(value: float | torch.Tensor, name: str) -> float | torch.Tensor:
    """A positive number as a float, or one per seed as a (B, 1) float64 tensor; else a clear
    ``ValueError``."""
    t = torch.as_tensor(value, dtype=torch.float64)
    if t.dim() not in (0, 2) or t.dim() == 2 and t.shape[1] != 1:
        raise ValueError(f"{name} must be a number, or a (B, 1) tensor of one per seed, got shape {tuple(t.shape)}")
    if not bool(torch.isfinite(t).all()) or not bool((t > 0).all()):
        raise ValueError(f"{name} must be positive, got {value}")
    return float(t) if t.dim() == 0 else t.detach().clone()


def shown_gain(value) -> str:
    """A gain as a repr shows it: as given, or ``per seed (B)``."""
    if isinstance(value, torch.Tensor) and value.dim() == 2:
        return f"per seed ({value.shape[0]})"
    return repr(value)
