"""The lowering's interpreter: a captured graph run node by node on symbolic arrays, constants
folded by torch, tensor constants handed to the caller, the outputs returned."""

from __future__ import annotations

import operator
from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import fx

from neurosmc.codegen import arrays as array_form
from neurosmc.codegen.arrays import View
from neurosmc.codegen.lowering.elements import UnsupportedOperation, _packet
from neurosmc.codegen.lowering.operations import (
    _FILLS,
    _UNINITIALISED,
    TABLE,
    _dtype,
    as_array,
    from_tensor,
    is_constant,
)


def unknown_operations(graph: fx.GraphModule) -> list[str]:
    """The operations of ``graph`` the lowering has no entry for that act on a per-seed value
    (one that depends on an input of the graph; an operation on constants alone is evaluated by
    torch while the code is generated), as ``aten.<name>``, each once in graph order: what a run
    checks across all its components before it generates any code."""
    live: set[fx.Node] = set()
    unknown: dict[str, None] = {}
    for node in graph.graph.nodes:
        if node.op == "placeholder":
            live.add(node)
        elif node.op == "call_function" and any(n in live for n in node.all_input_nodes):
            live.add(node)
            name = _packet(node.target)
            if node.target is not operator.getitem and name not in TABLE and name not in _UNINITIALISED \
                    and name not in _FILLS:
                unknown[name.replace("::", ".")] = None
    return list(unknown)




class Lowering:
    """Interpret captured graphs on symbolic arrays.

    Args:
        component: named in errors ("RBFLikeNetwork", "the controller", ...).
        constant: maps a floating tensor constant of the graph to an object array of its shape
            (for instance run-time data of the kernel); default: its numbers, compiled in.
        unroll_limit: tensors of more elements (products of more multiply-adds) take the array
            form, loops (:mod:`neurosmc.codegen.arrays`); default :data:`~neurosmc.codegen.array_form.UNROLL_LIMIT`.
    """

    def __init__(self, component: str, constant: Callable[[torch.Tensor], np.ndarray] | None = None,
                 unroll_limit: int | None = None):
        self.component = component
        self.constant = constant or from_tensor
        self.unroll_limit = array_form.UNROLL_LIMIT if unroll_limit is None else unroll_limit
        self._missing: dict[str, str] = {}  # the operations it could not lower, with why, in graph order

    def run(self, graph: fx.GraphModule, inputs: Sequence) -> list:
        """Values of the graph's outputs for ``inputs``: one per placeholder, each an object
        array of the placeholder's shape, a :class:`~neurosmc.codegen.arrays.View`, or a callable
        giving one (made only if used). An output is an object array at or below the unroll
        limit, a view above it."""
        with array_form.unroll_limit(self.unroll_limit):
            return self._run(graph, inputs)

    def _run(self, graph: fx.GraphModule, inputs: Sequence) -> list:
        env: dict[fx.Node, object] = {}
        placeholders = [n for n in graph.graph.nodes if n.op == "placeholder"]
        if len(placeholders) != len(inputs):
            raise ValueError(f"the graph takes {len(placeholders)} inputs, {len(inputs)} given")
        given = dict(zip(placeholders, inputs, strict=True))
        for node in graph.graph.nodes:
            if node.op == "placeholder":
                if node.users:
                    value = given[node]
                    env[node] = as_array(value() if callable(value) else value)
                    self._check(node, env[node])
            elif node.op == "get_attr":
                tensor = getattr(graph, node.target)
                env[node] = self.constant(tensor) if tensor.dtype.is_floating_point else from_tensor(tensor)
            elif node.op == "call_function":
                env[node] = self._call(node, env)
            elif node.op == "output":
                if self._missing:  # every operation it lacks at once, not the first
                    named = ", ".join(self._missing)
                    details = "; ".join(f"{op}: {why}" for op, why in self._missing.items() if why)
                    raise UnsupportedOperation(named, self.component, details)
                outputs = node.args[0]
                return [None if o is None else env[o] for o in (outputs if isinstance(outputs, list | tuple)
                                                               else [outputs])]
            else:
                raise UnsupportedOperation(node.op, self.component)
        raise ValueError("the graph has no output")

    def _call(self, node: fx.Node, env: dict):
        if node.target is operator.getitem:
            sequence, index = node.args
            return env[sequence][index]
        name = _packet(node.target)
        if name in _UNINITIALISED:  # its values are never read (the code writes them first): zeros, not garbage
            meta = node.meta["val"]
            return from_tensor(torch.zeros(meta.shape, dtype=meta.dtype))
        args = fx.node.map_arg(node.args, lambda n: env[n])
        kwargs = fx.node.map_arg(node.kwargs, lambda n: env[n])
        if name in _FILLS and _dtype(node) is not None and _dtype(node).is_floating_point:
            # a number made a tensor (a decomposition's constant, often float32 by default): its exact
            # value, as the kernel computes in one floating type (eager torch's kernels use the number)
            value = args[_FILLS[name]]
            if isinstance(value, int | float) and not isinstance(value, bool):
                return as_array(np.full(tuple(node.meta["val"].shape), float(value), dtype=object))
        if _all_constant(args, kwargs):
            try:
                value = node.target(*_tensors(node.args, args), **_tensors(node.kwargs, kwargs))
            except Exception as exc:  # torch refuses these constants: so would the eager code
                return self._missed(node, name, str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
            result = [from_tensor(v) for v in value] if isinstance(value, list | tuple) else from_tensor(value)
            return result
        handler = TABLE.get(name)
        if handler is None:
            return self._missed(node, name, "")
        try:
            result = handler(node, *args, **kwargs)
        except UnsupportedOperation as exc:
            return self._missed(node, name, exc.detail)
        except Exception as exc:  # arguments a handler does not take (an overload it does not know, say)
            return self._missed(node, name, f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
        if not isinstance(result, list):
            result = _settled(as_array(result), len(node.users))
            self._check(node, result)
        else:
            result = [_settled(r, 1) if isinstance(r, View) else r for r in result]
        return result

    def _missed(self, node: fx.Node, name: str, why: str):
        """Note an operation it cannot lower and go on with zeros of its shape in its place, so
        that the graph's other operations are looked at too (the run ends in one error naming all)."""
        operation = name.replace("::", ".")
        if operation not in self._missing or (why and not self._missing[operation]):
            self._missing[operation] = why
        def zeros(meta):
            return from_tensor(torch.zeros(meta.shape, dtype=meta.dtype)) if isinstance(meta, torch.Tensor) else meta

        meta = node.meta.get("val")
        return [zeros(m) for m in meta] if isinstance(meta, list | tuple) else as_array(zeros(meta))

    def _check(self, node: fx.Node, value: np.ndarray) -> None:
        expected = node.meta.get("val")
        if isinstance(expected, torch.Tensor) and tuple(expected.shape) != value.shape:
            raise UnsupportedOperation(_packet(node.target).replace("::", ".") if node.op == "call_function"
                                       else node.op, self.component,
                                       f"lowered to shape {value.shape}, torch gives {tuple(expected.shape)}")


def _settled(value, users: int):
    """A node's value as its consumers take it: a view at or below the unroll limit becomes an
    object array (its elements are then statements, or names of buffer elements); a lazy view
    that several consumers read, and that costs more than a few operations an element (or is
    small: an activation), is computed once into scratch space; a cheap one over a weight
    matrix is computed again by each (reading it back would cost more than its few operations)."""
    if not isinstance(value, View):
        return value
    if value.size <= array_form.limit():
        return array_form.to_objects(value)
    if value.lazy and users > 1 and (value.size <= 256 or array_form.statements_per_element(value) > 8):
        return array_form.materialize(value)
    return value


def _all_constant(args, kwargs) -> bool:
    leaves = []

    def visit(x):
        if isinstance(x, list | tuple):
            for y in x:
                visit(y)
        elif isinstance(x, dict):
            for y in x.values():
                visit(y)
        else:
            leaves.append(x)

    visit(args)
    visit(kwargs)
    return all(is_constant(x) for x in leaves if isinstance(x, np.ndarray | View))


def _tensors(spec, values):
    """The node's arguments with object arrays turned back into tensors of the recorded dtype."""
    if isinstance(spec, fx.Node):
        meta = spec.meta.get("val")
        dtype = getattr(meta, "dtype", None)
        return torch.tensor(values.tolist(), dtype=dtype) if isinstance(values, np.ndarray) else values
    if isinstance(spec, list | tuple):
        return type(spec)(_tensors(s, v) for s, v in zip(spec, values, strict=True))
    if isinstance(spec, dict):
        return {k: _tensors(spec[k], values[k]) for k in spec}
    return values
