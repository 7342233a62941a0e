"""Stores of new state: each value written into its region of a buffer it may itself read (a
state array updated in place), in an order that reads every old value before it is overwritten."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from neurosmc.codegen.arrays.loops import _flat, materialize, store_together
from neurosmc.codegen.arrays.views import Buffer, Index, View, as_view, is_contiguous_buffer
from neurosmc.codegen.symbolic import Function


def _span(position: Index, shape: Sequence[int], names: Sequence[str]) -> tuple[int, int]:
    """The lowest and highest value of ``position`` over the loop indices ``names`` (0 .. size − 1)."""
    low = high = position.const
    sizes = dict(zip(names, shape, strict=True))
    for name, coef in position.terms:
        extent = coef * (sizes.get(name, 1) - 1)
        low, high = low + min(0, extent), high + max(0, extent)
    return low, high


def store_arrays(f: Function, stores: Sequence[tuple[Buffer, object]]) -> None:
    """Write each value (a view or an object array of the target's size) into its target, a
    region of a buffer the values may themselves read (a state array updated in place).

    Values of one shape that read each other's targets only at the position they write (a weight
    and its momentum) are stored by one loop (:func:`store_together`). Otherwise a store must not
    overwrite what a later one still reads: a value that reads another target is stored before
    it, a value that reads its own target anywhere but at the position it writes (or that sits on
    a cycle of such reads) is first computed into scratch space. Object arrays (small values,
    element by element) are computed first, before any store."""
    pending = []
    for target, value in stores:
        shape = value.shape if isinstance(value, View | np.ndarray) else ()
        view = as_view(f, value)  # an object array's elements stored in scratch now, before any store
        if view.size != target.size:
            raise ValueError(f"a value of {view.size} elements stored into {target.size}")
        if is_contiguous_buffer(view) and view.source is target:
            continue  # unchanged
        pending.append((target, view.reshape(shape) if view.shape != tuple(shape) else view))
    names = {id(t): [f"j{d}" for d in range(v.ndim)] for t, v in pending}
    copied: set[int] = set()

    def reads(target, view, together=()) -> list[tuple[Buffer, bool]]:
        """[(a target it reads, whether only at the position it is written)] for a value not
        copied: ``target``'s own position, or that of a target of ``together`` (one shape, one
        loop: written in the same iteration)."""
        if id(target) in copied:
            return []
        index = [Index.of(n) for n in names[id(target)]]
        out = []
        for buffer, position in view.reads(index):
            low, high = _span(position, view.shape, names[id(target)])
            for other, _ in pending:
                if buffer.name == other.name and low < other.first + other.size and other.first <= high:
                    at = Index(other.first) + _flat(index, view.shape)
                    out.append((other, (other is target or any(other is t for t in together)) and position == at))
        return out

    while True:  # copy what sits on a cycle until the stores can be ordered
        groups = _store_groups(pending, reads)
        order, done = [], set()
        remaining = list(groups)
        blocked = None
        while remaining:  # a group is stored once every other group reading its targets is
            ready = [g for g in remaining if all(id(r) in done for r in _readers_of(g, remaining, reads))]
            if not ready:
                blocked = remaining[0]
                break
            order.extend(ready)
            done.update(id(g) for g in ready)
            remaining = [g for g in remaining if id(g) not in done]
        bad_self = [t for g in groups for t, v in g for other, same in reads(t, v, [m for m, _ in g])
                    if not same and any(other is m for m, _ in g)]
        if bad_self:
            copied.add(id(bad_self[0]))
            continue
        if blocked is None:
            break
        copied.add(id(next(t for t, v in blocked if reads(t, v))))
    views = {id(t): v for t, v in pending}
    for target, view in pending:  # the copies first, while every target still holds its old values
        if id(target) in copied:
            views[id(target)] = materialize(view)
    for group in order:
        store_together([(t, views[id(t)]) for t, _ in group])


def _store_groups(pending: list, reads: Callable) -> list[list]:
    """``pending``'s stores in groups one loop each can store: of one shape, connected by reads of
    each other's targets, each read only at the position written."""
    groups: list[list] = []
    for target, view in pending:
        for group in groups:
            together = [t for t, _ in group] + [target]
            between = [same for other, same in reads(target, view, together) if any(other is t for t, _ in group)]
            between += [same for t, v in group for other, same in reads(t, v, together) if other is target]
            if group[0][1].shape == view.shape and between and all(between):
                group.append((target, view))
                break
        else:
            groups.append([(target, view)])
    return groups


def _readers_of(group: list, remaining: list, reads: Callable) -> list:
    """The groups of ``remaining`` other than ``group`` whose values read a target of ``group``
    (each must be stored first)."""
    return [g for g in remaining if g is not group
            and any(any(other is m for m, _ in group) for t, v in g for other, _ in reads(t, v))]
