"""External joint torques on the arm (off by default): q̈ = M⁻¹ (τ + τ_ext − C q̇ − G − f).

τ_ext is a function of the control sample k, held over the sample like the controller's torque
(a zero-order hold at the control period; each a sum of the terms switched on):

- a step: A_s from the first sample at or after ``step_time`` on;
- an impulse: a torque pulse of ``impulse`` N·m·s over the one sample at or after ``impulse_time``
  (I / dt for that sample);
- a sinusoid: A_w sin(2π f t_k + φ), φ = 0, or with ``sine_random_phase`` one phase per seed drawn
  U(0, 2π) from the seed's own stream (seed b of a B-seed run draws what a one-seed run of that
  seed draws).

Each amplitude is a number for every joint, one per joint (n,), or one per seed and joint (B, n)
or per seed (B, 1) (a grid's cells); the times are one for the batch.

Shapes: the torque (B, n) or (1, n) (the same for every seed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

_PHASE_STREAM = 7_000_003  # offset of the phase draws from the other streams


def _amplitude(name: str, value, n: int, batch: int) -> torch.Tensor:
    """``value`` as float64 (1, n) (shared) or (B, n) (per seed); a one-line ``ValueError`` naming
    ``disturbance.<name>`` otherwise."""
    try:
        amount = torch.as_tensor(value, dtype=torch.float64).detach().cpu()
    except (TypeError, ValueError, RuntimeError):
        raise ValueError(f"disturbance.{name} must be a number or one per joint, got {value!r}") from None
    if amount.dim() == 0:
        amount = amount.expand(n)
    if amount.dim() == 2 and amount.shape == (batch, 1):
        amount = amount.expand(batch, n)
    if amount.dim() > 2 or amount.shape[-1] != n or (amount.dim() == 2 and amount.shape[0] != batch):
        raise ValueError(f"disturbance.{name} has shape {tuple(amount.shape)}: a number, one per joint ({n}) or one "
                         f"per seed and joint ({batch}, {n})")
    if not bool(torch.isfinite(amount).all()):
        raise ValueError(f"disturbance.{name} must be a finite number per joint, got {amount.tolist()}")
    return amount.reshape(1, n).clone() if amount.dim() == 1 else amount.clone()


class Disturbance:
    """τ_ext(k) per seed (see the module docstring).

    Args:
        seeds: the run's seeds (batch order).
        n_joints: n.
        dt: the control period (s).
        duration: the run's length (s): a time past it is refused.
        step_amplitude: A_s per joint (N·m); step_time: s.
        impulse: per joint (N·m·s); impulse_time: s.
        sine_amplitude: A_w per joint (N·m); sine_frequency: f (Hz, positive); sine_random_phase:
            a phase per seed (else 0).
    """

    def __init__(self, seeds: Sequence[int], n_joints: int, dt: float, duration: float, step_amplitude=0.0,
                 step_time: float = 0.0, impulse=0.0, impulse_time: float = 0.0, sine_amplitude=0.0,
                 sine_frequency: float = 1.0, sine_random_phase: bool = False):
        seeds, n = list(seeds), int(n_joints)
        batch = len(seeds)
        self.n, self.dt = n, float(dt)
        for name, value in (("step_time", step_time), ("impulse_time", impulse_time)):
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) \
                    or not 0 <= value < duration:
                raise ValueError(f"disturbance.{name} must be a time in the run, 0 <= t < {duration:g} s, "
                                 f"got {value!r}")
        if isinstance(sine_frequency, bool) or not isinstance(sine_frequency, int | float) \
                or not math.isfinite(sine_frequency) or sine_frequency <= 0:
            raise ValueError(f"disturbance.sine_frequency must be a positive number of Hz, got {sine_frequency!r}")
        self.step_amplitude = _amplitude("step_amplitude", step_amplitude, n, batch)
        self.impulse = _amplitude("impulse", impulse, n, batch)
        self.sine_amplitude = _amplitude("sine_amplitude", sine_amplitude, n, batch)
        # the first control sample at or after each time (as a payload step's)
        self.step_sample = float(max(0, math.ceil(step_time / self.dt - 1e-9)))
        self.impulse_sample = float(max(0, math.ceil(impulse_time / self.dt - 1e-9)))
        self.omega = 2.0 * math.pi * float(sine_frequency)
        self.phase = None
        if sine_random_phase:
            self.phase = torch.stack([2.0 * math.pi * torch.rand(
                1, generator=torch.Generator().manual_seed(int(s) + _PHASE_STREAM), dtype=torch.float64)
                for s in seeds])  # (B, 1), whatever the amounts
        self.stepped = bool((self.step_amplitude != 0).any())
        self.pulsed = bool((self.impulse != 0).any())
        self.periodic = bool((self.sine_amplitude != 0).any())

    @property
    def off(self) -> bool:
        """Whether every term is off (no external torque)."""
        return not (self.stepped or self.pulsed or self.periodic)

    def torque(self, index: torch.Tensor) -> torch.Tensor:
        """τ_ext at control sample ``index`` (a scalar tensor, the sample's number): (B, n) or (1, n)."""
        like = self.step_amplitude
        out = torch.zeros_like(like)
        if self.stepped:
            out = out + (index >= self.step_sample).to(like.dtype) * self.step_amplitude
        if self.pulsed:
            out = out + (index == self.impulse_sample).to(like.dtype) * (self.impulse / self.dt)
        if self.periodic:
            angle = self.omega * self.dt * index + (0.0 if self.phase is None else self.phase)
            out = out + self.sine_amplitude * torch.sin(angle)
        return out
