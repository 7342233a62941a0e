"""Stage 1: whether a run can be fused at all, and one-line errors where the eager loop would
raise (or the kernel would silently misread): the plant, the dtype, the network's shapes and its
seed independence, and the seed independence of the control sample as a whole (the controller's
code included)."""

from __future__ import annotations

import torch

from neurosmc.codegen.capture import branches_message, data_dependent_site
from neurosmc.simulation.component_state import component_name
from neurosmc.simulation.control_sample import network_forward
from neurosmc.simulation.plant import Plant

CTYPES = {torch.float64: "double", torch.float32: "float"}


class NotFusable(Exception):
    """These components cannot run in the fused kernel; the message says which part and why."""


def unsupported(plant: Plant) -> str | None:
    """Why the fused loop cannot run this plant on this machine at all (None when it may: whether
    the components' code lowers is known only when it is captured)."""
    robot = plant.robot
    if robot.device.type != "cpu":
        return (f"the fused kernel runs on the CPU (the device is {robot.device}; sim.backend=compiled compiles the "
                "plant alone there)")
    if robot.dtype not in CTYPES:
        return f"the fused kernel runs in float64 or float32 (the robot is {robot.dtype})"
    for method in ("acceleration", "end_effector_position"):
        if getattr(type(plant), method) is not getattr(Plant, method):
            return (f"{type(plant).__name__} overrides Plant.{method}, and the fused kernel runs Plant's own "
                    "dynamics")
    return None


def check_network(network, controller, learning, batch: int, n: int, dtype: torch.dtype,
                  u: torch.Tensor | None = None) -> None:
    """The network's tensors, inputs and outputs against the loop's (B, n), and the rule's
    learning rates against B: ``ValueError`` with one line; :class:`NotFusable` for a network
    that mixes seeds. ``u``: (B, I) the network's input at the first sample (zeros by default),
    at which a network whose output is not finite on any seed is refused (:func:`refuse_non_finite`,
    as the eager loop refuses it)."""
    if network is None:
        return
    for name, t in [*network.named_parameters(), *network.named_buffers()]:
        if t.dim() == 0 or t.shape[0] != batch:
            raise ValueError(f"the network's {name} has shape {tuple(t.shape)}: every parameter and buffer "
                             f"needs the seed dimension ({batch}) first")
    u = torch.zeros(batch, controller.input_size(n), dtype=dtype) if u is None else u
    try:
        out = network_forward(network, dict(network.named_parameters()), u)
    except RuntimeError as exc:
        site = data_dependent_site(exc)
        if site is not None:  # (a network of single-seed copies runs under vmap: the eager loop cannot run it either)
            raise ValueError(branches_message(component_name(network), site)) from None
        raise ValueError(f"the network does not take the controller's {u.shape[1]} inputs "
                         f"({str(exc).splitlines()[0]})") from None
    if tuple(out.shape) != (batch, n):
        raise ValueError(f"the network gives outputs of shape {tuple(out.shape)}, the loop needs ({batch}, {n})")
    refuse_non_finite(network, out, u, "at the first sample")
    for name in ("learning_rate", "momentum"):
        value = getattr(learning, name, None)
        if isinstance(value, torch.Tensor) and value.dim() == 1 and value.shape[0] != batch:
            raise ValueError(f"{value.shape[0]} per-seed values of the rule's {name} for {batch} seeds")
    if batch >= 2:
        check_seed_independence(network, controller.input_size(n), dtype)


def refuse_non_finite(network, q_n: torch.Tensor, u: torch.Tensor, where: str) -> None:
    """``ValueError`` (one line) when the network's output ``q_n`` (B, K) is not finite on any seed
    for inputs ``u`` (B, I) and weights that are: a bug of the network's, which no path runs around
    (every seed would diverge at its first sample). A network that fails on some seeds only is left
    to the divergence check, which freezes those seeds and says so."""
    weights_finite = all(bool(torch.isfinite(p).all()) for p in network.parameters())
    rows = torch.isfinite(q_n.reshape(q_n.shape[0], -1)).all(-1)
    if bool(rows.any()) or not (weights_finite and bool(torch.isfinite(u).all())):
        return
    bad = q_n.detach()[~torch.isfinite(q_n.detach())][0]
    raise ValueError(f"{component_name(network)} gives a non-finite output ({float(bad)}) on every seed {where}, "
                     "its inputs and weights finite: every seed would diverge at once")


def check_seed_independence(network, inputs: int, dtype: torch.dtype) -> None:
    """The network protocol: seed b's output depends on seed b's tensors only (the kernel
    computes each seed alone). Checked on two seeds against each alone."""

    def varied(t):  # distinct values per seed, so that zero weights cannot hide a mixing
        if not t.dtype.is_floating_point:
            return t.detach()
        pattern = torch.linspace(0.5, 1.5, t[:2].numel(), dtype=t.dtype).reshape(t[:2].shape)
        return t.detach()[:2] + 0.1 * pattern

    tensors = {k: varied(t) for k, t in [*network.named_parameters(), *network.named_buffers()]}
    u = torch.linspace(-1.0, 1.0, 2 * inputs, dtype=dtype).reshape(2, inputs)

    def forward(part):
        return torch.func.functional_call(network, {k: t[part] for k, t in tensors.items()}, (u[part],))

    together, alone = forward(slice(0, 2)), torch.cat([forward(slice(0, 1)), forward(slice(1, 2))])
    tolerance = 1000 * torch.finfo(dtype).eps  # a batched product may sum in another order
    # (a value that is not finite is the same when it is so both ways: not a mixing; the divergence
    # check and refuse_non_finite deal with it)
    if not torch.allclose(together, alone, rtol=tolerance, atol=tolerance, equal_nan=True):
        raise NotFusable(f"{component_name(network)} mixes seeds (seed 0's output changes with seed 1's "
                         "tensors), and the fused kernel computes every seed alone")


def check_sample_per_seed(controller, network, learning, reference, q: torch.Tensor, qd: torch.Tensor,
                          state: dict[str, torch.Tensor]) -> None:
    """The kernel computes every seed alone: at the first sample, seed 0's torque, network output,
    learned update (the rule's new weights and memory: a network input that reads other seeds
    reaches them through the gradient even while the output weights are zero) and new component
    state must not change when the other seeds' q and q̇ do. Two eager control samples of the whole
    batch, the second with seeds 1.. moved: :class:`NotFusable` naming the components where seed
    0's differ (``tau - tau.mean(0)``, ``u - u.mean(0)``). q, qd: (B, n). Friction, sensors and
    observers are not probed here."""
    from neurosmc.simulation.control_sample import control_sample

    if q.shape[0] < 2:
        return
    params = {} if network is None else {k: p.detach() for k, p in network.named_parameters()}
    memory = {} if learning is None or network is None else learning.initial_memory(params)
    active = torch.ones(q.shape[0], dtype=torch.bool, device=q.device)
    ref = [x[0].to(q.dtype) for x in (reference.q, reference.qd, reference.qdd)]
    off = torch.full_like(q, 0.01)  # every seed off the path (at it, s = 0 and nothing learns at this sample)
    moved = off.clone()
    moved[1:] += torch.linspace(0.01, 0.02, q[1:].numel(), dtype=q.dtype).reshape(q[1:].shape)

    def seed_zero(shift):
        with torch.no_grad():
            out = control_sample(controller, network, learning if network is not None else None, q + shift,
                                 qd + 10 * shift, *ref, params, memory, active, dict(state))
        tensors = [out.control.tau, out.q_n, *out.params.values(), *out.memory.values(), *out.state.values()]
        return [t[:1] for t in tensors if t is not None]

    tolerance = 1000 * torch.finfo(q.dtype).eps
    if not all(torch.allclose(a, b, rtol=tolerance, atol=tolerance, equal_nan=True)
               for a, b in zip(seed_zero(off), seed_zero(moved), strict=True)):
        names = " / ".join(component_name(c) for c in (controller, network, learning) if c is not None)
        raise NotFusable(f"{names} mixes seeds (seed 0's torque, network or update changes with the other seeds' "
                         "states), and the fused kernel computes every seed alone")
