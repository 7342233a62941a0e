"""Fixed-step integrators for q̈ = f(q, q̇) with the input held over the step. q, qd: (B, n)."""

from __future__ import annotations

from collections.abc import Callable

import torch

Acceleration = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def rk4_step(accel: Acceleration, q: torch.Tensor, qd: torch.Tensor, h: float):
    """Classical Runge–Kutta 4 on the first-order system (q, q̇)."""
    a1 = accel(q, qd)
    qd2 = qd + 0.5 * h * a1
    a2 = accel(q + 0.5 * h * qd, qd2)
    qd3 = qd + 0.5 * h * a2
    a3 = accel(q + 0.5 * h * qd2, qd3)
    qd4 = qd + h * a3
    a4 = accel(q + h * qd3, qd4)
    q_next = q + (h / 6.0) * (qd + 2.0 * qd2 + 2.0 * qd3 + qd4)
    qd_next = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_next, qd_next


def semi_implicit_euler_step(accel: Acceleration, q: torch.Tensor, qd: torch.Tensor, h: float):
    """Symplectic Euler: q̇ first, then q with the new q̇ (one dynamics evaluation)."""
    qd_next = qd + h * accel(q, qd)
    return q + h * qd_next, qd_next


INTEGRATORS = {"rk4": rk4_step, "semi_implicit_euler": semi_implicit_euler_step}


def integrate(step: Callable, accel: Acceleration, q, qd, h: float, substeps: int):
    """One control period: ``substeps`` steps of ``step`` (an integrator above) of length h, the
    input held. Works on (B, n) tensors and on lists of symbolic values alike."""
    for _ in range(substeps):
        q, qd = step(accel, q, qd, h)
    return q, qd
