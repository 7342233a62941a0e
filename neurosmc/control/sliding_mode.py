"""Non-model-based sliding mode control (eq. 17) and its neuro version by reference compensation
(eq. 20). Batched: e, ė, q_n are (B, n); gains are diagonal, stored as (n,) vectors, or (B, n)
per seed (a (B, 1) or (B, n) tensor given for Kc, Ks, φ; (B, 1) for λ: a grid of gains in one batch).

The laws are ordinary torch code; the fused kernel of the fast path is generated from this same
code (captured as a graph for one seed). Gains and λ are held as tensors, so the kernel takes them
as run-time data: a sweep over a gain reuses one kernel. The controller protocol (any class the
loop can run, eagerly or fused):

- ``uses_network``: whether ``__call__`` takes the network output q_n (it is then also called
  without one, q_n None, when the run has no network);
- ``__call__(e, ed[, q_n]) -> ControlOutput``: torch code on (B, n) tensors;
- with a network: ``input_size(n)`` and ``network_input(q_d, qd_d, qdd_d, e, ed) -> (B, I)``, and
  a ``training_signal`` (what the momentum rule's VJP is driven by), its ``training_gain`` (the
  signal per unit of feedback torque v: what a torque the actuator cut off changes it by) and a
  ``compensation_gain`` (how q_n enters τ, for the Lyapunov rule) in its output;
- with per-seed state (an integral, a filter, a delay line: :mod:`neurosmc.simulation.component_state`):
  ``initial_state(batch, n, dtype, device) -> {name: (B, ...)}``; ``__call__`` is then also given
  ``state=`` (that dict, as the last sample left it) and returns the new one in
  ``ControlOutput.state``. A controller keeps nothing else between calls in its attributes;
- optionally, for the stability monitors (:mod:`neurosmc.simulation.stability`):
  ``surface_gain(n, dtype, device) -> (n,)`` (λ of s) and ``switching_bound(n, dtype, device) -> ()``
  (k_m, the smallest switching gain; 0 for a law without one).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import torch

from neurosmc import paper
from neurosmc.control.gains import checked_gain, gain_vector, positive_scalar, shown_gain
from neurosmc.control.switching import BOUNDARY_LAYER, SWITCHING, switching_function


def tracking_errors(q_d: torch.Tensor, qd_d: torch.Tensor, q: torch.Tensor,
                    qd: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """e = q_d − q, ė = q̇_d − q̇ (eq. 2). q_d, qd_d: (n,) or (B, n); q, qd: (B, n) -> (B, n) each."""
    return q_d - q, qd_d - qd


def sliding_surface(e: torch.Tensor, ed: torch.Tensor, lam: torch.Tensor | float) -> torch.Tensor:
    """s = ė + λ e (eq. 3). e, ed: (B, n) -> (B, n)."""
    return ed + lam * e


@dataclasses.dataclass(frozen=True)
class ControlOutput:
    """One control sample, all (B, n): the torque applied, the feedback part v = Kc s + Ks sgn(s)
    (eq. 22), the switching term Ks sgn(s), the sliding surface s, the signal the momentum rule is
    driven by (Kc v for reference compensation, eq. 25), and the gain through which q_n enters τ
    (Kc λ for reference compensation, eq. 20: what the Lyapunov rule of eq. 35 weighs s with);
    the last two None without a network; ``state``: a controller's new per-seed state, by name
    (:mod:`neurosmc.simulation.component_state`), None for a controller without state;
    ``training_gain``: ∂ training_signal / ∂v, diagonal (Kc for reference compensation, 1 at the
    torque level), what the momentum rule's ``torque=applied`` weighs the saturation's cut with
    (None without a network)."""

    tau: torch.Tensor
    feedback: torch.Tensor
    switching: torch.Tensor
    surface: torch.Tensor
    training_signal: torch.Tensor | None = None
    compensation_gain: torch.Tensor | None = None
    state: dict[str, torch.Tensor] | None = None
    training_gain: torch.Tensor | None = None


class SlidingModeController:
    """τ = Kc (ė + λ e) + Ks f(s) (eq. 17, f = sgn with sgn(0) = 0; or a boundary-layer switching
    function: :mod:`neurosmc.control.switching`).

    Args:
        lam: λ of the sliding surface, positive.
        Kc: diagonal of the linear feedback gain (scalar or per joint).
        Ks: diagonal of the switching gain (scalar or per joint).
        switching: ``sign`` (the paper), ``saturation`` or ``tanh``.
        boundary_layer: φ of ``saturation`` and ``tanh``, positive (scalar or per joint).
    """

    INERTIA_GAINS = ("Kc", "Ks")  # torques per unit of error: gain_scaling shapes them per joint

    uses_network = False

    def __init__(self, lam: float = paper.LAM, Kc: float | Sequence[float] = paper.KC,
                 Ks: float | Sequence[float] = paper.KS, switching: str = "sign",
                 boundary_layer: float | Sequence[float] = BOUNDARY_LAYER):
        if switching not in SWITCHING:
            raise ValueError(f"switching must be one of {SWITCHING}, got {switching!r}")
        self.lam = positive_scalar(lam, "lambda")
        self.Kc = checked_gain(Kc, "Kc")
        self.Ks = checked_gain(Ks, "Ks")
        self.switching = switching
        self.boundary_layer = checked_gain(boundary_layer, "boundary_layer")
        if min(torch.as_tensor(boundary_layer, dtype=torch.float64).flatten().tolist()) <= 0:
            raise ValueError(f"boundary_layer must be positive, got {boundary_layer}")
        self._gains: dict = {}

    def gains(self, n: int, dtype, device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(Kc, Ks) as (n,) tensors and λ as a 0-d tensor (per seed: (B, n), (B, n), (B, 1)),
        cached per dtype and device."""
        key = (n, dtype, str(device))
        if key not in self._gains:
            self._gains[key] = (
                gain_vector(self.Kc, n, "Kc", dtype, device),
                gain_vector(self.Ks, n, "Ks", dtype, device),
                torch.as_tensor(self.lam, dtype=dtype, device=device).clone(),
                gain_vector(self.boundary_layer, n, "boundary_layer", dtype, device),
            )
        return self._gains[key][:3]

    def feedback_terms(self, e: torch.Tensor, ed: torch.Tensor):
        """(s, Ks f(s), v = Kc s + Ks f(s), Kc, λ): the sliding surface (eq. 3), the switching term
        and the feedback of eqs. (17) and (22), written once for every sliding law. e, ed: (B, n)."""
        kc, ks, lam = self.gains(e.shape[-1], e.dtype, e.device)
        s = sliding_surface(e, ed, lam)
        switching = self.switching_term(s, ks)
        return s, switching, kc * s + switching, kc, lam

    def surface_gain(self, n: int, dtype, device) -> torch.Tensor:
        """λ of s = ė + λ e as an (n,) tensor, (B, n) per seed (the stability monitors' ṡ)."""
        lam = self.gains(n, dtype, device)[2]
        return lam.expand(n) if lam.dim() == 0 else lam.expand(-1, n)

    def switching_bound(self, n: int, dtype, device) -> torch.Tensor:
        """k_m of eqs. (16), (19), (39): the smallest switching gain, a 0-d tensor ((B,) per seed)."""
        return self.gains(n, dtype, device)[1].amin(-1)

    def switching_band_gains(self, n: int, dtype, device) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(Ks, φ) of the switching term Ks f(s) as (n,) tensors ((B, n) per seed), φ None for sgn (no
        boundary layer): what :mod:`neurosmc.metrics.band` weighs against the arm's inertia."""
        ks = self.gains(n, dtype, device)[1]
        return ks, (None if self.switching == "sign" else self._gains[(n, dtype, str(device))][3])

    def switching_term(self, s: torch.Tensor, ks: torch.Tensor) -> torch.Tensor:
        """Ks f(s): (B, n)."""
        self.gains(s.shape[-1], s.dtype, s.device)  # (cached)
        phi = self._gains[(s.shape[-1], s.dtype, str(s.device))][3]
        return ks * switching_function(s, self.switching, phi)

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None) -> ControlOutput:
        """e = q_d − q, ed = q̇_d − q̇: (B, n). q_n must be None for plain SMC."""
        if q_n is not None:
            raise ValueError("SlidingModeController takes no network output; use NeuroSlidingModeController")
        s, switching, feedback, _, _ = self.feedback_terms(e, ed)  # eq. (17)
        return ControlOutput(tau=feedback, feedback=feedback, switching=switching, surface=s)

    def __repr__(self) -> str:
        shown = ("" if self.switching == "sign"
                 else f", switching={self.switching!r}, boundary_layer={shown_gain(self.boundary_layer)}")
        return (f"{type(self).__name__}(lam={shown_gain(self.lam)}, Kc={shown_gain(self.Kc)}, "
                f"Ks={shown_gain(self.Ks)}{shown})")


class NeuroSlidingModeController(SlidingModeController):
    """Reference compensation (eq. 20): the network output q_n joins the position error inside the
    linear term, τ = Kc (ė + λ (e + q_n)) + Ks sgn(s) = v + Kc λ q_n, with sgn on the unmodified s.

    Args: as :class:`SlidingModeController`, plus
        network_inputs: what the network sees: ``"trajectory"`` (q_d, q̇_d, q̈_d) or ``"error"`` (e, ė).
    """

    uses_network = True
    INPUTS = ("trajectory", "error")

    def __init__(
        self,
        lam: float = paper.LAM,
        Kc: float | Sequence[float] = paper.KC,
        Ks: float | Sequence[float] = paper.KS,
        network_inputs: str = "trajectory",
        switching: str = "sign",
        boundary_layer: float | Sequence[float] = BOUNDARY_LAYER,
    ):
        super().__init__(lam, Kc, Ks, switching, boundary_layer)
        if network_inputs not in self.INPUTS:
            raise ValueError(f"network_inputs must be one of {self.INPUTS}, got {network_inputs!r}")
        self.network_inputs = network_inputs

    def input_size(self, n: int) -> int:
        return 3 * n if self.network_inputs == "trajectory" else 2 * n

    def network_input(self, q_d, qd_d, qdd_d, e, ed, state=None) -> torch.Tensor:
        """The network's input u: (B, 3n) for ``trajectory``, (B, 2n) for ``error``. ``state``: a
        subclass's per-seed state at this sample (what its call is given; this law has none), which
        its network may see (∫e, a filtered error)."""
        if self.network_inputs == "trajectory":
            return torch.cat([q_d, qd_d, qdd_d], dim=-1)
        return torch.cat([e, ed], dim=-1)

    def __call__(self, e: torch.Tensor, ed: torch.Tensor, q_n: torch.Tensor | None = None) -> ControlOutput:
        """As eq. (20); without a network (q_n None, ``network=none``) the same law with q_n = 0,
        eq. (17) itself."""
        s, switching, feedback, kc, lam = self.feedback_terms(e, ed)  # v, eq. (22)
        if q_n is None:
            return ControlOutput(tau=feedback, feedback=feedback, switching=switching, surface=s)
        return ControlOutput(tau=feedback + kc * lam * q_n, feedback=feedback, switching=switching, surface=s,
                             training_signal=kc * feedback,  # eq. (20); Kc v drives eq. (25)
                             compensation_gain=(kc * lam).expand_as(s), training_gain=kc.expand_as(s))

    def __repr__(self) -> str:
        return f"{super().__repr__()[:-1]}, network_inputs={self.network_inputs!r})"
