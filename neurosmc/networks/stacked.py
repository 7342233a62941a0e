"""Ordinary single-seed torch modules as the loop's networks: one built per seed, stacked.

A network factory is called as ``factory(n_inputs=, n_outputs=)``
(and ``input_range=`` when it takes it) once per seed, under that seed's random state, so each seed
gets its own initialisation; it returns an ordinary ``nn.Module`` with ``forward(u: (I,)) -> (K,)``
(``nn.Linear``, ``nn.Sequential`` of any layers, a user's class). :class:`StackedNetwork` holds the
copies' tensors stacked, seed first (the torch recipe for ensembles: ``torch.func.vmap`` of
``functional_call``), and so is what the loop runs as the batch's network (:mod:`neurosmc.networks`): the
eager loop runs all seeds at once through ``vmap``, the fused kernel captures one seed's module as
written. What has ``requires_grad`` learns (a parameter of the stack); what does not (a frozen
random layer, ``requires_grad_(False)``) and the modules' buffers are fixed per-seed constants.

:func:`sequential` builds an ``nn.Sequential`` from a list of layers whose sizes the loop fills in
(for the ``network=sequential`` option).
"""

from __future__ import annotations

import copy
import functools
import inspect
from collections.abc import Callable, Sequence

import torch
from torch import nn


class StackedNetwork(nn.Module):
    """B copies of one architecture, the seed dimension first.

    Args:
        copies: one module per seed, the same architecture (the same tensor names and shapes),
            each mapping u: (I,) to (K,).

    Parameters: each learned tensor of the copies under its name with ``.`` written ``__``, (B, ...).
    Buffers: the fixed ones, likewise.
    """

    def __init__(self, copies: Sequence[nn.Module]):
        super().__init__()
        if not copies or not all(isinstance(c, nn.Module) for c in copies):
            raise ValueError("a network factory must return an nn.Module for each seed")
        first = copies[0]
        tensors = [dict([*c.named_parameters(), *c.named_buffers()]) for c in copies]
        shapes = {name: tuple(t.shape) for name, t in tensors[0].items()}
        if any({name: tuple(t.shape) for name, t in other.items()} != shapes for other in tensors[1:]):
            raise ValueError(f"the factory's modules differ between seeds ({type(first).__name__}): every seed needs "
                             "the same architecture")
        learned = {name for name, p in first.named_parameters() if p.requires_grad}
        self._names: dict[str, str] = {}  # attribute -> the module's own dotted name
        for name in tensors[0]:
            attribute = name.replace(".", "__")
            self._names[attribute] = name
            stacked = torch.stack([t[name].detach() for t in tensors]).contiguous()
            if name in learned:
                self.register_parameter(attribute, nn.Parameter(stacked))
            else:
                self.register_buffer(attribute, stacked)
        self._base = [copy.deepcopy(first).to("meta")]  # the architecture only (a list: not a submodule)
        self.architecture = type(first).__name__

    def _tensors(self) -> dict[str, torch.Tensor]:
        return {self._names[a]: t for a, t in [*self.named_parameters(), *self.named_buffers()]}

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        """u: (B, I) -> q_n: (B, K); one seed's module as written when B = 1 (what the fused kernel
        captures), all seeds through ``vmap`` otherwise."""
        base, tensors = self._base[0], self._tensors()
        if u.shape[0] == 1:
            one = {name: t[0] for name, t in tensors.items()}
            return torch.func.functional_call(base, one, (u[0],))[None]
        return torch.func.vmap(lambda t, x: torch.func.functional_call(base, t, (x,)))(tensors, u)

    def output_layer(self) -> tuple[str, ...]:
        """The learned parameters of the architecture's output layer, by this stack's names: those
        its class lists in ``OUTPUT_LAYER`` (module names), or an ``nn.Sequential``'s last
        ``nn.Linear``; a one-line ``ValueError`` otherwise (what learning=lewis needs)."""
        base = self._base[0]
        declared = getattr(base, "OUTPUT_LAYER", None)
        if declared is None and isinstance(base, nn.Sequential) and isinstance(base[-1], nn.Linear):
            declared = tuple(f"{len(base) - 1}.{name}" for name, _ in base[-1].named_parameters())
        if declared is None:
            raise ValueError(f"{self.architecture} does not say which parameters are its output layer: give its class "
                             "OUTPUT_LAYER = (names of the parameters q_n is linear in), or end an nn.Sequential "
                             "with an nn.Linear")
        learned = {self._names[a]: a for a, _ in self.named_parameters()}
        missing = [name for name in declared if name not in learned]
        if missing:
            raise ValueError(f"{self.architecture}'s OUTPUT_LAYER names {missing}, which are not learned parameters")
        return tuple(learned[name] for name in declared)

    def per_seed(self, method: str, u: torch.Tensor) -> torch.Tensor:
        """u: (B, I) -> each seed's module's ``method`` on its row, stacked: (B, ...)
        (``net.per_seed("hidden", u)``: the hidden layer of every seed)."""
        base, tensors = self._base[0], self._tensors()
        wrapper = _Method(base, method)
        return torch.func.vmap(lambda t, x: torch.func.functional_call(
            wrapper, {f"base.{k}": v for k, v in t.items()}, (x,)))(tensors, u)

    def extra_repr(self) -> str:
        seeds = next(iter(self._tensors().values())).shape[0] if self._names else 0
        return f"seeds={seeds}, architecture={self.architecture}"


class _Method(nn.Module):
    """A module's other method as a forward (for :meth:`StackedNetwork.per_seed`)."""

    def __init__(self, base: nn.Module, method: str):
        super().__init__()
        self.base, self.method = base, method

    def forward(self, x):
        return getattr(self.base, self.method)(x)


def takes(factory: Callable, name: str, by_name: bool = False) -> bool:
    """Whether ``factory`` accepts the keyword ``name`` (or any keyword, unless ``by_name``: only
    a parameter of that name counts)."""
    try:
        parameters = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return False
    return name in parameters or not by_name and any(p.kind is inspect.Parameter.VAR_KEYWORD
                                                     for p in parameters.values())


def stacked(factory: Callable[..., nn.Module], seeds: Sequence[int], n_inputs: int, n_outputs: int,
            dtype: torch.dtype = torch.float64, device: str | torch.device = "cpu", **extra) -> StackedNetwork:
    """The factory's single-seed module built for each seed (under ``torch.manual_seed(seed)``,
    the caller's random state kept), in ``dtype`` on ``device``, stacked. ``extra``: keywords
    the factory is also given (``input_range``)."""
    copies = []
    for seed in seeds:
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(seed))
            module = factory(n_inputs=n_inputs, n_outputs=n_outputs, **extra)
        if not isinstance(module, nn.Module):
            raise ValueError(f"the network factory returned {type(module).__name__}, not an nn.Module")
        copies.append(module.to(dtype=dtype, device=device))
    network = StackedNetwork(copies)
    probe = torch.zeros(n_inputs, dtype=dtype, device=device)
    with torch.no_grad():
        try:
            out = copies[0](probe)
        except (RuntimeError, ValueError, IndexError) as exc:
            raise ValueError(f"{network.architecture} does not take the controller's {n_inputs} inputs as a (u,) "
                             f"vector: {str(exc).splitlines()[0]}") from None
    if tuple(out.shape) != (n_outputs,):
        raise ValueError(f"{network.architecture} maps ({n_inputs},) to {tuple(out.shape)}: the loop needs "
                         f"({n_outputs},), one output per joint")
    return network


def sequential(n_inputs: int, n_outputs: int, layers: Sequence, zero_last: bool = True) -> nn.Sequential:
    """An ``nn.Sequential`` of ``layers`` with their sizes filled in: each entry is a module or a
    partial of one (Hydra's ``_partial_: true``) whose missing size arguments are given the width
    reaching it (``in_features``, ``in1_features``/``in2_features``, ``normalized_shape``,
    ``num_parameters``), the last one with a missing ``out_features`` given ``n_outputs``. With
    ``zero_last`` the last layer's parameters start at zero, so q_n(0) = 0 as in the paper's networks."""
    built, width = [], n_inputs
    for i, layer in enumerate(layers):
        if isinstance(layer, functools.partial) or (callable(layer) and not isinstance(layer, nn.Module)):
            given = layer.keywords if isinstance(layer, functools.partial) else {}
            fill = {}
            for name in ("in_features", "in1_features", "in2_features", "normalized_shape", "num_parameters"):
                if takes(layer, name) and name not in given:
                    fill[name] = width
            if takes(layer, "out_features") and "out_features" not in given:
                if i != len(layers) - 1:
                    raise ValueError(f"layer {i} of the sequential network needs out_features (only the last one's "
                                     "is filled in, with the number of joints)")
                fill["out_features"] = n_outputs
            layer = layer(**fill)
        if not isinstance(layer, nn.Module):
            raise ValueError(f"layer {i} of the sequential network is {type(layer).__name__}, not a torch.nn module")
        built.append(layer)
        with torch.no_grad():
            width = layer(torch.zeros(width)).shape[-1]
    if width != n_outputs:
        raise ValueError(f"the sequential network ends with {width} outputs, the arm has {n_outputs} joints")
    if zero_last:
        with torch.no_grad():
            for p in built[-1].parameters():
                p.zero_()
    return nn.Sequential(*built)
