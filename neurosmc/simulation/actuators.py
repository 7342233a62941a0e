"""The actuator between the controller and the arm: what torque the motors apply for the torque
commanded (off by default: the ideal actuator applies the commanded torque at once).

Per control sample k, the commanded torque τ_c(k) passes, in order (each stage off by default):

1. a computation delay of d whole samples: the torque commanded at sample k acts from sample
   k + d (before the first d samples have passed, the torque is 0: nothing was commanded yet);
2. a rate limit per joint, |τ(k) − τ(k−1)| ≤ r · dt (N·m/s): the drive's slew rate;
3. saturation per joint, |τ| ≤ τ_max (N·m): the drive's torque limit (a URDF's ``effort``);
4. a first-order motor lag per joint, T τ̇_a = τ − τ_a (T: the time constant, s), integrated with
   the arm over the control period, τ held: the applied torque is τ_a.

Stages 1-3 are a step per sample (their state: the delay line, the last torque); stage 4 is
continuous state integrated with the arm by the plant's integrator
(:meth:`neurosmc.simulation.Plant.rates`). Each amount is a number for every joint, one per joint
(n,), or one per seed and joint (B, n) (a grid's cells); a delay is a number of samples for every
seed or one per seed (B,).

Shapes: tau: (B, n); the delay line (B, D, n), D the longest delay.
"""

from __future__ import annotations

import math

import torch

from neurosmc.simulation.delay_line import DelayLine

Amount = float | torch.Tensor


def _per_joint(name: str, value, n: int, positive: bool) -> torch.Tensor:
    """``value`` as float64 of shape (1, n) (a number for every joint, or one per joint: shared by
    the seeds) or (B, n) (per seed and joint; (B, 1): one per seed for every joint); None: inf, no
    limit; a one-line ``ValueError`` naming ``actuator.<name>`` otherwise."""
    try:
        amount = torch.as_tensor(math.inf if value is None else value, dtype=torch.float64).detach().cpu()
    except (TypeError, ValueError, RuntimeError):
        raise ValueError(f"actuator.{name} must be a number or one per joint, got {value!r}") from None
    if amount.dim() == 0:
        amount = amount.expand(n)
    if amount.dim() == 2 and amount.shape[1] == 1:
        amount = amount.expand(-1, n)
    if amount.dim() > 2 or amount.shape[-1] != n:
        raise ValueError(f"actuator.{name} has {amount.shape[-1] if amount.dim() else 1} entries, the arm has "
                         f"{n} joints")
    if amount.dim() == 1:  # shared by the seeds: (1, n), never read as one per seed where n = B
        amount = amount.reshape(1, n)
    bad = torch.isnan(amount) | (amount <= 0 if positive else amount < 0)
    if bool(bad.any()):
        must = "a positive number" if positive else "a non-negative number"
        raise ValueError(f"actuator.{name} must be {must} per joint (inf: no limit), got {amount.tolist()}")
    return amount.clone()


class Actuator:
    """The drive of every joint: delay, rate limit, saturation (a step per control sample) and a
    first-order motor lag (continuous, integrated with the arm).

    Args:
        n: joints.
        dt: the control period (s): a rate limit allows r·dt per sample.
        effort: the torque limit per joint (N·m), None for none.
        rate_limit: the largest |dτ/dt| per joint (N·m/s), None for none.
        time_constant: the motor lag's time constant per joint (s), 0 for none (every joint or none).
        delay: whole control samples between computing a torque and applying it (0: none); one per
            seed ((B,) or (B, 1)) in a grid.
    """

    def __init__(self, n: int, dt: float, effort: Amount | None = None, rate_limit: Amount | None = None,
                 time_constant: Amount = 0.0, delay: int | torch.Tensor = 0):
        self.n, self.dt = int(n), float(dt)
        self.effort = _per_joint("effort", effort, self.n, positive=True)
        self.rate_limit = _per_joint("rate_limit", rate_limit, self.n, positive=True)
        self.time_constant = _per_joint("time_constant", time_constant, self.n, positive=False)
        lagged = self.time_constant > 0
        if bool(lagged.any()) and not bool(lagged.all()):
            raise ValueError("actuator.time_constant must be positive on every joint or zero on every joint (no lag)")
        self.motor = MotorLag(self.time_constant) if bool(lagged.all()) else None
        self.line = DelayLine("actuator.delay", delay)
        self.longest_delay = self.line.longest
        self.limited_rate = bool(torch.isfinite(self.rate_limit).any())
        self.saturated = bool(torch.isfinite(self.effort).any())

    @property
    def ideal(self) -> bool:
        """Whether this actuator applies the commanded torque at once (every stage off)."""
        return not (self.longest_delay or self.limited_rate or self.saturated or self.motor is not None)

    # --- the step per control sample (delay, rate limit, saturation) ---------------------------

    def initial_state(self, batch: int, n: int, dtype: torch.dtype, device) -> dict[str, torch.Tensor]:
        """The delay line (``queue``: the last D commands, newest first) and the last torque out
        (``last``, for the rate limit), zero: nothing commanded before the run."""
        state = {}
        if self.longest_delay:
            state["queue"] = self.line.initial(batch, n, dtype, device)
        if self.limited_rate:
            state["last"] = torch.zeros(batch, n, dtype=dtype, device=device)
        return state

    def __call__(self, tau: torch.Tensor, state: dict[str, torch.Tensor] | None = None):
        """(the torque out of stages 1-3, where saturation cut it (1.0, else 0.0), the new state)
        for the commanded ``tau``: (B, n), (B, n), dict."""
        state = state or {}
        new = {}
        out = tau
        if self.longest_delay:
            out, new["queue"] = self.line.step(tau, state["queue"])  # queue[:, j]: commanded j + 1 samples ago
        if self.limited_rate:
            step = (self.rate_limit * self.dt).to(tau)
            last = state["last"]
            out = last + torch.minimum(torch.maximum(out - last, -step), step)
        cut = torch.zeros_like(out)
        if self.saturated:
            limit = self.effort.to(tau)
            cut = (out.abs() > limit).to(out.dtype)
            out = torch.minimum(torch.maximum(out, -limit), limit)
        if self.limited_rate:
            new["last"] = out
        return out, cut, new


class MotorLag:
    """Stage 4, the motor's first-order lag: T τ̇_a = τ − τ_a per joint, τ_a the applied torque,
    its state (``torque``) integrated with the arm (a continuous state of the protocol of
    :mod:`neurosmc.simulation.component_state`, kind ``motor``).

    Args:
        time_constant: T per joint (s), (n,) or per seed (B, n), positive.
    """

    def __init__(self, time_constant: torch.Tensor):
        self.time_constant = time_constant

    def initial_state(self, batch: int, n: int, dtype: torch.dtype, device) -> dict[str, torch.Tensor]:
        """τ_a = 0 at the start: the motors at rest."""
        return {"torque": torch.zeros(batch, n, dtype=dtype, device=device)}

    def __call__(self, tau: torch.Tensor, state: dict[str, torch.Tensor]):
        """(the applied torque τ_a, {``torque``: τ̇_a = (τ − τ_a) / T}) for the torque ``tau`` out of
        stages 1-3, held over the control period. (B, n) each."""
        applied = state["torque"]
        return applied, {"torque": (tau - applied) / self.time_constant.to(tau)}
