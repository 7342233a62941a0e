"""What a real joint sensor gives the controller: an encoder's measurement of the true state (off
by default: the controller reads q and q̇ exactly, or with Gaussian noise).

At control sample k, per seed and joint, in order (each stage off by default):

1. the Gaussian noise of :class:`~neurosmc.simulation.SensorNoise` (n_q, n_q̇; its seeded stream);
2. a constant bias b per seed and joint, b = bias_std · N(0, 1) drawn once from the seed's own
   stream (seed b of a B-seed run draws what a one-seed run of that seed draws);
3. quantisation to the encoder's counts per revolution N: q_m = Δ · round((q + b + n_q) / Δ),
   Δ = 2π / N;
4. the velocity: exact (q̇ + n_q̇), or differenced, (q_m,k − q_m,k−1) / dt (0 at the first
   sample, when there is no previous count), through a first-order low-pass of cutoff f_c (Hz):
   v_k = α v_k−1 + (1 − α) (q_m,k − q_m,k−1) / dt, α = exp(−2π f_c dt) (the filter's exact
   discretisation for an input held over the sample), then n_q̇ added;
5. a measurement delay of d whole samples: the controller sees the measurement of sample k − d
   (the first sample's before d samples have passed).

Its state (the last count, the filtered velocity, the delay line) follows the component-state
protocol (kind ``sensor``), so the fused kernel runs it from this code. Each amount is a number for
every joint, one per joint (n,), or one per seed and joint (B, n) or per seed (B, 1) (a grid's
cells); a delay is a number of samples, or one per seed.

Shapes: q, qd: (B, n); noise: (B, 2n); the delay line (B, d, 2n).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from neurosmc.simulation.delay_line import DelayLine
from neurosmc.simulation.sensor_noise import SensorNoise

_BIAS_STREAM = 5_000_011  # offset of the bias draws from the network's, the perturbations' and the noise's
VELOCITIES = ("exact", "differenced")


def _per_joint(name: str, value, n: int, batch: int, positive: bool) -> torch.Tensor | None:
    """``value`` as float64 (1, n) (shared by the seeds) or (B, n) (per seed); None for None; a
    one-line ``ValueError`` naming ``sensor.<name>`` otherwise."""
    if value is None:
        return None
    try:
        amount = torch.as_tensor(value, dtype=torch.float64).detach().cpu()
    except (TypeError, ValueError, RuntimeError):
        raise ValueError(f"sensor.{name} must be a number or one per joint, got {value!r}") from None
    if amount.dim() == 0:
        amount = amount.expand(n)
    if amount.dim() == 2 and amount.shape == (batch, 1):
        amount = amount.expand(batch, n)
    if amount.dim() > 2 or amount.shape[-1] != n or (amount.dim() == 2 and amount.shape[0] != batch):
        raise ValueError(f"sensor.{name} has shape {tuple(amount.shape)}: a number, one per joint ({n}) or one per "
                         f"seed and joint ({batch}, {n})")
    if amount.dim() == 1:  # shared by the seeds: (1, n), never read as one per seed where n = B
        amount = amount.reshape(1, n)
    bad = ~torch.isfinite(amount) | (amount <= 0 if positive else amount < 0)
    if bool(bad.any()):
        raise ValueError(f"sensor.{name} must be a {'positive' if positive else 'non-negative'} finite number per "
                         f"joint, got {amount.tolist()}")
    return amount.clone()


class Encoder(SensorNoise):
    """An encoder's measurement of the arm's state, per seed (see the module docstring).

    Args:
        seeds: the run's seeds (batch order).
        n_joints: n.
        dt: the control period (s): the differenced velocity and its filter.
        q_std, qd_std: the Gaussian noise's standard deviations (rad, rad/s), as for SensorNoise.
        bias_std: the standard deviation of each seed's constant bias per joint (rad), 0 for none.
        counts_per_revolution: the encoder's counts per revolution per joint, None for none.
        velocity: ``exact`` (q̇ with its noise) or ``differenced`` (from the measured angles).
        velocity_cutoff: the differenced velocity's low-pass cutoff per joint (Hz), None for none.
        delay: whole control samples between measuring and the controller seeing it (0: none); one
            per seed ((B,) or (B, 1)) in a grid.
    """

    def __init__(self, seeds: Sequence[int], n_joints: int, dt: float, q_std=0.0, qd_std=0.0, bias_std=0.0,
                 counts_per_revolution=None, velocity: str = "exact", velocity_cutoff=None, delay=0):
        super().__init__(seeds, n_joints, q_std, qd_std)
        seeds, n, batch = list(seeds), self.n, len(list(seeds))
        self.dt = float(dt)
        if velocity not in VELOCITIES:
            raise ValueError(f"sensor.velocity must be one of {', '.join(VELOCITIES)}, got {velocity!r}")
        self.velocity = velocity
        bias = _per_joint("bias_std", bias_std, n, batch, positive=False)
        draws = torch.stack([torch.randn(n, generator=torch.Generator().manual_seed(int(s) + _BIAS_STREAM),
                                         dtype=torch.float64) for s in seeds])  # (B, n), whatever the amounts
        self.bias = None if not bool((bias > 0).any()) else bias * draws
        counts = _per_joint("counts_per_revolution", counts_per_revolution, n, batch, positive=True)
        self.count = None if counts is None else 2.0 * math.pi / counts  # Δ, rad per count
        cutoff = _per_joint("velocity_cutoff", velocity_cutoff, n, batch, positive=True)
        if cutoff is not None and velocity != "differenced":
            raise ValueError("sensor.velocity_cutoff filters the differenced velocity: set sensor.velocity=differenced")
        self.keep = None if cutoff is None else torch.exp(-2.0 * math.pi * cutoff * self.dt)  # α
        self.line = DelayLine("sensor.delay", delay, batch)
        self.longest_delay = self.line.longest

    @property
    def stateful(self) -> bool:
        """Whether the measurement keeps state from one sample to the next."""
        return self.velocity == "differenced" or self.longest_delay > 0

    def initial_state(self, batch: int, n: int, dtype: torch.dtype, device) -> dict[str, torch.Tensor]:
        """``primed`` (0 before the first sample), the last count ``q_last`` and the filtered
        velocity (differenced), the delay line ``line`` (newest first); {} when stateless."""
        if not self.stateful:
            return {}
        state = {"primed": torch.zeros(batch, 1, dtype=dtype, device=device)}
        if self.velocity == "differenced":
            state["q_last"] = torch.zeros(batch, n, dtype=dtype, device=device)
            state["velocity"] = torch.zeros(batch, n, dtype=dtype, device=device)
        if self.longest_delay:
            state["line"] = self.line.initial(batch, 2 * n, dtype, device)
        return state

    def corrupted(self, q: torch.Tensor, qd: torch.Tensor, noise: torch.Tensor, state: dict | None = None):
        """(q, q̇) as the controller sees them given a sample's noise (B, 2n); with state, also the
        new state: ``(q, qd, new)``."""
        q_m = q + noise[:, : self.n]
        if self.bias is not None:
            q_m = q_m + self.bias.to(q)
        if self.count is not None:
            count = self.count.to(q)
            q_m = count * torch.round(q_m / count)
        if not self.stateful:
            return q_m, qd + noise[:, self.n:]
        primed = state["primed"]
        new = {"primed": torch.ones_like(primed)}
        if self.velocity == "differenced":
            raw = primed * (q_m - state["q_last"]) / self.dt
            filtered = raw if self.keep is None else self.keep.to(q) * state["velocity"] + (1.0 - self.keep.to(q)) * raw
            new["q_last"], new["velocity"] = q_m, filtered
            qd_m = filtered + noise[:, self.n:]
        else:
            qd_m = qd + noise[:, self.n:]
        if self.longest_delay:
            now = torch.cat([q_m, qd_m], 1)  # (B, 2n)
            # before a first sample, the line holds it (no earlier measurement exists)
            line = primed.unsqueeze(-1) * state["line"] + (1.0 - primed.unsqueeze(-1)) * now.unsqueeze(1)
            seen, new["line"] = self.line.step(now, line)
            q_m, qd_m = seen[:, : self.n], seen[:, self.n:]
        return q_m, qd_m, new

    def __repr__(self) -> str:
        return (f"Encoder(velocity={self.velocity}, delay={self.line.delay.tolist()}, "
                f"quantised={self.count is not None}, biased={self.bias is not None}, seeds={self.batch})")
