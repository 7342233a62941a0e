"""Capture component code as an aten graph for one seed, with torch's own tracing.

A component of the closed loop (network, controller, learning rule, friction, metrics) is ordinary
torch code on (B, ...) tensors. :func:`capture` runs it once on ONE seed's tensors (B = 1) under
``make_fx`` (functionalised, so in-place updates become plain operations) and returns the graph of
aten operations it performed, which :mod:`neurosmc.codegen.lowering` turns into code for a SIMD
lane. The per-seed tensors a module holds (a network's parameters and buffers, a per-seed friction
coefficient) are swapped for their one-seed slices while tracing (``torch.func.functional_call``),
so they become inputs of the graph; any other tensor the code holds is a constant of the graph.

Shapes: every per-seed tensor has the seed dimension B first; its one-seed example is ``t[:1]``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping

import torch
from torch import fx, nn

from neurosmc.codegen import torch_api


class CaptureError(Exception):
    """The code could not be captured as a graph (data-dependent control flow, say)."""


@dataclasses.dataclass(frozen=True)
class Captured:
    """graph: the aten graph; inputs: the placeholders' names in order (the per-seed tensors of
    the modules first, then the function's arguments); outputs: the names of the graph's outputs."""

    graph: fx.GraphModule
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]


class _Holder(nn.Module):
    """The modules whose tensors are swapped while tracing, under one root."""

    def __init__(self, modules: Mapping[str, nn.Module]):
        super().__init__()
        for name, module in modules.items():
            self.add_module(name, module)

    def forward(self, thunk: Callable):
        return thunk()


def one_seed(t: torch.Tensor) -> torch.Tensor:
    """A per-seed tensor's first seed, keeping the seed dimension: (B, ...) -> (1, ...)."""
    return t.detach()[:1].clone()


def module_tensors(modules: Mapping[str, nn.Module]) -> dict[str, torch.Tensor]:
    """The per-seed tensors of ``modules`` by dotted name (``network.weight``): every parameter
    and buffer of each (B first)."""
    out = {}
    for prefix, module in modules.items():
        for name, t in [*module.named_parameters(), *module.named_buffers()]:
            out[f"{prefix}.{name}"] = t
    return out


def capture(function: Callable[..., Mapping[str, torch.Tensor | None]], arguments: Mapping[str, torch.Tensor],
            modules: Mapping[str, nn.Module] = {}, component: str = "the code") -> Captured:  # noqa: B006
    """The aten graph of ``function(**arguments)`` for one seed.

    Args:
        function: returns a dict of tensors (None entries are dropped from the outputs).
        arguments: example one-seed tensors (B = 1 where a seed dimension exists).
        modules: modules the function uses whose parameters and buffers are per seed (B first);
            traced with their one-seed slices, and inputs of the graph under ``<key>.<name>``.
        component: named in errors.
    """
    holder = _Holder(modules)
    swapped = {name: one_seed(t) for name, t in module_tensors(modules).items()}
    # one tensor object per input: the tracer follows objects, so one tensor passed twice would be one input
    arguments = {name: t.clone() for name, t in arguments.items()}
    names = tuple(swapped) + tuple(arguments)
    outputs: list[str] = []

    def traced(*flat):
        tensors = dict(zip(names[: len(swapped)], flat[: len(swapped)], strict=True))
        args = dict(zip(names[len(swapped):], flat[len(swapped):], strict=True))
        result = torch.func.functional_call(holder, tensors, (lambda: function(**args),), strict=False)
        outputs.clear()
        values = []
        for key, value in result.items():
            if value is not None:
                outputs.append(key)
                values.append(value)
        return tuple(values)

    try:
        traced(*swapped.values(), *arguments.values())  # once eagerly: lazily built constants exist before tracing
        graph = torch_api.make_fx(traced)(*swapped.values(), *arguments.values())
    except Exception as exc:  # tracing fails in many ways (data-dependent branches, unsupported ops)
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CaptureError(f"{component} could not be captured as a graph: {first}") from exc
    graph.graph.eliminate_dead_code()  # e.g. checks on constants the code made while it was traced
    graph.recompile()
    return Captured(graph, names, tuple(outputs))
