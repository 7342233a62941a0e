"""The per-seed state of the loop's components: one protocol, every execution path.

A component that remembers something from one control sample to the next (an integral of the
error, a filter, a delay line, a counter, an adaptive estimate) declares it and never keeps it in
its own attributes:

- ``initial_state(batch, n, dtype, device) -> {name: (B, ...) tensor}``: its state at the start of
  a run, a dict of per-seed tensors (floating point, B first);
- its step takes the state and returns the new one, the same names, shapes and dtypes. For a
  controller: ``__call__(e, ed[, q_n], state=state)`` returning ``ControlOutput(..., state=new)``;
  for a sensor (what the controller measures of the state): ``corrupted(q, qd, noise, state=state)``
  returning ``(q, qd, new)`` (:meth:`neurosmc.simulation.Plant.sense`); for a friction model, whose
  state is continuous and integrated with the arm: ``friction(q, qd, state=state)`` returning
  ``(f, rates)``, the state's time derivatives by the same names (:meth:`Plant.rates
  <neurosmc.simulation.Plant.rates>`).

The loop owns the state (:func:`neurosmc.simulation.simulate`): it starts it from
``initial_state`` (or from the state a previous run ended with, to resume), passes it in, keeps
the new one (a seed that diverges keeps its last state, like its q and q̇; a state that is not
finite counts as diverging), shows it to observers (``Sample.state``, the record field ``state``)
and hands the final state back (``SimulationResult.state``). The fused kernel keeps it per seed
beside the network's weights, from the same torch code. The learning rules' memory
(:mod:`neurosmc.learning.momentum`) and the accumulating observers' state
(:mod:`neurosmc.simulation.observers`) have the same shape.

Keys in the loop's dict are ``<kind>.<name>`` (``controller.integral``, ``sensor.q_last``): the names of the state
blocks in the fused kernel. What a component changes in its own attributes when called is refused
on every path (:mod:`neurosmc.simulation.mutation`).

Shapes: B seeds, n joints; each state tensor (B, ...) with its own per-seed shape.
"""

from __future__ import annotations

import torch

from neurosmc.codegen.capture import Refusal

Tensors = dict[str, torch.Tensor]

# the components whose state the loop carries
KINDS = ("controller", "sensor", "friction", "actuator", "motor", "disturbance", "load")
CONTINUOUS = ("friction", "motor", "load")  # kinds whose state is integrated with the arm (its rates, not a new value)
HELD = ("load",)  # of those, kinds whose rate is zero (held over the control period): generated code only reads them
PROTOCOL = "docs/guide/components.md, 'Components with state'"  # where a refusal points


class StateError(ValueError, Refusal):
    """A component's state is not what the protocol asks (one line: which and how); refused on
    every path, never a reason to run eagerly."""


def component_name(component) -> str:
    return getattr(component, "architecture", type(component).__name__)


def declares_state(component) -> bool:
    """Whether ``component`` declares per-seed state (has ``initial_state``)."""
    return component is not None and callable(getattr(component, "initial_state", None))


def declared_state(kind: str, component, batch: int, n: int, dtype: torch.dtype, device) -> Tensors:
    """The state ``component`` starts a run with, keyed ``<kind>.<name>``: ``initial_state``'s
    dict, checked (one-line ``ValueError``): names that are strings, (B, ...) floating-point
    tensors. {} for a component without state."""
    if kind not in KINDS:
        raise ValueError(f"the loop carries the state of {', '.join(KINDS)}, not of a {kind}")
    if not declares_state(component):
        return {}
    name = component_name(component)
    state = component.initial_state(batch, n, dtype=dtype, device=device)
    if not isinstance(state, dict):
        raise StateError(f"{name}.initial_state gave a {type(state).__name__}; it gives a dict of per-seed tensors "
                         f"({PROTOCOL})")
    out = {}
    for key, value in state.items():
        if not isinstance(key, str) or not key.isidentifier():
            raise StateError(f"{name}.initial_state names a state {key!r}; names are identifiers")
        if not isinstance(value, torch.Tensor) or value.dim() == 0 or value.shape[0] != batch:
            shape = tuple(value.shape) if isinstance(value, torch.Tensor) else type(value).__name__
            raise StateError(f"{name}.initial_state gave {key} of shape {shape}: a state has the seed dimension "
                             f"({batch}) first")
        if not value.dtype.is_floating_point:
            raise StateError(f"{name}.initial_state gave {key} as {value.dtype}: a state is floating point "
                             "(a counter too: a float counts exactly to 2^53)")
        out[f"{kind}.{key}"] = value.detach().to(dtype=dtype, device=device).clone()
    return out


def called_with_state(component, call, form: str):
    """``call()``, a component's step given its state: a step that takes no ``state=`` is one line
    (:class:`StateError`) naming the form the protocol calls, not a TypeError."""
    try:
        return call()
    except TypeError as exc:
        if "state" not in str(exc):
            raise
        raise StateError(f"{component_name(component)} declares a state (initial_state) but its call takes no "
                         f"state=: it is called as {form} ({PROTOCOL})") from None


def of_kind(state: Tensors, kind: str) -> Tensors:
    """The state of one component kind, by the component's own names."""
    prefix = f"{kind}."
    return {k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix)}


def kind_of(key: str) -> str:
    """The component kind a loop state name belongs to: ``controller`` of ``controller.integral``."""
    return key.partition(".")[0]


def continuous(state: dict) -> dict:
    """The loop's state of the kinds integrated with the arm (:data:`CONTINUOUS`), by loop name."""
    return {k: v for k, v in state.items() if kind_of(k) in CONTINUOUS}


def checked_step(kind: str, component, before: Tensors, after: Tensors | None) -> Tensors:
    """The new state a step returned (``after``, by the component's names) against the state it
    was given (``before``, the same): keyed ``<kind>.<name>``. A component that declared state
    must return all of it, and only it, in the same shapes; one that declared none returns none."""
    name = component_name(component)
    if not before:
        if after:
            raise StateError(f"{name} returned a state ({', '.join(after)}) but declares none: a component with "
                             f"state declares it with initial_state ({PROTOCOL})")
        return {}
    if after is None:
        raise StateError(f"{name} declares a state ({', '.join(before)}) but its call returned none: it returns "
                         f"the new state in its output ({PROTOCOL})")
    if set(after) != set(before):
        raise StateError(f"{name} returned the state {sorted(after)}; it declared {sorted(before)}")
    out = {}
    for key, old in before.items():
        new = after[key]
        if not isinstance(new, torch.Tensor) or new.shape != old.shape:
            shape = tuple(new.shape) if isinstance(new, torch.Tensor) else type(new).__name__
            raise StateError(f"{name} returned its state {key} of shape {shape}; it declared "
                             f"{tuple(old.shape)}")
        out[f"{kind}.{key}"] = new.to(old.dtype)
    return out


def shapes(state: Tensors) -> dict[str, tuple[int, ...]]:
    """Each state's per-seed shape, by its loop name."""
    return {k: tuple(v.shape[1:]) for k, v in state.items()}


def describe(state: Tensors) -> str:
    """``controller.integral (3,), controller.previous_tau (3,)``, or ``none``."""
    return ", ".join(f"{k} {tuple(v.shape[1:])}" for k, v in state.items()) or "none"
