"""Slotine–Li adaptive control (Slotine & Li, IJRR 6(3), 1987), for any serial chain: with the
reference velocity q̇_r = q̇_d + λ e and s = ė + λ e = q̇_r − q̇ (the paper's sliding surface, eq. 3),

τ = Y(q, q̇, q̇_r, q̈_r) â + K_D s,   â̇ = Γ Yᵀ s

(their s is q̇ − q̇_r, so their −K_D s and −Γ Yᵀ s), Y the regressor of the arm's dynamics in its
inertial parameters (:mod:`neurosmc.robot.regressor`, C by the Christoffel convention, for which
Ṁ − 2C is skew and V = ½ sᵀ M s + ½ ãᵀ Γ⁻¹ ã decreases). â starts at the controller's model's
parameters (the URDF's, or off by ``model_error``) and is the loop's per-seed state (kind
``controller``), integrated over the control period by explicit Euler: τ at sample k uses â(k),
â(k + 1) = â(k) + dt Γ Yᵀ s. Γ is diagonal: a number, or one per parameter (10 per body).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch

from neurosmc import paper
from neurosmc.control.arm_model import ModelError
from neurosmc.control.gains import control_period, gain_vector, positive_gain, positive_scalar, shown_gain
from neurosmc.control.model_based import Measurement, model_of, with_friction
from neurosmc.control.sliding_mode import ControlOutput, sliding_surface
from neurosmc.robot.regressor import PER_BODY, inertial_parameters, regressor


class SlotineLiController:
    """τ = Y(q, q̇, q̇_r, q̈_r) â + K_D s, â̇ = Γ Yᵀ s; e, ė: (B, n), q, q̇ measured.

    Args:
        lam: λ of s = ė + λ e, positive.
        Kd: K_D's diagonal (scalar or per joint), positive.
        gamma: Γ's diagonal, positive (a number, or 10 n numbers: one per inertial parameter).
        dt: the control period the estimate is integrated over (s), positive.
        model_error, robot, friction: the model â starts from, as
            :class:`~neurosmc.control.ComputedTorqueController`'s.
    """

    INERTIA_GAINS = ("Kd",)  # torques per unit of error: gain_scaling shapes them per joint

    uses_network = False
    uses_measurement = True
    surface_gain = None  # the law has no switching term for the monitors' sliding condition to hold

    def __init__(self, lam: float = paper.LAM, Kd: float | Sequence[float] = 20.0, gamma: float | Sequence[float] = 1.0,
                 dt: float = 1e-3, model_error: Mapping | ModelError | None = None, robot=None, friction=None):
        self.lam = positive_scalar(lam, "lambda")
        self.Kd = positive_gain(Kd, "Kd")
        self.model = model_of(robot, model_error, friction)
        self.parameters = inertial_parameters(self.model.chain)  # â(0): (10 n,)
        size = self.parameters.numel()
        try:
            gain = torch.as_tensor(gamma, dtype=torch.float64).flatten()
        except (TypeError, ValueError, RuntimeError):
            raise ValueError(f"controller.gamma must be a number or {size} numbers (one per parameter), "
                             f"got {gamma!r}") from None
        if gain.numel() not in (1, size) or not bool(torch.isfinite(gain).all()) or not bool((gain > 0).all()):
            raise ValueError(f"controller.gamma must be positive definite: a positive number, or {size} positive "
                             f"numbers (one per inertial parameter, {PER_BODY} per body), got {gain.tolist()}")
        self.gamma = gain.expand(size).clone()
        self.dt = control_period(dt)
        self._gains: dict = {}

    def gains(self, n: int, dtype, device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(λ, K_D's diagonal (n,) or (B, n) per seed, Γ's diagonal (10 n,)), cached per dtype and device."""
        key = (n, dtype, str(device))
        if key not in self._gains:
            self._gains[key] = (torch.as_tensor(self.lam, dtype=dtype, device=device).clone(),
                                gain_vector(self.Kd, n, "Kd", dtype, device), self.gamma.to(dtype=dtype, device=device))
        return self._gains[key]

    def initial_state(self, batch: int, n: int, dtype, device) -> dict[str, torch.Tensor]:
        """â(0) = the model's parameters on every seed: (B, 10 n)."""
        return {"estimate": self.parameters.to(dtype=dtype, device=device).expand(batch, -1).clone()}

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None,
                 measured: Measurement | None = None, *, state: dict[str, torch.Tensor]) -> ControlOutput:
        if measured is None:
            raise ValueError("SlotineLiController needs the measured state (measured=Measurement(...))")
        lam, kd, gamma = self.gains(e.shape[-1], e.dtype, e.device)
        s = sliding_surface(e, ed, lam)
        y = regressor(self.model.chain, measured.q, measured.qd, measured.qd_d + lam * e, measured.qdd_d + lam * ed)
        estimate = state["estimate"]
        feedback = kd * s
        tau = (y * estimate[:, None, :]).sum(-1) + feedback  # Y â + K_D s
        adapted = estimate + self.dt * gamma * (y * s[:, :, None]).sum(1)  # â̇ = Γ Yᵀ s
        return ControlOutput(tau=with_friction(self.model, tau, measured.q, measured.qd), feedback=feedback,
                             switching=torch.zeros_like(e), surface=s, state={"estimate": adapted})

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(lam={shown_gain(self.lam)}, Kd={self.Kd}, "
                f"gamma={self.gamma.unique().tolist()}, model_error={self.model.error})")
