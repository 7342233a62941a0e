"""Fixed-step integrators for q̈ = f(q, q̇) with the input held over the step. q, qd: (B, n).

With the plant's continuous state (a friction model's, :mod:`neurosmc.simulation.component_state`)
the same methods integrate (q, q̇, y) for q̈, ẏ = f(q, q̇, y): y a dict of (B, ...) tensors, or of
lanes in the fused kernel."""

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

Rates = Callable  # (q, qd, y) -> (q̈, ẏ), y and ẏ dicts by the same names


def _plus(y: dict, scale: float, rate: dict) -> dict:
    return {key: value + scale * rate[key] for key, value in y.items()}


def rk4_step_with_state(rates: Rates, q, qd, y: dict, h: float):
    """:func:`rk4_step` on (q, q̇, y): the classical method on the whole first-order system."""
    a1, g1 = rates(q, qd, y)
    qd2, y2 = qd + 0.5 * h * a1, _plus(y, 0.5 * h, g1)
    a2, g2 = rates(q + 0.5 * h * qd, qd2, y2)
    qd3, y3 = qd + 0.5 * h * a2, _plus(y, 0.5 * h, g2)
    a3, g3 = rates(q + 0.5 * h * qd2, qd3, y3)
    qd4, y4 = qd + h * a3, _plus(y, h, g3)
    a4, g4 = rates(q + h * qd3, qd4, y4)
    q_next = q + (h / 6.0) * (qd + 2.0 * qd2 + 2.0 * qd3 + qd4)
    qd_next = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    y_next = {key: value + (h / 6.0) * (g1[key] + 2.0 * g2[key] + 2.0 * g3[key] + g4[key])
              for key, value in y.items()}
    return q_next, qd_next, y_next


def semi_implicit_euler_step_with_state(rates: Rates, q, qd, y: dict, h: float):
    """:func:`semi_implicit_euler_step` on (q, q̇, y): y by forward Euler from the step's start."""
    a, g = rates(q, qd, y)
    qd_next = qd + h * a
    return q + h * qd_next, qd_next, _plus(y, h, g)


INTEGRATORS_WITH_STATE = {"rk4": rk4_step_with_state, "semi_implicit_euler": semi_implicit_euler_step_with_state}


def integrate(step: Callable, accel: Acceleration, q, qd, h: float, substeps: int):
    """One control period: ``substeps`` steps of ``step`` (an integrator above) of length h, the
    input held. Works on (B, n) tensors and on lists of symbolic values alike."""
    for _ in range(substeps):
        q, qd = step(accel, q, qd, h)
    return q, qd


def integrate_with_state(step: Callable, rates: Rates, q, qd, y: dict, h: float, substeps: int):
    """:func:`integrate` with the plant's continuous state y: ``step`` from
    :data:`INTEGRATORS_WITH_STATE`; returns (q, q̇, y) after the period."""
    for _ in range(substeps):
        q, qd, y = step(rates, q, qd, y, h)
    return q, qd, y
