"""Super-twisting sliding mode control (Levant, Int. J. Control 1993): the continuous second-order
sliding mode on the paper's surface s = ė + λ e (eq. 3), beside eq. (17)'s linear term Kc s,

τ = Kc s + k1 |s|^½ sgn(s) + z,   ż = k2 sgn(s)

(sgn(0) = 0). The discontinuity is integrated (z), so τ is continuous in time; z is the loop's
per-seed state (kind ``controller``), from 0, by the rectangle rule over the control period:
τ(k) uses z(k), z(k + 1) = z(k) + dt k2 sgn(s(k)).

The gain conditions (Moreno & Osorio, IEEE TAC 2012, the strict Lyapunov function V = ζᵀPζ,
ζ = (|x1|^½ sgn x1, x2), P = [[4 k2 + k1², −k1], [−k1, 2]]) are for the loop with a unit control
gain, ẋ1 = −k1 |x1|^½ sgn x1 + x2 + ρ1, ẋ2 = −k2 sgn x1 + ρ2, |ρ1| ≤ δ1 |x1|^½, |ρ2| ≤ δ2:

k1 > 2 δ1,   k2 > k1 (5 δ1 k1 + 6 δ2 + 4 (δ1 + δ2 / k1)²) / (2 (k1 − 2 δ1))

δ1 (``perturbation_gain``) and δ2 (``perturbation_rate``, the bound on the perturbation's rate of
change, N·m/s) are what the user states of the arm; each joint's pair is checked against them at
construction. On the arm the law acts through M⁻¹, so the conditions are the design rule for
s's loop taken one joint at a time with a unit inertia, not a proof for the coupled arm. Gains per
joint, or per seed ((B, 1) or (B, n)).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from neurosmc import paper
from neurosmc.control.gains import checked_gain, control_period, gain_vector, positive_gain, positive_scalar, shown_gain
from neurosmc.control.sliding_mode import ControlOutput, sliding_surface

K1, K2 = 50.0, 1000.0  # default gains: inside the conditions for δ2 up to 300 N·m/s (δ1 = 0)


def moreno_osorio_bound(k1: torch.Tensor, delta1: torch.Tensor, delta2: torch.Tensor) -> torch.Tensor:
    """The least k2 of Moreno & Osorio 2012's sufficient condition, given k1 > 2 δ1 (elementwise):
    k1 (5 δ1 k1 + 6 δ2 + 4 (δ1 + δ2 / k1)²) / (2 (k1 − 2 δ1))."""
    return k1 * (5 * delta1 * k1 + 6 * delta2 + 4 * (delta1 + delta2 / k1) ** 2) / (2 * (k1 - 2 * delta1))


def check_super_twisting_pair(k1, k2, perturbation_gain, perturbation_rate) -> None:
    """A one-line ``ValueError`` naming the key and the first joint (or seed) whose (k1, k2) is
    outside Moreno & Osorio's conditions for the stated δ1, δ2."""
    shapes = [torch.as_tensor(x, dtype=torch.float64) for x in (k1, k2, perturbation_gain, perturbation_rate)]
    try:
        k1, k2, d1, d2 = torch.broadcast_tensors(*[t if t.dim() == 2 else t.flatten()[None] for t in shapes])
    except RuntimeError:
        raise ValueError("controller.k1, k2, perturbation_gain and perturbation_rate must have one entry per joint "
                         f"or a common length, got {[tuple(t.shape) for t in shapes]}") from None
    low = ~(k1 > 2 * d1)
    if bool(low.any()):
        i = int(low.flatten().nonzero()[0])
        raise ValueError(f"controller.k1 = {float(k1.flatten()[i]):g} (entry {i}) is outside the super-twisting "
                         f"condition k1 > 2 perturbation_gain = {float(2 * d1.flatten()[i]):g} (Moreno & Osorio 2012)")
    bound = moreno_osorio_bound(k1, d1, d2)
    short = ~(k2 > bound)
    if bool(short.any()):
        i = int(short.flatten().nonzero()[0])
        raise ValueError(f"controller.k2 = {float(k2.flatten()[i]):g} (entry {i}) is outside the super-twisting "
                         f"condition k2 > {float(bound.flatten()[i]):.4g} for k1 = {float(k1.flatten()[i]):g}, "
                         f"perturbation_gain = {float(d1.flatten()[i]):g}, perturbation_rate = "
                         f"{float(d2.flatten()[i]):g} (Moreno & Osorio 2012)")


class SuperTwistingController:
    """τ = Kc s + k1 |s|^½ sgn(s) + z, ż = k2 sgn(s), s = ė + λ e; e, ė: (B, n).

    Args:
        lam: λ of the sliding surface, positive.
        Kc: the linear term's gain (scalar or per joint), non-negative.
        k1, k2: the super-twisting pair (scalar or per joint), positive, inside the conditions.
        perturbation_gain: δ1, the bound |ρ1| ≤ δ1 |s|^½ (scalar or per joint), non-negative.
        perturbation_rate: δ2, the bound on the perturbation's rate |ρ2| ≤ δ2 (N·m/s), non-negative.
        dt: the control period z is integrated over (s), positive.
    """

    INERTIA_GAINS = ("Kc", "k1", "k2")  # torques per unit of error: gain_scaling shapes them per joint

    uses_network = False
    surface_gain = None  # no constant switching gain: the monitors' k_m − ‖Δ‖∞ does not apply

    def __init__(self, lam: float = paper.LAM, Kc: float | Sequence[float] = paper.KC,
                 k1: float | Sequence[float] = K1, k2: float | Sequence[float] = K2,
                 perturbation_gain: float | Sequence[float] = 0.0,
                 perturbation_rate: float | Sequence[float] = 100.0, dt: float = 1e-3):
        self.lam = positive_scalar(lam, "lambda")
        self.Kc = checked_gain(Kc, "Kc")
        self.k1 = positive_gain(k1, "k1")
        self.k2 = positive_gain(k2, "k2")
        self.perturbation_gain = checked_gain(perturbation_gain, "perturbation_gain")
        self.perturbation_rate = checked_gain(perturbation_rate, "perturbation_rate")
        check_super_twisting_pair(self.k1, self.k2, self.perturbation_gain, self.perturbation_rate)
        self.dt = control_period(dt)
        self._gains: dict = {}

    def gains(self, n: int, dtype, device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """(Kc, k1, k2) as (n,) tensors ((B, n) per seed) and λ 0-d ((B, 1)), cached per dtype and device."""
        key = (n, dtype, str(device))
        if key not in self._gains:
            self._gains[key] = (gain_vector(self.Kc, n, "Kc", dtype, device),
                                gain_vector(self.k1, n, "k1", dtype, device),
                                gain_vector(self.k2, n, "k2", dtype, device),
                                torch.as_tensor(self.lam, dtype=dtype, device=device).clone())
        return self._gains[key]

    def initial_state(self, batch: int, n: int, dtype, device) -> dict[str, torch.Tensor]:
        """z = 0 on every seed: (B, n)."""
        return {"z": torch.zeros(batch, n, dtype=dtype, device=device)}

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None, *,
                 state: dict[str, torch.Tensor]) -> ControlOutput:
        if q_n is not None:
            raise ValueError("SuperTwistingController takes no network output")
        kc, k1, k2, lam = self.gains(e.shape[-1], e.dtype, e.device)
        s = sliding_surface(e, ed, lam)  # eq. (3)
        sign = torch.sign(s)
        switching = k1 * torch.sqrt(s.abs()) * sign + state["z"]  # Levant 1993
        tau = kc * s + switching
        return ControlOutput(tau=tau, feedback=tau, switching=switching, surface=s,
                             state={"z": state["z"] + self.dt * k2 * sign})

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(lam={shown_gain(self.lam)}, Kc={shown_gain(self.Kc)}, "
                f"k1={shown_gain(self.k1)}, k2={shown_gain(self.k2)}, "
                f"perturbation_rate={shown_gain(self.perturbation_rate)})")
