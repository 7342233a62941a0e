"""Model-based controllers: computed torque, and the paper's model-based SMC (eq. 9).

Both need the measured state, not only the errors: they declare ``uses_measurement`` and are called as
``controller(e, ed, q_n, measured=Measurement(...))`` (:mod:`neurosmc.control.sliding_mode`'s
protocol). Their model is an :class:`~neurosmc.control.arm_model.ArmModel` of the same URDF, built
from the ``robot`` (and ``friction``) the entry scripts pass to any controller that takes them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import torch

from neurosmc import paper
from neurosmc.control.arm_model import ArmModel, ModelError
from neurosmc.control.gains import shown_gain
from neurosmc.control.pd import ProportionalDerivativeGains
from neurosmc.control.sliding_mode import ControlOutput, SlidingModeController, sliding_surface
from neurosmc.control.switching import BOUNDARY_LAYER


@dataclasses.dataclass(frozen=True)
class Measurement:
    """What a model-based controller sees besides the errors, all (B, n): the state and the
    desired trajectory."""

    q: torch.Tensor
    qd: torch.Tensor
    q_d: torch.Tensor
    qd_d: torch.Tensor
    qdd_d: torch.Tensor


def model_of(robot, model_error, friction) -> ArmModel:
    """The controller's model of ``robot`` with ``model_error`` (fields or a ModelError) and, when
    the error asks for it, the plant's ``friction``."""
    if robot is None:
        raise ValueError("a model-based controller needs the arm (robot=) to build its model from")
    error = model_error if isinstance(model_error, ModelError) else ModelError(**dict(model_error or {}))
    return ArmModel(robot.model, error, friction)


def with_friction(model: ArmModel, tau: torch.Tensor, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
    """τ plus the model's friction torque f̂(q, q̇) where the model has one."""
    f = model.friction_torque(q, qd)
    return tau if f is None else tau + f


class ComputedTorqueController(ProportionalDerivativeGains):
    """τ = D̂(q̈_d + Kd ė + Kp e) + Ĉ q̇ + Ĝ (+ f̂ with ``model_error.friction``).

    Args:
        Kp, Kd: diagonals of the error dynamics' gains (scalar or per joint), Kd positive.
        model_error: :class:`ModelError` fields (``mass_scale``, ``payload``, ``friction``).
        robot: the arm the model is built from; friction: the plant's friction module.
    """

    INERTIA_GAINS: tuple[str, ...] = ()  # gain scaling: none (neurosmc.control.gain_scaling)
    INERTIA_GAINS_WHY = ("its gains are accelerations that multiply the model's mass matrix, so every "
                         "joint already has the same bandwidth")

    uses_network = False
    uses_measurement = True

    def __init__(self, Kp: float | Sequence[float] = 400.0, Kd: float | Sequence[float] = 40.0,
                 model_error: Mapping | ModelError | None = None, robot=None, friction=None):
        super().__init__(Kp, Kd)
        self.model = model_of(robot, model_error, friction)

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None,
                 measured: Measurement | None = None) -> ControlOutput:
        if measured is None:
            raise ValueError("ComputedTorqueController needs the measured state (measured=Measurement(...))")
        kp, kd = self.gains(e.shape[-1], e.dtype, e.device)
        feedback = self.model.mass_matrix_times(measured.q, kd * ed + kp * e)
        q, qd = measured.q, measured.qd
        tau = self.model.mass_matrix_times(q, measured.qdd_d) + feedback + self.model.bias(q, qd)
        return ControlOutput(tau=with_friction(self.model, tau, measured.q, measured.qd), feedback=feedback,
                             switching=torch.zeros_like(e), surface=sliding_surface(e, ed, kp / kd))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(Kp={self.Kp}, Kd={self.Kd}, model_error={self.model.error})"


class ModelSlidingModeController(SlidingModeController):
    """Eq. (9): τ = D̂(q̈_d + λ ė) + Ĉ(q̇_d + λ e) + Ĝ + Ks f(s) (+ f̂ with ``model_error.friction``).

    Args: ``lam``, ``Ks``, ``switching``, ``boundary_layer`` as :class:`SlidingModeController`
    (eq. 9 has no Kc term); ``model_error``, ``robot``, ``friction`` as :class:`ComputedTorqueController`.
    """

    INERTIA_GAINS = ("Ks",)  # torques per unit of error: gain_scaling shapes them per joint

    uses_measurement = True

    def __init__(self, lam: float = paper.LAM, Ks: float | Sequence[float] = paper.KS, switching: str = "sign",
                 boundary_layer: float | Sequence[float] = BOUNDARY_LAYER,
                 model_error: Mapping | ModelError | None = None, robot=None, friction=None):
        super().__init__(lam, 0.0, Ks, switching, boundary_layer)
        self.model = model_of(robot, model_error, friction)

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None,
                 measured: Measurement | None = None) -> ControlOutput:
        if measured is None:
            raise ValueError("ModelSlidingModeController needs the measured state (measured=Measurement(...))")
        s, switching, _, _, lam = self.feedback_terms(e, ed)  # (Kc = 0: eq. 9 has no linear term)
        model = self.model
        q, qd = measured.q, measured.qd
        tau = (model.mass_matrix_times(q, measured.qdd_d + lam * ed)
               + model.coriolis_times(q, qd, measured.qd_d + lam * e) + model.gravity(q) + switching)
        return ControlOutput(tau=with_friction(model, tau, measured.q, measured.qd), feedback=switching,
                             switching=switching, surface=s)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(lam={shown_gain(self.lam)}, Ks={shown_gain(self.Ks)}, "
                f"model_error={self.model.error})")
