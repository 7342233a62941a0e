"""Per-seed stability monitors, accumulated online from each sample's stability quantities
(:mod:`neurosmc.simulation.stability`: V = ½ sᵀ D s, sᵀṡ and the margin k_m − ‖Δ‖∞ of eqs. 16, 19, 39)."""

from __future__ import annotations

import math

import torch

from neurosmc.simulation import Sample

State = dict[str, torch.Tensor]


class StabilityMonitors:
    """The accumulating part of :class:`~neurosmc.metrics.TrackingMetrics` for the paper's stability
    argument, per seed over the run (active samples only):

    - ``lyapunov_max``, ``lyapunov_mean``, ``lyapunov_final``: V = ½ sᵀ D s (eq. 10, the plant's D);
    - ``sliding_condition_fraction``: of the samples with ‖s‖∞ > ``sliding_band`` (outside a band
      around the surface, where sign switching chatters), the fraction with sᵀṡ < 0; null when the
      seed never left the band;
    - ``stability_margin``: min over the run of k_m − ‖Δ‖∞, negative when the magnitude condition
      (16), (19) or (39) failed at some sample; ``uncovered_max``: max ‖Δ‖∞.

    Args:
        sliding_band: the band's half-width in rad/s (positive).

    A run whose controller offers no stability quantities (see :mod:`neurosmc.simulation.stability`)
    reports none of these.
    """

    def __init__(self, sliding_band: float = 0.01):
        if not (math.isfinite(sliding_band) and sliding_band > 0):
            raise ValueError(f"sliding_band must be a positive number in rad/s, got {sliding_band}")
        self.sliding_band = float(sliding_band)

    def initial_state(self, batch: int, dtype=torch.float64, device="cpu") -> State:
        """(B,) float64 accumulators before the first sample."""
        def full(value):
            return torch.full((batch,), value, dtype=torch.float64, device=device)

        return {"present": full(0.0), "count": full(0.0), "outside": full(0.0), "holds": full(0.0),
                "v_max": full(0.0), "v_sum": full(0.0), "v_last": full(0.0), "margin_min": full(math.inf),
                "uncovered_max": full(0.0)}

    def accumulate(self, state: State, s: Sample) -> State:
        """The accumulators after sample ``s`` (pure)."""
        if s.lyapunov is None:
            return state
        w = s.active.to(torch.float64)
        on = w > 0
        zero = torch.zeros_like(w)
        lyapunov = torch.where(on, s.lyapunov.to(torch.float64), zero)
        outside = (s.control.surface.abs().amax(-1) > self.sliding_band).to(torch.float64) * w
        holds = (s.sliding < 0).to(torch.float64) * outside
        uncovered = torch.where(on, s.uncovered.to(torch.float64).abs().amax(-1), zero)
        out = dict(state)
        out["present"] = torch.ones_like(w)
        out["count"] = state["count"] + w
        out["outside"] = state["outside"] + outside
        out["holds"] = state["holds"] + holds
        out["v_max"] = torch.maximum(state["v_max"], lyapunov)
        out["v_sum"] = state["v_sum"] + lyapunov
        out["v_last"] = torch.where(on, lyapunov, state["v_last"])
        out["margin_min"] = torch.minimum(state["margin_min"], torch.where(
            on, s.margin.to(torch.float64), state["margin_min"]))
        out["uncovered_max"] = torch.maximum(state["uncovered_max"], uncovered)
        return out

    def per_seed(self, state: State) -> dict[str, torch.Tensor]:
        """(B,) values (NaN where a seed never left the band); empty without stability quantities."""
        if not bool((state["present"] > 0).any()):
            return {}
        outside = state["outside"]
        fraction = torch.where(outside > 0, state["holds"] / outside.clamp_min(1.0),
                               torch.full_like(outside, math.nan))
        return {"lyapunov_max": state["v_max"].clone(), "lyapunov_mean": state["v_sum"] / state["count"].clamp_min(1.0),
                "lyapunov_final": state["v_last"].clone(), "sliding_condition_fraction": fraction,
                "stability_margin": state["margin_min"].clone(), "uncovered_max": state["uncovered_max"].clone()}
