"""Components that change themselves when called: found and refused, on every execution path.

The loop can carry only the state it is given (:mod:`neurosmc.simulation.component_state`). A
component that rebinds a tensor attribute, writes into a parameter, buffer or tensor attribute in
place, or counts in a Python attribute when it is called would be frozen by the fused kernel's
capture (traced once, its attributes constants) and is outside the protocol on the eager loop too,
so it is refused before a run, in one line naming the component and the attribute.

The check calls the component's code twice on the same inputs and compares what it holds after the
first call with what it holds after the second: a cache filled at the first call (the gains per
dtype, say) is the same after the second, while a state kept in an attribute moves on. What is
compared: every attribute, and below it the items of lists, tuples and dicts and the attributes of
other objects (as deep as :data:`DEPTH`); a tensor by its identity and its version counter (which
every in-place write bumps), a Python number or string by its value, a tuple by its items, anything
else by identity.
"""

from __future__ import annotations

import functools
import hashlib
import types
from collections.abc import Callable, Mapping

import numpy as np
import torch

from neurosmc.codegen.capture import Refusal
from neurosmc.simulation.component_state import PROTOCOL, component_name

PROBE_CALLS = 2  # the component's code runs this many times before a run, on its first sample's inputs
DEPTH = 6  # how deep the snapshot goes into what a component holds
_VALUES = (str, bytes, int, float, bool, complex, type(None))  # compared by value
_OPAQUE = (type, types.ModuleType, types.FunctionType, types.MethodType, types.BuiltinFunctionType,
           functools.partial, torch.dtype, torch.device)  # compared by identity, not entered


class ComponentMutation(ValueError, Refusal):
    """A component changed its own attributes when called (one line: which and what)."""


def _tensor_key(t: torch.Tensor):
    try:
        version = t._version
    except RuntimeError:  # an inference tensor has no version counter: its data pointer at least
        version = t.data_ptr()
    return ("tensor", id(t), version, tuple(t.shape))


def snapshot(component) -> dict[str, tuple]:
    """What ``component`` holds, by attribute path (``.z``, ``._gains[...]``, ``.net._buffers['b']``)."""
    out: dict[str, tuple] = {}
    seen: set[int] = set()

    def visit(value, path: str, depth: int):
        if isinstance(value, torch.Tensor):
            out[path] = _tensor_key(value)
            return
        if isinstance(value, _VALUES):
            out[path] = ("value", type(value), value)
            return
        if isinstance(value, np.ndarray):
            out[path] = ("array", id(value), hashlib.sha256(value.tobytes()).digest())
            return
        if isinstance(value, _OPAQUE) or depth > DEPTH or id(value) in seen:
            out[path] = ("object", id(value))
            return
        seen.add(id(value))
        if isinstance(value, dict):
            out[path] = ("dict", id(value), tuple(map(repr, value)))
            children = [(f"{path}[{k!r}]", v) for k, v in value.items()]
        elif isinstance(value, tuple):  # a value: a new tuple of the same items is the same (the capture rebuilds them)
            out[path] = ("tuple", len(value))
            children = [(f"{path}[{i}]", v) for i, v in enumerate(value)]
        elif isinstance(value, list | set | frozenset):
            out[path] = (type(value).__name__, id(value), len(value))
            children = [(f"{path}[{i}]", v) for i, v in enumerate(value)] if not isinstance(value, set | frozenset) \
                else []
        elif hasattr(value, "__dict__") or _slots(value):
            out[path] = ("object", id(value), type(value))
            children = [(f"{path}.{k}", v) for k, v in _attributes(value)]
        else:
            out[path] = ("object", id(value))
            children = []
        for child_path, child in children:
            visit(child, child_path, depth + 1)

    seen.add(id(component))
    for key, value in _attributes(component):
        visit(value, f".{key}", 1)
    return out


def _slots(value) -> list[str]:
    return [name for cls in type(value).__mro__ for name in getattr(cls, "__slots__", ())
            if name not in ("__dict__", "__weakref__")]


def _attributes(value) -> list[tuple[str, object]]:
    """An object's attributes: its ``__dict__`` and its ``__slots__`` that are set."""
    found = list(vars(value).items()) if hasattr(value, "__dict__") else []
    for name in _slots(value):
        if hasattr(value, name):
            found.append((name, getattr(value, name)))
    return found


def _shown(path: str) -> str:
    """``.net._buffers['b']`` as a user writes it: ``net.b``; ``._parameters['w']``: ``w``."""
    for hidden in ("._parameters", "._buffers", "._modules"):
        path = path.replace(f"{hidden}['", ".").replace(f"{hidden}[", ".")
    return path.replace("']", "").lstrip(".")


def first_change(before: Mapping[str, tuple], after: Mapping[str, tuple]) -> str | None:
    """How what a component holds changed between two snapshots, in words, or None."""
    for path, old in before.items():
        new = after.get(path)
        if new == old:
            continue
        where = _shown(path)
        if new is None:
            return f"deletes its attribute {where}"
        if old[0] == "tensor" and new[0] == "tensor":
            if old[1] != new[1]:
                return f"rebinds its tensor attribute {where}"
            return f"writes into its tensor {where} in place"
        if old[0] == "value" and new[0] == "value":
            return f"changes its attribute {where} ({old[2]!r} to {new[2]!r})"
        if old[0] == "dict" and new[0] == "dict" and old[1] == new[1]:
            return f"changes the keys of its dict {where}"
        if old[0] == "list" and new[0] == "list" and old[1] == new[1]:
            return f"changes the length of its list {where}"
        if old[0] == "tuple" and new[0] == "tuple":
            return f"rebinds its tuple {where} to one of another length"
        return f"rebinds its attribute {where}"
    for path in after:
        if path not in before:
            return f"adds an attribute {_shown(path)}"
    return None


def refuse_mutation(call: Callable[[], object], components: Mapping[str, object]):
    """``call()`` twice, refusing (:class:`ComponentMutation`) a component among ``components``
    (a name each is known by -> the object; None entries skipped) whose attributes the second call
    changes; returns the second call's result."""
    components = {k: c for k, c in components.items() if c is not None}
    call()
    before = {k: snapshot(c) for k, c in components.items()}
    result = call()
    for key, component in components.items():
        change = first_change(before[key], snapshot(component))
        if change is not None:
            raise ComponentMutation(mutation_message(component, change))
    return result


def mutation_message(component, change: str) -> str:
    return (f"{component_name(component)} {change} when it is called: the loop cannot carry what a component "
            f"changes behind its back (the fused kernel would freeze it); declare it with initial_state and return "
            f"the new state from the call ({PROTOCOL})")
