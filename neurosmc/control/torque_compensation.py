"""Neuro-SMC with the network at the torque level, the usual alternative to reference compensation:

τ = Kc s + Ks f(s) + q_n = v + q_n

trained by the same feedback v (feedback-error learning: the momentum rule's signal is v itself,
where reference compensation's is Kc v, eq. 25; q_n enters τ with gain 1, what the Lyapunov rule
weighs s with). The network sees what the reference-compensating one sees, so the two are compared
on the same seeds by one override (``controller=torque_nn``).
"""

from __future__ import annotations

import torch

from neurosmc.control.sliding_mode import ControlOutput, NeuroSlidingModeController


class TorqueCompensationController(NeuroSlidingModeController):
    """τ = v + q_n, v = Kc s + Ks f(s); arguments as :class:`NeuroSlidingModeController`."""

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None) -> ControlOutput:
        """Without a network (q_n None) the same law with q_n = 0: eq. (17)."""
        s, switching, feedback, _, _ = self.feedback_terms(e, ed)  # v
        if q_n is None:
            return ControlOutput(tau=feedback, feedback=feedback, switching=switching, surface=s)
        return ControlOutput(tau=feedback + q_n, feedback=feedback, switching=switching, surface=s,
                             training_signal=feedback, compensation_gain=torch.ones_like(s),
                             training_gain=torch.ones_like(s))
