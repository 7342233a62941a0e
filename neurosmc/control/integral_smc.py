"""Integral sliding mode: the non-model-based law of eq. (17) on a sliding surface that also holds
the integral of the error (Slotine & Li, *Applied Nonlinear Control*, 1991, eq. 7.4 with n = 2:
s = (d/dt + λ')² ∫e),

s = ė + λ e + k_i ∫₀ᵗ e dt,   τ = Kc s + Ks f(s)

k_i = λ²/4 by default: Slotine & Li's (d/dt + λ/2)² ∫e, so that λ keeps the paper's meaning in the
proportional term; the integral removes a constant torque error (gravity, a load) that eq. (17)
leaves as a steady error of the order of its switching band. ∫e is the loop's per-seed state
(kind ``controller``), from 0, by the rectangle rule over the control period: ∫e(k + 1) = ∫e(k) +
dt e(k), s at sample k using ∫e(k + 1). Gains per joint, or per seed ((B, 1) or (B, n)).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from neurosmc import paper
from neurosmc.control.gains import checked_gain, control_period, gain_vector, shown_gain
from neurosmc.control.sliding_mode import ControlOutput, SlidingModeController
from neurosmc.control.switching import BOUNDARY_LAYER


class IntegralSlidingModeController(SlidingModeController):
    """s = ė + λ e + k_i ∫e, τ = Kc s + Ks f(s); e, ė: (B, n).

    Args: ``lam``, ``Kc``, ``Ks``, ``switching``, ``boundary_layer`` as
    :class:`~neurosmc.control.SlidingModeController`;
        ki: the integral gain per joint (scalar or per joint, non-negative; None: λ²/4).
        dt: the control period the integral is taken over (s), positive.
    """

    surface_gain = None  # s has an integral term: the stability monitors' ṡ = ë + λ ė does not hold for it

    def __init__(self, lam: float = paper.LAM, Kc: float | Sequence[float] = paper.KC,
                 Ks: float | Sequence[float] = paper.KS, switching: str = "sign",
                 boundary_layer: float | Sequence[float] = BOUNDARY_LAYER,
                 ki: float | Sequence[float] | None = None, dt: float = 1e-3):
        super().__init__(lam, Kc, Ks, switching, boundary_layer)
        self.ki = checked_gain(self.lam ** 2 / 4 if ki is None else ki, "ki")
        self.dt = control_period(dt)
        self._ki: dict = {}

    def integral_gain(self, n: int, dtype, device) -> torch.Tensor:
        """k_i as an (n,) tensor ((B, n) per seed), cached per dtype and device."""
        key = (n, dtype, str(device))
        if key not in self._ki:
            self._ki[key] = gain_vector(self.ki, n, "ki", dtype, device)
        return self._ki[key]

    def initial_state(self, batch: int, n: int, dtype, device) -> dict[str, torch.Tensor]:
        """∫e = 0 on every seed: (B, n)."""
        return {"integral": torch.zeros(batch, n, dtype=dtype, device=device)}

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None, *,
                 state: dict[str, torch.Tensor]) -> ControlOutput:
        if q_n is not None:
            raise ValueError("IntegralSlidingModeController takes no network output")
        kc, ks, lam = self.gains(e.shape[-1], e.dtype, e.device)
        ki = self.integral_gain(e.shape[-1], e.dtype, e.device)
        integral = state["integral"] + self.dt * e  # ∫e, rectangle rule
        s = ed + lam * e + ki * integral
        switching = self.switching_term(s, ks)
        tau = kc * s + switching
        return ControlOutput(tau=tau, feedback=tau, switching=switching, surface=s, state={"integral": integral})

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(lam={shown_gain(self.lam)}, Kc={shown_gain(self.Kc)}, "
                f"Ks={shown_gain(self.Ks)}, ki={shown_gain(self.ki)}, switching={self.switching!r})")
