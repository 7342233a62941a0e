"""One control sample, written once in torch: the eager loop runs these functions on (B, ...)
tensors every sample, and the fused kernel of the fast path is generated from the same functions
(captured for one seed and lowered, :mod:`neurosmc.simulation.fused_loop`).

``control_sample`` is steps 1–4 of the closed loop (errors, network, controller, learning);
``advance`` is step 7 (divergence: a seed whose state, components' state or learned weights are
not finite, or whose velocity is too high, is frozen).

Shapes: q, qd: (B, n); q_d, qd_d, qdd_d: (n,) (shared by the seeds); params and memory: dicts of
(B, ...) tensors; state: the components' per-seed state, a dict of (B, ...) tensors keyed
``<kind>.<name>`` (:mod:`neurosmc.simulation.component_state`); active: (B,) bool.
"""

from __future__ import annotations

import dataclasses
import functools

import torch
from torch import nn

from neurosmc.control import ControlOutput, Measurement, tracking_errors
from neurosmc.learning.rule import squared_norm
from neurosmc.simulation import component_state

Tensors = dict[str, torch.Tensor]


@dataclasses.dataclass(frozen=True)
class ControlSampleOutput:
    """e, ed: (B, n) errors; control: the controller's output; q_n: (B, n) network output or None;
    params, memory: the network's parameters and the rule's memory after this sample's update
    (unchanged without learning); state: the components' state after this sample ({} without)."""

    e: torch.Tensor
    ed: torch.Tensor
    control: ControlOutput
    q_n: torch.Tensor | None
    params: Tensors
    memory: Tensors
    state: Tensors = dataclasses.field(default_factory=dict)


def learned_state(params: Tensors, memory: Tensors) -> Tensors:
    """The network's parameters and the rule's memory in one dict, keyed ``param.<name>`` and
    ``memory.<name>`` (the names of their state blocks in the fused kernel)."""
    return {**{f"param.{k}": v for k, v in params.items()}, **{f"memory.{k}": v for k, v in memory.items()}}


def prefixed(tensors: Tensors, prefix: str) -> Tensors:
    """The entries of ``tensors`` named ``<prefix><name>``, by name."""
    return {k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)}


def network_forward(network: nn.Module, params: Tensors, u: torch.Tensor) -> torch.Tensor:
    """The network's output for explicit parameters (its buffers as they are). u: (B, I) -> (B, K)."""
    return torch.func.functional_call(network, (params, dict(network.named_buffers())), (u,))


def network_input(controller, q_d: torch.Tensor, qd_d: torch.Tensor, qdd_d: torch.Tensor, e: torch.Tensor,
                  ed: torch.Tensor, state: Tensors | None = None) -> torch.Tensor:
    """The network's input u: (B, I), from the controller's ``network_input`` (all (B, n)), given
    the controller's own state where it has one (``state``: the loop's, keyed ``<kind>.<name>``)."""
    given = component_state.of_kind(state or {}, "controller")
    return controller.network_input(q_d, qd_d, qdd_d, e, ed, **({"state": given} if given else {}))


def control_sample(controller, network: nn.Module | None, learning, q: torch.Tensor, qd: torch.Tensor,
                   q_d: torch.Tensor, qd_d: torch.Tensor, qdd_d: torch.Tensor, params: Tensors, memory: Tensors,
                   active: torch.Tensor, state: Tensors | None = None) -> ControlSampleOutput:
    """Errors (eq. 2), the network's output q_n, the controller's torque (eq. 17 or 20), and one
    learning update of the network through the VJP autograd computes (eqs. 22–26). ``state``: the
    components' state at this sample, by loop name (``<kind>.<name>``: the controller reads its own)."""
    e, ed = tracking_errors(q_d, qd_d, q, qd)
    given = component_state.of_kind(state or {}, "controller")

    def control(q_n):
        kwargs = {}
        if getattr(controller, "uses_measurement", False):  # a model-based law: it sees the state too
            kwargs["measured"] = Measurement(q, qd, q_d.expand_as(q), qd_d.expand_as(q), qdd_d.expand_as(q))
        if getattr(controller, "uses_weight_norm", False) and params:  # ‖Ẑ‖_F of this sample's weights: (B, 1)
            kwargs["weight_norm"] = squared_norm(params.values()).sqrt()[:, None]
        if not given:
            return controller(e, ed, **kwargs) if q_n is None else controller(e, ed, q_n, **kwargs)
        return component_state.called_with_state(
            controller, lambda: controller(e, ed, state=given, **kwargs) if q_n is None
            else controller(e, ed, q_n, state=given, **kwargs), "__call__(e, ed[, q_n], state=)")

    def output(out: ControlOutput, q_n, params, memory) -> ControlSampleOutput:
        new = component_state.checked_step("controller", controller, given, out.state)
        return ControlSampleOutput(e, ed, out, q_n, params, memory, new)

    if network is None:
        return output(control(None), None, params, memory)
    u = network_input(controller, q_d.expand_as(q), qd_d.expand_as(q), qdd_d.expand_as(q), e, ed, state)
    if learning is None:
        q_n = network_forward(network, params, u)
        return output(control(q_n), q_n, params, memory)
    def forward(p):
        return network_forward(network, p, u)

    q_n, pullback = torch.func.vjp(forward, params)
    out = control(q_n)
    signal = learning.signal(out)
    (grads,) = pullback(signal)  # (∂q_n/∂w)ᵀ signal for every parameter
    if hasattr(learning, "tuning_terms"):  # a rule whose law has terms besides the VJP (learning=lewis)
        grads = learning.tuning_terms(forward, params, signal, grads)
    params, memory = learning.update(params, grads, memory, active)
    return output(out, q_n, params, memory)


def advance(q: torch.Tensor, qd: torch.Tensor, q_next: torch.Tensor, qd_next: torch.Tensor, active: torch.Tensor,
            diverged_at: torch.Tensor, k: int | torch.Tensor, limit: float, learned: Tensors | None = None,
            learned_next: Tensors | None = None, state: Tensors | None = None, state_next: Tensors | None = None):
    """The state after an integration step, per seed: a seed whose new state is not finite or
    has |q̇| > ``limit``, or whose learning update left a parameter or the rule's memory not
    finite, or whose components' new state is not finite, is marked diverged at sample ``k`` and
    keeps its old state (and its old weights).

    learned, learned_next: the parameters and memory before and after this sample's update, dicts
    of (B, ...) tensors with the same keys (None without learning); state, state_next: the
    components' state before and after this sample, the same (None without).
    Returns (q, qd, active, diverged_at, learned, state); diverged_at: (B,) the sample a seed
    diverged at, or −1; learned: learned_next, but learned for a seed caught at this sample ({}
    without); state: state_next for the seeds still active, state for the others ({} without).
    """
    healthy = (torch.isfinite(q_next).all(-1) & torch.isfinite(qd_next).all(-1)
               & (qd_next.abs() <= limit).all(-1))
    learned_next, state_next = learned_next or {}, state_next or {}
    of_shape: dict[torch.Size, list[torch.Tensor]] = {}  # a parameter and its memory: checked in one pass
    for value in [*learned_next.values(), *state_next.values()]:
        of_shape.setdefault(value.shape, []).append(value)
    for values in of_shape.values():
        finite = functools.reduce(torch.logical_and, [torch.isfinite(value) for value in values])
        healthy = healthy & finite.reshape(finite.shape[0], -1).all(-1)
    caught = active & ~healthy  # diverged at this sample
    diverged_at = torch.where(caught, k, diverged_at)
    active = active & healthy
    keep = active[:, None]
    # a seed caught now keeps its weights; one frozen before takes what the rule gave it (its own
    # handling of an inactive seed: no step, its momentum forgotten)
    kept = {key: torch.where(caught.view(-1, *([1] * (value.dim() - 1))), learned[key], value)
            for key, value in learned_next.items()}
    held = {key: torch.where(active.view(-1, *([1] * (value.dim() - 1))), value, state[key])  # frozen as q is
            for key, value in state_next.items()}
    return torch.where(keep, q_next, q), torch.where(keep, qd_next, qd), active, diverged_at, kept, held
