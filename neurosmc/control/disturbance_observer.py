"""Model-based sliding mode control (eq. 9) with the nonlinear disturbance observer of Chen,
Ballance, Gawthrop & O'Reilly (IEEE TIE 47(4), 2000) for the arm written as
M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + τ_d, τ_d everything the controller's model leaves out (friction,
a payload, the model's errors, an external load):

ż = −L z + L (Ĉ q̇ + Ĝ − τ − p),   τ̂_d = z + p,   p = c q̇,   L = c D̂(q)⁻¹   (their eqs. 7, 12–13)

so that the estimate's error obeys ė_d = −L e_d for a slowly varying τ_d (the observer gain c > 0:
the estimate's bandwidth is about c / M per joint), and the law cancels the estimate,

τ = D̂(q̈_d + λ ė) + Ĉ(q̇_d + λ e) + Ĝ + Ks f(s) − τ̂_d.

Discretised here over the control period by explicit Euler at the sample's measurement: z(k) =
z(k−1) + dt L (Ĉ q̇ + Ĝ − τ(k−1) − p − z(k−1)), q and q̇ sample k's, τ(k−1) the law's own last
command (what the drive was asked for); z starts at −p(q̇(0)), so τ̂_d(0) = 0 (their choice).
z and the last torque are the loop's per-seed state (kind ``controller``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch

from neurosmc import paper
from neurosmc.control.arm_model import ModelError
from neurosmc.control.gains import control_period, positive_gain, shown_gain
from neurosmc.control.model_based import Measurement, ModelSlidingModeController
from neurosmc.control.sliding_mode import ControlOutput
from neurosmc.control.switching import BOUNDARY_LAYER


class DisturbanceObserverSMC(ModelSlidingModeController):
    """Eq. (9) less the nonlinear disturbance observer's estimate; e, ė: (B, n), q, q̇ measured.

    Args: ``lam``, ``Ks``, ``switching``, ``boundary_layer``, ``model_error``, ``robot``,
    ``friction`` as :class:`~neurosmc.control.ModelSlidingModeController`;
        observer_gain: c of p = c q̇ (L = c D̂⁻¹), positive: a number for every joint.
        dt: the control period the observer is integrated over (s), positive.
    """

    surface_gain = None  # the law cancels an estimate: the monitors' sliding condition is eq. (9)'s without it

    def __init__(self, lam: float = paper.LAM, Ks: float | Sequence[float] = paper.KS, switching: str = "sign",
                 boundary_layer: float | Sequence[float] = BOUNDARY_LAYER,
                 model_error: Mapping | ModelError | None = None, robot=None, friction=None,
                 observer_gain: float = 20.0, dt: float = 1e-3):
        super().__init__(lam, Ks, switching, boundary_layer, model_error, robot, friction)
        self.observer_gain = float(positive_gain(observer_gain, "observer_gain"))
        self.dt = control_period(dt)

    def initial_state(self, batch: int, n: int, dtype, device) -> dict[str, torch.Tensor]:
        """z, the last torque (zeros) and whether a sample has passed (0: z is set from q̇(0))."""
        zeros = torch.zeros(batch, n, dtype=dtype, device=device)
        return {"z": zeros, "last_tau": zeros.clone(), "started": torch.zeros(batch, 1, dtype=dtype, device=device)}

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None,
                 measured: Measurement | None = None, *, state: dict[str, torch.Tensor]) -> ControlOutput:
        if measured is None:
            raise ValueError("DisturbanceObserverSMC needs the measured state (measured=Measurement(...))")
        q, qd, c = measured.q, measured.qd, self.observer_gain
        p = c * qd
        innovation = self.model.bias(q, qd) - state["last_tau"] - p - state["z"]  # Ĉ q̇ + Ĝ − τ − p − z
        stepped = state["z"] + self.dt * c * self.model.inverse_mass_times(q, innovation)  # ż = L (…), L = c D̂⁻¹
        z = state["started"] * stepped + (1.0 - state["started"]) * (-p)  # z(0) = −p(q̇(0)): τ̂_d(0) = 0
        estimate = z + p  # τ̂_d
        out = super().__call__(e, ed, q_n, measured)
        tau = out.tau - estimate
        new = {"z": z, "last_tau": tau, "started": torch.ones_like(state["started"])}
        return ControlOutput(tau=tau, feedback=out.feedback, switching=out.switching, surface=out.surface, state=new)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(lam={shown_gain(self.lam)}, Ks={shown_gain(self.Ks)}, "
                f"observer_gain={self.observer_gain}, model_error={self.model.error})")
