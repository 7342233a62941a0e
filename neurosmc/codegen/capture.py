"""Capture component code as an aten graph for one seed, with torch's own tracing.

A component of the closed loop (network, controller, learning rule, friction, metrics) is ordinary
torch code on (B, ...) tensors. :func:`capture` runs it once on ONE seed's tensors (B = 1) under
``make_fx`` (functionalised, so in-place updates become plain operations) and returns the graph of
aten operations it performed, which :mod:`neurosmc.codegen.lowering` turns into code for a SIMD
lane. The per-seed tensors of the components become inputs of the graph, swapped for their
one-seed slices while tracing:

- the parameters and buffers of the ``nn.Module`` components (``torch.func.functional_call``),
  which must have the seed dimension B first;
- any other tensor a component holds (an attribute, or inside a list, tuple, dict or dataclass it
  holds: a plain class's per-seed gains, a cache of them) whose leading size is B, when the code
  needs it to be per seed: its outputs for one seed's inputs would otherwise have B rows (or it
  fails on them). Each such tensor is decided on its own (a capture without it), so one with a
  leading size that only happens to be B (a (3, 3) matrix, or a shared per-joint (3,), in a 3-seed
  run) stays a constant of the graph beside per-seed ones.

Every output is then checked to be one seed's (leading size 1), so a kernel never mixes seeds: a
component whose outputs are not is refused with its name (:class:`CaptureError`). Any other tensor
the code holds is a constant of the graph.

Shapes: every per-seed tensor has the seed dimension B first; its one-seed example is ``t[:1]``.
"""

from __future__ import annotations

import dataclasses
import functools
import sysconfig
import traceback
import types
from collections.abc import Callable, Mapping
from pathlib import Path

import torch
from torch import fx, nn

from neurosmc.codegen import torch_api


class CaptureError(Exception):
    """The code could not be captured as a graph (data-dependent control flow, say)."""


class Refusal(Exception):
    """Raised by the ``eager`` hook of :func:`capture` (a check of the caller's): passes through
    the capture unchanged."""


class HolderRebound(Exception):
    """The code rebound a per-seed tensor a component holds (``where``: the holder's key and the
    attribute path) while it was traced: a state kept in an attribute, which a graph cannot show."""

    def __init__(self, key: str, where: str):
        super().__init__(f"{key} rebinds {where}")
        self.key, self.where = key, where


@dataclasses.dataclass(frozen=True)
class Captured:
    """graph: the aten graph; inputs: the placeholders' names in order (the per-seed tensors of
    the components first, then the function's arguments); outputs: the names of the graph's
    outputs; per_seed: the (B, ...) tensor each per-seed input stands for, by its name."""

    graph: fx.GraphModule
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    per_seed: Mapping[str, torch.Tensor] = dataclasses.field(default_factory=dict)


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
            modules: Mapping[str, nn.Module] = {}, component: str = "the code",  # noqa: B006
            holders: Mapping[str, object] = {}, batch: int = 1,  # noqa: B006
            eager: Callable[[Callable[[], object]], object] | None = None) -> Captured:
    """The aten graph of ``function(**arguments)`` for one seed.

    Args:
        function: returns a dict of tensors (None entries are dropped from the outputs).
        arguments: example one-seed tensors (B = 1 where a seed dimension exists).
        modules: modules the function uses whose parameters and buffers are per seed (B first);
            traced with their one-seed slices, and inputs of the graph under ``<key>.<name>``.
        component: named in errors.
        holders: the components the function uses (any objects, modules among them), searched for
            other tensors of leading size ``batch`` when the code needs them per seed; such a tensor
            is an input of the graph under ``<key>:<where it is held>``.
        batch: B.
        eager: runs the function's eager call before the trace (``eager(run)`` returns what
            ``run()`` does); by default it is called once. The loop's check that a component does
            not change itself runs it twice (:mod:`neurosmc.simulation.mutation`).

    Raises :class:`CaptureError`, and :class:`HolderRebound` when the code rebinds a per-seed
    tensor a component holds.
    """
    for module in modules.values():
        for name, t in [*module.named_parameters(), *module.named_buffers()]:
            if t.dim() == 0 or t.shape[0] != batch:
                raise CaptureError(f"{type(module).__name__}.{name} has shape {tuple(t.shape)}: a per-seed tensor (a "
                                   f"parameter or buffer) needs the seed dimension ({batch}) first")
    try:
        return _capture(function, arguments, modules, component, {}, eager)
    except (CaptureError, Refusal) as plain:  # (a refusal of one seed's shapes may be a per-seed tensor's)
        held = held_tensors(holders, batch, modules) if batch > 1 else {}
        if not held:
            raise
        try:
            captured = _capture(function, arguments, modules, component, held, eager)
        except CaptureError:
            raise plain from None
        # per seed only what the code needs per seed: a tensor whose leading size only happens to be B
        # (a shared (n,) where n = B) stays a constant where the outputs are still one seed's without it
        for name in list(held):
            fewer = {key: place for key, place in held.items() if key != name}
            try:
                captured, held = _capture(function, arguments, modules, component, fewer, eager), fewer
            except (CaptureError, Refusal):  # its outputs (or a state it returns) are then not one seed's
                continue
        return captured


def _capture(function, arguments, modules, component, held: Mapping[str, _Place], eager=None) -> Captured:
    holder = _Holder(modules)
    full = module_tensors(modules)
    full.update({name: place.tensor for name, place in held.items()})
    swapped = {name: one_seed(t) for name, t in full.items()}
    # one tensor object per input: the tracer follows objects, so one tensor passed twice would be one input
    arguments = {name: t.clone() for name, t in arguments.items()}
    names = tuple(swapped) + tuple(arguments)
    in_modules = len(module_tensors(modules))
    outputs: list[str] = []

    def traced(*flat):
        tensors = dict(zip(names[:in_modules], flat[:in_modules], strict=True))
        args = dict(zip(names[len(swapped):], flat[len(swapped):], strict=True))
        with _installed(held, flat[in_modules: len(swapped)]):
            result = torch.func.functional_call(holder, tensors, (lambda: function(**args),), strict=False)
        outputs.clear()
        values = []
        for key, value in result.items():
            if value is not None:
                outputs.append(key)
                values.append(value)
        return tuple(values)

    def run():  # eagerly: lazily built constants exist before the trace
        return traced(*swapped.values(), *arguments.values())

    try:
        values = run() if eager is None else eager(run)
        _one_seeds(outputs, values, component)
        graph = torch_api.make_fx(traced)(*swapped.values(), *arguments.values())
    except (CaptureError, HolderRebound, Refusal):
        raise
    except Exception as exc:  # tracing fails in many ways (data-dependent branches, unsupported ops)
        site = data_dependent_site(exc)
        if site is not None:
            raise CaptureError(branches_message(component, site, graph_only=True)) from exc
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CaptureError(f"{component} could not be captured as a graph: {first}") from exc
    graph.graph.eliminate_dead_code()  # e.g. checks on constants the code made while it was traced
    graph.recompile()
    return Captured(graph, names, tuple(outputs), full)


def _one_seeds(names: list[str], values, component: str) -> None:
    """CaptureError unless every output is one seed's: a leading size of 1."""
    for name, value in zip(names, values, strict=True):
        shape = tuple(value.shape) if isinstance(value, torch.Tensor) else None
        if shape is None or len(shape) == 0 or shape[0] != 1:
            raise CaptureError(f"{component} gives {name} of shape {shape} for one seed: every output needs the seed "
                               "dimension first (a tensor it makes or holds mixes the seeds)")


# --- diagnoses ------------------------------------------------------------------------------------

_DATA_DEPENDENT = ("data-dependent control flow", "data dependent", "_local_scalar_dense")  # torch's words for it
_LIBRARY = (Path(torch.__file__).resolve().parent, Path(__file__).resolve().parent.parent,
            Path(sysconfig.get_paths()["stdlib"]).resolve())  # torch, neurosmc, Python's own
_INSTALLED = tuple({Path(sysconfig.get_paths()[key]).resolve() for key in ("purelib", "platlib")})  # (may lie
# under the standard library's folder, as on a system Python: a user's installed package is theirs)


def data_dependent_site(exc: BaseException) -> str | None:
    """Where code branched on a tensor's value (a Python ``if``, ``bool()``, ``.item()`` of a
    tensor), for the exception torch raised there (vmap's or the tracer's): ``my_nets.py:11 in
    forward (`if u.sum() > 0:`)``, the innermost frame outside torch, neurosmc and Python's own
    library (else outside torch and Python's); None when the exception is not about that."""
    chain, seen = [], exc
    while seen is not None and seen not in chain:
        chain.append(seen)
        seen = seen.__cause__ or seen.__context__
    if not any(word in str(e).lower() for e in chain for word in _DATA_DEPENDENT):
        return None
    frames = [f for e in chain for f in traceback.extract_tb(e.__traceback__)]

    def library(frame, with_neurosmc: bool) -> bool:
        path = Path(frame.filename).resolve()
        torch_root, neurosmc_root, stdlib = _LIBRARY
        if path.is_relative_to(torch_root) or (with_neurosmc and path.is_relative_to(neurosmc_root)):
            return True
        return path.is_relative_to(stdlib) and not any(path.is_relative_to(root) for root in _INSTALLED)

    own = [f for f in frames if not library(f, True)] or [f for f in frames if not library(f, False)]
    if not own:
        return "in the component's code"
    frame = own[-1]
    line = (frame.line or "").split("  # ")[0].strip()  # the code without its trailing comment
    code = f" (`{line}`)" if line else ""
    return f"{Path(frame.filename).name}:{frame.lineno} in {frame.name}{code}"


def branches_message(component: str, site: str, graph_only: bool = False) -> str:
    """One line: where ``component`` branched on a value, and why that cannot run (``graph_only``:
    only the fused kernel's graph cannot; else the seeds' copies under vmap cannot either)."""
    why = ("the fused kernel is one graph per sample, which cannot branch on values" if graph_only else
           "the loop computes every seed at once (a network's single-seed copies under torch.func.vmap) and the "
           "fused kernel as a graph, so control flow cannot depend on values")
    return f"{component} branches on a tensor's value at {site}: {why} (torch.where selects instead)"


# --- tensors held by plain objects --------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Place:
    """Where a held tensor is: (the object at the root, the steps from there: an attribute name or
    an item's key each) for every place that holds it."""

    tensor: torch.Tensor
    places: list[tuple[object, tuple]]


_DEPTH = 6  # how deep the search goes into what a component holds
_LEAVES = (str, bytes, int, float, bool, type(None), type, types.ModuleType, types.FunctionType, types.MethodType,
           types.BuiltinFunctionType, functools.partial, torch.dtype, torch.device)


def held_tensors(holders: Mapping[str, object], batch: int,
                 modules: Mapping[str, nn.Module] = {}) -> dict[str, _Place]:  # noqa: B006
    """The tensors of leading size ``batch`` the objects hold, by name ``<key>:<where>``: in their
    attributes and, below those, in lists, tuples, dicts and other objects' attributes (not the
    parameters and buffers of ``modules``, which functional_call swaps)."""
    found: dict[int, tuple[str, _Place]] = {}
    seen: set[int] = set()
    skipped = {id(t) for t in module_tensors(modules).values()}

    def visit(root, value, steps, label, depth):
        if isinstance(value, torch.Tensor):
            if value.dim() > 0 and value.shape[0] == batch and id(value) not in skipped:
                found.setdefault(id(value), (label, _Place(value, [])))[1].places.append((root, steps))
            return
        if depth > _DEPTH or id(value) in seen or isinstance(value, _LEAVES):
            return
        seen.add(id(value))
        for step, child in _children(value):
            visit(root, child, (*steps, step), label + _shown(step), depth + 1)

    for key, obj in holders.items():
        if obj is not None and not isinstance(obj, _LEAVES):
            seen.add(id(obj))
            for step, child in _children(obj):
                visit(obj, child, (step,), key + ":" + _shown(step).removeprefix("."), 1)
    return dict(found.values())


def _children(value) -> list:
    """(step, child) for what ``value`` holds: the items of a list, tuple or dict, else the
    attributes of an object that has them."""
    if isinstance(value, dict):
        return [(("item", k), v) for k, v in value.items()]
    if isinstance(value, list | tuple):
        return [(("item", i), v) for i, v in enumerate(value)]
    return [(("attr", k), v) for k, v in vars(value).items()] if hasattr(value, "__dict__") else []


def _shown(step) -> str:
    kind, key = step
    return f".{key}" if kind == "attr" else f"[{key!r}]"


def _with(container, step, value):
    """``container`` with its child at ``step`` replaced: in place (an attribute set in the
    object's own dict, past any ``__setattr__``), or a new tuple for a tuple."""
    kind, key = step
    if kind == "attr":
        vars(container)[key] = value
        return container
    if isinstance(container, tuple):
        items = list(container)
        items[key] = value
        return type(container)(*items) if hasattr(container, "_fields") else tuple(items)
    container[key] = value
    return container


def _put(container, steps: tuple, value):
    """``container`` with the value at ``steps`` below it replaced (rebuilding tuples on the way)."""
    if len(steps) == 1:
        return _with(container, steps[0], value)
    kind, key = steps[0]
    child = getattr(container, key) if kind == "attr" else container[key]
    rebuilt = _put(child, steps[1:], value)
    return container if rebuilt is child else _with(container, steps[0], rebuilt)


def _get(container, steps: tuple):
    for kind, key in steps:
        container = vars(container)[key] if kind == "attr" else container[key]
    return container


class _installed:
    """The held tensors' places hold ``values`` (in order) inside the block, their own after it.
    A place that no longer holds the value installed was rebound by the code: :class:`HolderRebound`."""

    def __init__(self, held: Mapping[str, _Place], values):
        self.labels, self.held, self.values = list(held), list(held.values()), list(values)

    def __enter__(self):
        for place, value in zip(self.held, self.values, strict=True):
            for root, steps in place.places:
                _put(root, steps, value)

    def __exit__(self, kind, *exc):
        rebound = None
        for label, place, value in zip(self.labels, self.held, self.values, strict=True):
            for root, steps in place.places:
                try:
                    still = _get(root, steps) is value
                except (KeyError, IndexError, TypeError):
                    still = False
                if not still and rebound is None:
                    rebound = label
                _put(root, steps, place.tensor)
        if rebound is not None and kind is None:
            key, _, where = rebound.partition(":")
            raise HolderRebound(key, where)
