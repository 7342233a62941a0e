"""Per-seed tracking metrics, accumulated online (memory stays flat with run length)."""

from __future__ import annotations

import copy
import math

import torch

from neurosmc.metrics.actuation import ActuationMetrics
from neurosmc.metrics.stability import StabilityMonitors
from neurosmc.metrics.statistics import summarize
from neurosmc.simulation import Sample

State = dict[str, torch.Tensor]
_STABILITY = "stability_"  # the stability monitors' accumulators, by this prefix
_ACTUATION = "actuation_"  # the actuator's metrics' accumulators


def cartesian_error(position: torch.Tensor, position_d: torch.Tensor) -> torch.Tensor:
    """‖x_d − x‖, the end effector's distance from the desired point: position (B, 3),
    position_d (3,) -> (B,)."""
    return (position_d - position).norm(dim=-1)


class TrackingMetrics:
    """An accumulating observer of the closed loop (see :mod:`neurosmc.simulation.observers`), per seed:

    - RMS joint error per joint over the run (the paper's Table 2);
    - Cartesian error ‖x_d − FK(q)‖ as RMS and as max (Table 1; the paper does not say which);
    - max |τ| per joint; chattering = mean |τ_k − τ_{k−1}| per sample, per joint (τ commanded);
    - with ``actuation``, the torque the motors apply beside it
      (:class:`~neurosmc.metrics.actuation.ActuationMetrics`: its max, chattering and largest rate,
      and the fraction of samples saturated);
    - with a network: the compensation's size, max |q_n| per joint over the run and |q_n| at the
      seed's last sample (``max_abs_compensation``, ``final_abs_compensation``);
    - with learning, the norm ‖w‖ of the weights the rule learns, at the seed's last sample, its max
      over the run and (with ``steady_from``) at the steady window's start (``final_weight_norm``,
      ``max_weight_norm``, ``steady_start_weight_norm``): whether the weights drift;
    - on track: whether the seed's max joint error from ``settle_time`` on stays under
      ``on_track_threshold`` (a seed can be off track without diverging), and that max error;
    - ``settling_time``: from when the max joint error stays under ``on_track_threshold`` to the
      end (0 when it always did; NaN when it is over at the last sample);
    - with ``steady_from``, the steady state: ``steady_rms_joint_error`` (and
      ``steady_rms_cartesian_error``) over the samples from that time on (the run sets it to the
      start of the path's last full lap);
    - the stability monitors (:class:`~neurosmc.metrics.stability.StabilityMonitors`), with ``stability``.

    Args:
        settle_time: seconds after which the track is judged (default 1 s).
        on_track_threshold: the largest joint error (rad) an on-track seed has after that (0.05).
        stability: accumulate the stability monitors (default True).
        sliding_band: their band around s = 0, rad/s (0.01).
        actuation: accumulate the actuator's metrics (the run sets it when its plant has an
            actuator: :mod:`neurosmc.simulation.actuators`); default False.
        steady_from: the time (s) the steady-state window starts, None for no steady-state metrics.

    Diverged seeds stop accumulating at the sample they diverge and are reported as invalid.
    :meth:`accumulate` is the one definition of the per-sample update: the eager loop calls it,
    and the fused kernel is generated from it and keeps the state inside (float64 here, the run's
    dtype in a float32 kernel).
    """

    def __init__(self, settle_time: float = 1.0, on_track_threshold: float = 0.05, stability: bool = True,
                 sliding_band: float = 0.01, actuation: bool = False, steady_from: float | None = None):
        if not (math.isfinite(settle_time) and settle_time >= 0):
            raise ValueError(f"settle_time must be a non-negative number of seconds, got {settle_time}")
        if not (math.isfinite(on_track_threshold) and on_track_threshold > 0):
            raise ValueError(f"on_track_threshold must be a positive angle in rad, got {on_track_threshold}")
        self.settle_time, self.on_track_threshold = float(settle_time), float(on_track_threshold)
        if not isinstance(stability, bool):
            raise ValueError(f"stability must be true or false, got {stability!r}")
        self.stability = StabilityMonitors(sliding_band) if stability else None
        self.actuation = ActuationMetrics() if actuation else None
        if steady_from is not None and not (math.isfinite(steady_from) and steady_from >= 0):
            raise ValueError(f"steady_from must be a non-negative number of seconds, got {steady_from}")
        self.steady_from = None if steady_from is None else float(steady_from)

    def for_plant(self, plant) -> TrackingMetrics:
        """These metrics for a run of ``plant``: a copy with the actuator's metrics on when it has
        an actuator (off when not); itself when they already are."""
        wanted = getattr(plant, "actuator", None) is not None
        if wanted == (self.actuation is not None):
            return self
        out = copy.copy(self)
        out.actuation = ActuationMetrics() if wanted else None
        return out

    def start(self, num_samples: int, batch: int, n_joints: int) -> None:
        self.batch, self.n_joints = batch, n_joints
        self.state: State | None = None

    def initial_state(self, batch: int, n_joints: int, dtype=torch.float64, device="cpu") -> State:
        """The accumulators before the first sample: (B,) or (B, n) float64 tensors."""
        def zeros(*shape):
            return torch.zeros(batch, *shape, dtype=torch.float64, device=device)

        return {"samples": zeros(), "count": zeros(), "active": zeros(), "cartesian": zeros(),
                "sq_joint": zeros(n_joints), "max_tau": zeros(n_joints), "prev_tau": zeros(n_joints),
                "abs_dtau": zeros(n_joints), "dtau_count": zeros(), "sq_cart": zeros(), "max_cart": zeros(),
                "max_settled": zeros(), "settled": zeros(), "left_track": zeros() - 1.0, "settling": zeros() - 1.0,
                **({"steady": zeros(), "sq_steady": zeros(n_joints), "sq_steady_cart": zeros()}
                   if self.steady_from is not None else {}),
                "network": zeros(), "max_qn": zeros(n_joints), "last_qn": zeros(n_joints),
                "weights": zeros(), "last_weight_norm": zeros(), "max_weight_norm": zeros(),
                **({"steady_weight_norm": zeros()} if self.steady_from is not None else {}),
                **self._stability_state(batch, device), **self._actuation_state(batch, n_joints, device)}

    def _actuation_state(self, batch: int, n_joints: int, device) -> State:
        if self.actuation is None:
            return {}
        return {_ACTUATION + k: v for k, v in self.actuation.initial_state(batch, n_joints, device=device).items()}

    def _stability_state(self, batch: int, device) -> State:
        if self.stability is None:
            return {}
        return {_STABILITY + k: v for k, v in self.stability.initial_state(batch, device=device).items()}

    def accumulate(self, state: State, s: Sample) -> State:
        """The accumulators after sample ``s`` (pure: ``state`` is not modified)."""
        w = s.active.to(torch.float64)
        tau = s.control.tau.to(torch.float64)
        error = s.true_error.to(torch.float64)  # (s.e is what the controller measured)
        later = (state["samples"] > 0).to(torch.float64) * w  # a previous torque to difference against
        out = dict(state)
        out["samples"] = state["samples"] + 1.0
        out["count"] = state["count"] + w
        out["active"] = w
        out["sq_joint"] = state["sq_joint"] + w[:, None] * error.square()
        out["max_tau"] = torch.maximum(state["max_tau"], w[:, None] * tau.abs())
        out["abs_dtau"] = state["abs_dtau"] + later[:, None] * (tau - state["prev_tau"]).abs()
        out["dtau_count"] = state["dtau_count"] + later
        out["prev_tau"] = tau
        now = torch.as_tensor(s.time, dtype=torch.float64)
        settled = (now >= self.settle_time).to(torch.float64) * w
        worst = error.abs().amax(-1)
        out["max_settled"] = torch.maximum(state["max_settled"], settled * worst)
        out["settled"] = torch.maximum(state["settled"], settled)
        leaving = (settled * (worst >= self.on_track_threshold).to(torch.float64) > 0) & (state["left_track"] < 0)
        out["left_track"] = torch.where(leaving, now, state["left_track"])  # the first time off track, else -1
        over = (worst >= self.on_track_threshold) & (w > 0)  # the start of the last stretch under the bound
        out["settling"] = torch.where(over, -1.0, torch.where((state["settling"] < 0) & (w > 0), now,
                                                              state["settling"]))
        steady = (now >= self.steady_from).to(torch.float64) * w if self.steady_from is not None else None
        if steady is not None:
            out["steady"] = state["steady"] + steady
            out["sq_steady"] = state["sq_steady"] + steady[:, None] * error.square()
        if s.position_d is not None:
            err = cartesian_error(s.position.to(torch.float64), s.position_d.to(torch.float64))
            out["cartesian"] = torch.ones_like(w)
            out["sq_cart"] = state["sq_cart"] + w * err.square()
            out["max_cart"] = torch.maximum(state["max_cart"], w * err)
            if steady is not None:
                out["sq_steady_cart"] = state["sq_steady_cart"] + steady * err.square()
        if s.q_n is not None:  # the network's correction (eq. 20's q_n, or its torque at the torque level)
            q_n = s.q_n.to(torch.float64).abs()
            out["network"] = torch.ones_like(w)
            out["max_qn"] = torch.maximum(state["max_qn"], w[:, None] * q_n)
            out["last_qn"] = torch.where(w[:, None] > 0, q_n, state["last_qn"])
        if s.weight_norm is not None:  # ‖w‖ of the learned weights after this sample's update: does it drift?
            norm = s.weight_norm.to(torch.float64).reshape(w.shape)
            out["weights"] = torch.ones_like(w)
            out["last_weight_norm"] = torch.where(w > 0, norm, state["last_weight_norm"])
            out["max_weight_norm"] = torch.maximum(state["max_weight_norm"], w * norm)
            if steady is not None:  # at the steady window's first sample
                first = (steady > 0) & (state["steady"] == 0)
                out["steady_weight_norm"] = torch.where(first, norm, state["steady_weight_norm"])
        if self.actuation is not None:
            mine = {k.removeprefix(_ACTUATION): v for k, v in state.items() if k.startswith(_ACTUATION)}
            out.update({_ACTUATION + k: v for k, v in self.actuation.accumulate(mine, s, later).items()})
        if self.stability is not None:
            mine = {k.removeprefix(_STABILITY): v for k, v in state.items() if k.startswith(_STABILITY)}
            out.update({_STABILITY + k: v for k, v in self.stability.accumulate(mine, s).items()})
        return out

    def on_sample(self, s: Sample) -> None:
        """The eager update (what :meth:`accumulate` does, kept in ``state``)."""
        if self.state is None:
            self.state = self.initial_state(s.q.shape[0], s.q.shape[1], device=s.q.device)
        self.state = self.accumulate(self.state, s)

    def finish(self, state: State) -> None:
        """Take the final accumulators of a run that kept them elsewhere (the fused kernel)."""
        self.state = state

    def per_seed(self) -> dict[str, torch.Tensor]:
        """Per-seed values on the CPU: (B, n) or (B,) tensors."""
        if self.state is None or not bool((self.state["samples"] > 0).any()):
            raise ValueError("no sample was observed")
        st = self.state
        count = st["count"].clamp_min(1.0)
        out = {
            "rms_joint_error": (st["sq_joint"] / count[:, None]).sqrt(),
            "max_abs_torque": st["max_tau"].clone(),
            "chattering": st["abs_dtau"] / st["dtau_count"].clamp_min(1.0)[:, None],
        }
        settling = st["settling"]
        out["settling_time"] = torch.where(settling >= 0, settling, torch.full_like(settling, math.nan))
        if self.steady_from is not None and bool(st["steady"].any()):
            steady = st["steady"].clamp_min(1.0)
            out["steady_rms_joint_error"] = (st["sq_steady"] / steady[:, None]).sqrt()
            if bool(st["cartesian"].any()):
                out["steady_rms_cartesian_error"] = (st["sq_steady_cart"] / steady).sqrt()
        if bool(st["settled"].any()):  # the run lasted past settle_time
            out["max_joint_error_settled"] = st["max_settled"].clone()
            out["on_track"] = (st["max_settled"] < self.on_track_threshold).to(torch.float64)
        if self.actuation is not None:
            out.update(self.actuation.per_seed({k.removeprefix(_ACTUATION): v for k, v in st.items()
                                                if k.startswith(_ACTUATION)}, st["count"], st["dtau_count"]))
        if bool(st["network"].any()):
            out["max_abs_compensation"] = st["max_qn"].clone()
            out["final_abs_compensation"] = st["last_qn"].clone()
        if bool(st["weights"].any()):
            out["final_weight_norm"] = st["last_weight_norm"].clone()
            out["max_weight_norm"] = st["max_weight_norm"].clone()
            if self.steady_from is not None and bool(st["steady"].any()):
                out["steady_start_weight_norm"] = st["steady_weight_norm"].clone()
        if bool(st["cartesian"].any()):
            out["rms_cartesian_error"] = (st["sq_cart"] / count).sqrt()
            out["max_cartesian_error"] = st["max_cart"].clone()
        if self.stability is not None:
            out.update(self.stability.per_seed(
                {k.removeprefix(_STABILITY): v for k, v in st.items() if k.startswith(_STABILITY)}))
        return {k: v.cpu() for k, v in out.items()}

    def names(self, n_joints: int = 1) -> list[str]:
        """Every per-seed metric a run can report (one with a network and a Cartesian path, past
        the settle time), as :meth:`per_seed` names them: what an objective may name."""
        saved = getattr(self, "state", None)
        state = self.initial_state(1, n_joints)
        for flag in ("samples", "count", "settled", "cartesian", "network", "weights", "steady", _STABILITY + "present",
                     _ACTUATION + "present"):
            if flag in state:
                state[flag] = torch.ones(1, dtype=torch.float64)
        self.state = state
        try:
            return list(self.per_seed())
        finally:
            self.state = saved

    def left_track_time(self) -> torch.Tensor:
        """(B,) on the CPU: the time (s) each seed's joint error first reached
        ``on_track_threshold`` from ``settle_time`` on; NaN where it never did."""
        left = self.state["left_track"].cpu()
        return torch.where(left >= 0, left, torch.full_like(left, math.nan))

    def summary(self, seeds: slice | torch.Tensor | None = None) -> dict:
        """JSON-ready aggregates over the seeds active at the last sample, restricted to ``seeds``
        (indices or a slice of the batch; default all)."""
        pick = slice(None) if seeds is None else seeds
        valid = (self.state["active"] > 0.5).cpu()[pick]
        return {name: summarize(value[pick], valid) for name, value in self.per_seed().items()}
