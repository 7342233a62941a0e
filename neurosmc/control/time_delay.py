"""Time-delay estimation control (Hsia & Gao, ICRA 1990; the discrete form of Jin, Chang, Jin &
Chung, IEEE TIE 2009): the arm written as M̄ q̈ + H = τ with a constant M̄, its unknown remainder
H = (M − M̄) q̈ + C q̇ + G + f estimated from the last control period,

Ĥ(k) = τ(k−1) − M̄ q̈̂(k−1),   q̈̂(k−1) = (q̇(k) − q̇(k−1)) / dt   (the measured velocity differenced:
                                                               the mean acceleration under τ(k−1))
τ(k) = M̄ (q̈_d(k) + Kd ė(k) + Kp e(k)) + Ĥ(k)

so that, where the estimate holds, ë + Kd ė + Kp e = 0. M̄ is diagonal (a number or one per joint,
positive; the estimate's error stays bounded for 0 < M̄ < 2 M roughly, ‖I − M⁻¹ M̄‖ < 1). τ(k−1) is
the law's own last command (what the drive was asked for, the actuator's limits not seen). The
first sample has no last period: Ĥ(0) = 0. The last torque and velocity are the loop's per-seed
state (kind ``controller``). Gains per joint, or per seed ((B, 1) or (B, n)).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from neurosmc.control.gains import control_period, gain_vector, positive_gain
from neurosmc.control.model_based import Measurement
from neurosmc.control.pd import ProportionalDerivativeGains
from neurosmc.control.sliding_mode import ControlOutput, sliding_surface


class TimeDelayController(ProportionalDerivativeGains):
    """τ = M̄ (q̈_d + Kd ė + Kp e) + τ(k−1) − M̄ (q̇(k) − q̇(k−1)) / dt; e, ė: (B, n), q̇ measured.

    Args:
        Kp, Kd: diagonals of the error dynamics' gains (scalar or per joint), positive.
        inertia: M̄, the constant inertia estimate's diagonal (kg·m², scalar or per joint), positive.
        dt: the control period (s) the velocity is differenced over, positive.
    """

    INERTIA_GAINS = ("inertia",)  # M̄ (kg·m²): gain_scaling shapes it per joint

    uses_network = False
    uses_measurement = True

    def __init__(self, Kp: float | Sequence[float] = 400.0, Kd: float | Sequence[float] = 40.0,
                 inertia: float | Sequence[float] = 0.1, dt: float = 1e-3):
        super().__init__(positive_gain(Kp, "Kp"), positive_gain(Kd, "Kd"))
        self.inertia = positive_gain(inertia, "inertia")
        self.dt = control_period(dt)
        self._inertia: dict = {}

    def inertia_estimate(self, n: int, dtype, device) -> torch.Tensor:
        """M̄'s diagonal, (n,) ((B, n) per seed), cached per dtype and device."""
        key = (n, dtype, str(device))
        if key not in self._inertia:
            self._inertia[key] = gain_vector(self.inertia, n, "inertia", dtype, device)
        return self._inertia[key]

    def initial_state(self, batch: int, n: int, dtype, device) -> dict[str, torch.Tensor]:
        """The last torque and measured velocity (zeros) and whether a period has passed (0)."""
        zeros = torch.zeros(batch, n, dtype=dtype, device=device)
        return {"last_tau": zeros, "last_qd": zeros.clone(),
                "started": torch.zeros(batch, 1, dtype=dtype, device=device)}

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None,
                 measured: Measurement | None = None, *, state: dict[str, torch.Tensor]) -> ControlOutput:
        if measured is None:
            raise ValueError("TimeDelayController needs the measured state (measured=Measurement(...))")
        n = e.shape[-1]
        kp, kd = self.gains(n, e.dtype, e.device)
        inertia = self.inertia_estimate(n, e.dtype, e.device)
        acceleration = (measured.qd - state["last_qd"]) / self.dt  # q̈̂(k−1), the velocity differenced
        estimate = state["started"] * (state["last_tau"] - inertia * acceleration)  # Ĥ(k); 0 at the first sample
        feedback = inertia * (kd * ed + kp * e)
        tau = inertia * measured.qdd_d + feedback + estimate
        new = {"last_tau": tau, "last_qd": measured.qd, "started": torch.ones_like(state["started"])}
        return ControlOutput(tau=tau, feedback=feedback, switching=torch.zeros_like(e),
                             surface=sliding_surface(e, ed, kp / kd), state=new)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(Kp={self.Kp}, Kd={self.Kd}, inertia={self.inertia}, dt={self.dt})"
