"""A delay of whole control samples, one for every seed or one per seed: what the actuator's
computation delay and the encoder's measurement delay share.

The line holds the last D values, newest first (D the longest delay); a seed's delay d takes the
value of d samples ago, by index where every seed has the same d, else by a one-hot choice along the
line (the same arithmetic for every seed, which the fused kernel runs per seed).

Shapes: a value (B, w); the line (B, D, w).
"""

from __future__ import annotations

import torch


class DelayLine:
    """Args:
        key: the option it is, named in errors (``actuator.delay``).
        delay: whole samples, a number or one per seed ((B,) or (B, 1): a grid's cells).
        batch: B, to check a per-seed delay's length (None: not checked).
    """

    def __init__(self, key: str, delay, batch: int | None = None):
        delays = torch.as_tensor(delay).detach().cpu()
        if delays.dtype.is_floating_point:
            if not bool(torch.isfinite(delays).all()) or bool((delays != delays.round()).any()):
                raise ValueError(f"{key} must be a whole number of control samples, got {delays.tolist()}")
            delays = delays.to(torch.int64)
        if delays.dim() == 2 and delays.shape[1] == 1:  # (B, 1): a grid's number per seed
            delays = delays.reshape(-1)
        if delays.dim() > 1 or bool((delays < 0).any()) or (
                batch is not None and delays.dim() == 1 and delays.shape[0] != batch):
            raise ValueError(f"{key} must be a non-negative whole number of samples (or one per seed), got "
                             f"{delays.tolist()}")
        self.delay = delays
        self.longest = int(delays.max()) if delays.numel() else 0
        # a delay per seed: which entry of the line each seed takes, one-hot (B, D + 1), as numbers
        self.pick = None if delays.dim() == 0 else (
            torch.arange(self.longest + 1)[None, :] == delays[:, None]).to(torch.float64)

    def initial(self, batch: int, width: int, dtype: torch.dtype, device) -> torch.Tensor:
        """The line before the first sample, zeros: (B, D, width)."""
        return torch.zeros(batch, self.longest, width, dtype=dtype, device=device)

    def step(self, now: torch.Tensor, line: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(the value each seed's delay takes, the new line) given this sample's value (B, w)."""
        full = torch.cat([now.unsqueeze(1), line], 1)  # full[:, j]: the value of j samples ago
        out = full[:, int(self.delay)] if self.pick is None else (self.pick.to(now).unsqueeze(-1) * full).sum(1)
        return out, full[:, :-1]
