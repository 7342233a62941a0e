"""PD control with gravity compensation (Takegaki & Arimoto, ASME J. Dyn. Syst. Meas. Control 103,
1981): the PD law plus the gravity torque of the controller's model at the measured angles,

τ = Kp e + Kd ė + Ĝ(q)   (+ f̂(q, q̇) with ``model_error.friction``)

Kp, Kd positive definite (diagonal here). For a set point their Lyapunov function
½ q̇ᵀ M q̇ + ½ eᵀ Kp e makes q_d globally asymptotically stable with an exact Ĝ; on a moving
reference it is the model-based PD baseline without feedforward (no M̂ q̈_d, no Ĉ q̇_d).
Ĝ is :class:`~neurosmc.control.arm_model.ArmModel`'s (the same URDF, exact by default, with the
model-error mix of the computed-torque law). Gains per joint, or per seed ((B, 1) or (B, n)).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch

from neurosmc.control.arm_model import ModelError
from neurosmc.control.gains import positive_gain
from neurosmc.control.model_based import Measurement, model_of, with_friction
from neurosmc.control.pd import ProportionalDerivativeGains
from neurosmc.control.sliding_mode import ControlOutput, sliding_surface


class PDGravityController(ProportionalDerivativeGains):
    """τ = Kp e + Kd ė + Ĝ(q); e, ė: (B, n), q measured.

    Args:
        Kp, Kd: diagonals of the gains (scalar or per joint), positive.
        model_error: :class:`~neurosmc.control.arm_model.ModelError` fields of Ĝ's model.
        robot: the arm the model is built from; friction: the plant's friction module (used with
            ``model_error.friction`` only).
    """

    INERTIA_GAINS = ("Kp", "Kd")  # torques per unit of error: gain_scaling shapes them per joint

    uses_network = False
    uses_measurement = True

    def __init__(self, Kp: float | Sequence[float] = 400.0, Kd: float | Sequence[float] = 40.0,
                 model_error: Mapping | ModelError | None = None, robot=None, friction=None):
        super().__init__(positive_gain(Kp, "Kp"), positive_gain(Kd, "Kd"))
        self.model = model_of(robot, model_error, friction)

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None,
                 measured: Measurement | None = None) -> ControlOutput:
        if measured is None:
            raise ValueError("PDGravityController needs the measured state (measured=Measurement(...))")
        kp, kd = self.gains(e.shape[-1], e.dtype, e.device)
        feedback = kp * e + kd * ed
        tau = feedback + self.model.gravity(measured.q)
        return ControlOutput(tau=with_friction(self.model, tau, measured.q, measured.qd), feedback=feedback,
                             switching=torch.zeros_like(e), surface=sliding_surface(e, ed, kp / kd))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(Kp={self.Kp}, Kd={self.Kd}, model_error={self.model.error})"
