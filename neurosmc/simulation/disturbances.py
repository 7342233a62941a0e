"""External joint torques on the arm (off by default): q̈ = M⁻¹ (τ + τ_ext − C q̇ − G − f).

τ_ext is a function of the control sample k, held over the sample like the controller's torque
(a zero-order hold at the control period; each a sum of the terms switched on):

- a step: A_s from the first sample at or after ``step_time`` on;
- an impulse: a torque pulse of ``impulse`` N·m·s over the one sample at or after ``impulse_time``
  (I / dt for that sample);
- a sinusoid: A_w sin(2π f t_k + φ), φ = 0, or with ``sine_random_phase`` one phase per seed drawn
  U(0, 2π) from the seed's own stream (seed b of a B-seed run draws what a one-seed run of that
  seed draws);
- band-limited noise: white Gaussian numbers w_k (a counter-based stream of the seed's own,
  :class:`~neurosmc.simulation.sensor_noise.WhiteNoise`) through a first-order low-pass of
  bandwidth f_b: x_k = α x_k−1 + √(1 − α²) σ w_k, α = exp(−2π f_b dt), from x = 0 (σ: its
  stationary standard deviation per joint). Its state x follows the component-state protocol
  (kind ``disturbance``).

Each amplitude is a number for every joint, one per joint (n,), or one per seed and joint (B, n)
or per seed (B, 1) (a grid's cells); the times are one for the batch.

Shapes: the torque (B, n) or (1, n) (the same for every seed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from neurosmc.simulation.sensor_noise import WhiteNoise

_PHASE_STREAM = 7_000_003  # offset of the phase draws from the other streams
_NOISE_STREAM = 9_000_011  # offset of the band-limited noise's keys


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
        noise_std: σ per joint (N·m), the band-limited noise's standard deviation; noise_bandwidth:
            f_b (Hz, positive).
    """

    def __init__(self, seeds: Sequence[int], n_joints: int, dt: float, duration: float, step_amplitude=0.0,
                 step_time: float = 0.0, impulse=0.0, impulse_time: float = 0.0, sine_amplitude=0.0,
                 sine_frequency: float = 1.0, sine_random_phase: bool = False, noise_std=0.0,
                 noise_bandwidth: float = 10.0):
        seeds, n = list(seeds), int(n_joints)
        batch = len(seeds)
        self.n, self.dt = n, float(dt)
        for name, value in (("step_time", step_time), ("impulse_time", impulse_time)):
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) \
                    or not 0 <= value < duration:
                raise ValueError(f"disturbance.{name} must be a time in the run, 0 <= t < {duration:g} s, "
                                 f"got {value!r}")
        for name, value in (("sine_frequency", sine_frequency), ("noise_bandwidth", noise_bandwidth)):
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"disturbance.{name} must be a positive number of Hz, got {value!r}")
        self.step_amplitude = _amplitude("step_amplitude", step_amplitude, n, batch)
        self.impulse = _amplitude("impulse", impulse, n, batch)
        self.sine_amplitude = _amplitude("sine_amplitude", sine_amplitude, n, batch)
        # the first control sample at or after each time (as a payload step's); numbers held as tensors
        # are the fused kernel's data, so a change of them builds no kernel
        self.step_sample = torch.tensor(float(max(0, math.ceil(step_time / self.dt - 1e-9))), dtype=torch.float64)
        self.impulse_sample = torch.tensor(float(max(0, math.ceil(impulse_time / self.dt - 1e-9))),
                                           dtype=torch.float64)
        self.angle_per_sample = torch.tensor(2.0 * math.pi * float(sine_frequency) * self.dt, dtype=torch.float64)
        self.phase = None
        if sine_random_phase:
            self.phase = torch.stack([2.0 * math.pi * torch.rand(
                1, generator=torch.Generator().manual_seed(int(s) + _PHASE_STREAM), dtype=torch.float64)
                for s in seeds])  # (B, 1), whatever the amounts
        noise = _amplitude("noise_std", noise_std, n, batch)
        if bool((noise < 0).any()):
            raise ValueError(f"disturbance.noise_std must be a non-negative number per joint, got {noise.tolist()}")
        self.noisy = bool((noise > 0).any())
        keep = math.exp(-2.0 * math.pi * float(noise_bandwidth) * self.dt)
        self.keep = torch.tensor(keep, dtype=torch.float64)
        self.drive = math.sqrt(1.0 - keep * keep) * noise  # α and √(1 − α²) σ
        self.white = WhiteNoise(seeds, n, _NOISE_STREAM) if self.noisy else None
        self.stepped = bool((self.step_amplitude != 0).any())
        self.pulsed = bool((self.impulse != 0).any())
        self.periodic = bool((self.sine_amplitude != 0).any())

    @property
    def off(self) -> bool:
        """Whether every term is off (no external torque)."""
        return not (self.stepped or self.pulsed or self.periodic or self.noisy)

    def initial_state(self, batch: int, n: int, dtype: torch.dtype, device) -> dict[str, torch.Tensor]:
        """The band-limited noise's x = 0 (``noise``); {} without it."""
        return {"noise": torch.zeros(batch, n, dtype=dtype, device=device)} if self.noisy else {}

    def step(self, index: torch.Tensor, white: torch.Tensor | None, state: dict[str, torch.Tensor]):
        """(τ_ext at sample ``index``, the new state) given the sample's white numbers (B, n) (None
        without the noise)."""
        torque = self.torque(index)
        if not self.noisy:
            return torque, {}
        noise = self.keep.to(white) * state["noise"] + self.drive.to(white) * white
        return torque + noise, {"noise": noise}

    def torque(self, index: torch.Tensor) -> torch.Tensor:
        """The step's, impulse's and sinusoid's τ_ext at control sample ``index`` (a scalar tensor,
        the sample's number): (B, n) or (1, n)."""
        like = self.step_amplitude
        out = torch.zeros_like(like)
        if self.stepped:
            out = out + (index >= self.step_sample.to(index)).to(like.dtype) * self.step_amplitude
        if self.pulsed:
            out = out + (index == self.impulse_sample.to(index)).to(like.dtype) * (self.impulse / self.dt)
        if self.periodic:
            angle = self.angle_per_sample.to(index) * index + (0.0 if self.phase is None else self.phase)
            out = out + self.sine_amplitude * torch.sin(angle)
        return out


class ExternalLoad:
    """The sample's τ_ext as the plant integrates it: a continuous state of kind ``load`` with rate
    zero over the control period (set at each sample), added to the motors' torque after their
    lag, so that an external torque never passes through the drives
    (:meth:`neurosmc.simulation.Plant.net_torque_and_rates`)."""

    def initial_state(self, batch: int, n: int, dtype: torch.dtype, device) -> dict[str, torch.Tensor]:
        return {"torque": torch.zeros(batch, n, dtype=dtype, device=device)}
