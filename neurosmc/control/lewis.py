"""Lewis, Yesildirek & Liu's multilayer NN robot controller (IEEE TNN 7(2), 1996, eqs. of Theorem
3.1): a network at the torque level estimating the arm's nonlinear function, a PD-like term on
the filtered error r = ė + Λ e (here λ times I: the paper's surface s), and the robustifying term

τ = f̂(x) + K_v r − v,   v = −K_z (‖Ẑ‖_F + Z_B) r,   x = (e, ė, q_d, q̇_d, q̈_d)

‖Ẑ‖_F is the Frobenius norm of all the network's learned weights (Ẑ = diag(Ŵ, V̂)), per seed: the
loop gives it to a controller that asks (``uses_weight_norm``), from the weights of this sample
(before its update). The network and its tuning laws are the ``network=`` and ``learning=`` options
(Lewis's laws: ``learning=lewis``, :mod:`neurosmc.learning.lewis`; their two-layer net:
``network=mlp``). Without a network the law is τ = (K_v + K_z Z_B) r.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from neurosmc import paper
from neurosmc.control.gains import checked_gain, gain_vector, positive_gain, positive_scalar, shown_gain
from neurosmc.control.sliding_mode import ControlOutput, sliding_surface


class LewisController:
    """τ = q_n + K_v r + K_z (‖Ẑ‖_F + Z_B) r, r = ė + λ e; e, ė, q_n: (B, n), ‖Ẑ‖_F: (B, 1).

    Args:
        lam: Λ = λ I of the filtered error, positive.
        Kv: K_v's diagonal (scalar or per joint), positive.
        Kz: the robustifying gain K_z, non-negative (scalar or per joint).
        Z_B: the bound on the ideal weights' norm Z_B, non-negative.
        network_inputs: ``lewis`` (e, ė, q_d, q̇_d, q̈_d: their x), ``trajectory`` (q_d, q̇_d, q̈_d) or
            ``error`` (e, ė).
    """

    INERTIA_GAINS = ("Kv", "Kz")  # torques per unit of error: gain_scaling shapes them per joint

    uses_network = True
    uses_weight_norm = True
    INPUTS = ("lewis", "trajectory", "error")

    def __init__(self, lam: float = paper.LAM, Kv: float | Sequence[float] = 100.0,
                 Kz: float | Sequence[float] = 0.1, Z_B: float = 10.0, network_inputs: str = "lewis"):
        self.lam = positive_scalar(lam, "lambda")
        self.Kv = positive_gain(Kv, "Kv")
        self.Kz = checked_gain(Kz, "Kz")
        self.Z_B = float(checked_gain(Z_B, "Z_B"))
        if network_inputs not in self.INPUTS:
            raise ValueError(f"network_inputs must be one of {self.INPUTS}, got {network_inputs!r}")
        self.network_inputs = network_inputs
        self._gains: dict = {}

    def gains(self, n: int, dtype, device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(K_v, K_z) as (n,) tensors ((B, n) per seed) and λ 0-d, cached per dtype and device."""
        key = (n, dtype, str(device))
        if key not in self._gains:
            self._gains[key] = (gain_vector(self.Kv, n, "Kv", dtype, device),
                                gain_vector(self.Kz, n, "Kz", dtype, device),
                                torch.as_tensor(self.lam, dtype=dtype, device=device).clone())
        return self._gains[key]

    def input_size(self, n: int) -> int:
        return {"lewis": 5 * n, "trajectory": 3 * n, "error": 2 * n}[self.network_inputs]

    def network_input(self, q_d, qd_d, qdd_d, e, ed) -> torch.Tensor:
        """x: (B, 5n) for ``lewis``, (B, 3n) ``trajectory``, (B, 2n) ``error``."""
        parts = {"lewis": (e, ed, q_d, qd_d, qdd_d), "trajectory": (q_d, qd_d, qdd_d), "error": (e, ed)}
        return torch.cat(parts[self.network_inputs], dim=-1)

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None, *,
                 weight_norm: torch.Tensor | None = None) -> ControlOutput:
        kv, kz, lam = self.gains(e.shape[-1], e.dtype, e.device)
        r = sliding_surface(e, ed, lam)
        norm = torch.zeros_like(r[..., :1]) if weight_norm is None else weight_norm
        robust = kz * (norm + self.Z_B) * r  # −v, the robustifying term
        feedback = kv * r
        if q_n is None:
            return ControlOutput(tau=feedback + robust, feedback=feedback, switching=robust, surface=r)
        return ControlOutput(tau=q_n + feedback + robust, feedback=feedback, switching=robust, surface=r,
                             training_signal=feedback, compensation_gain=torch.ones_like(r),
                             training_gain=torch.ones_like(r))

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(lam={shown_gain(self.lam)}, Kv={shown_gain(self.Kv)}, "
                f"Kz={shown_gain(self.Kz)}, Z_B={self.Z_B}, network_inputs={self.network_inputs!r})")
