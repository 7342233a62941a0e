"""The array form's operations as C++ loop nests: stores of a view, elementwise maps, reductions,
matrix products in blocks of independent accumulators, concatenation; loops specialised on
masks they do not change."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence

import numpy as np

from neurosmc.codegen.arrays.views import (
    ACCUMULATORS,
    BLOCK,
    Buffer,
    Elementwise,
    Index,
    Numbers,
    Reshaped,
    Uniform,
    View,
    _number,
    as_view,
    function_of,
    is_contiguous_buffer,
    to_objects,
)
from neurosmc.codegen.symbolic import Finite, Function, Mask, Var


class _Loops:
    """A nest of C++ for loops over ``shape`` (a dimension of size 1 is index 0, no loop); the
    body is what is emitted inside the ``with`` block."""

    def __init__(self, f: Function, shape: Sequence[int]):
        self.f, self.shape = f, tuple(shape)

    def __enter__(self) -> list[Index]:
        indices, self.opened = [], 0
        for size in self.shape:
            if size == 1:
                indices.append(Index(0))
                continue
            name = self.f.loop_index()
            self.f.statement(f"for (int64_t {name} = 0; {name} < {size}; ++{name}) {{")
            self.opened += 1
            indices.append(Index.of(name))
        self.f.open_scope()
        return indices

    def __exit__(self, *exc):
        self.f.close_scope()
        for _ in range(self.opened):
            self.f.statement("}")


def _flat(index: Sequence[Index], shape: Sequence[int]) -> Index:
    position, step = Index(0), 1
    for i, size in zip(reversed(index), reversed(shape), strict=True):
        position = position + i.scaled(step)
        step *= size
    return position


def store(view: View, target: Buffer) -> None:
    """A loop writing ``view``'s elements into ``target`` in row-major order."""
    store_together([(target, view)])


_CONSTANT_ELEMENT = re.compile(r"^[A-Z]\[(\d+)\]$")  # an array's element at a fixed position (T[731])


def _specialised(f: Function, emit_loops: Callable[[], None], targets: Sequence[Buffer] = ()) -> None:
    """The loop nest ``emit_loops()`` writes, with a copy of it in front for the case every
    selection on a mask the loops do not change (a seed's learning stops when it is lost; a seed
    caught diverging keeps its weights) goes the way that computes: that copy has no selections,
    and runs when each such mask is all set, or all clear, in the group's lanes. Both copies give
    the same numbers bit for bit. A mask is taken where every selection on it prefers one side:
    a value over a number, a computed value over an element of ``targets`` (its old value)."""
    mark, start, outer = f.mark(), len(f.lines), f.selections
    f.selections = []
    try:
        emit_loops()
        selections = f.selections
    finally:
        f.selections = outer
    general = f.lines[start:]
    sides: dict[str, set] = {}  # each mask's preferred sides (None: no side, or the mask may change)
    for name, if_true, if_false in selections:
        invariant = f.made_before(name, mark) or _fixed_element(name, targets)
        sides.setdefault(name, set()).add(_preferred(if_true, if_false, targets) if invariant else None)
    assumed = {name: next(iter(side)) for name, side in sides.items() if len(side) == 1 and None not in side}
    if not assumed:
        return
    del f.lines[start:]
    condition = " && ".join(f"{name}.zero_mask() == {'0' if value else '(1 << V::size()) - 1'}"
                            for name, value in assumed.items())
    f.statement(f"if ({condition}) {{")
    known = f.assumed
    f.assumed = {**known, **assumed}
    try:
        emit_loops()
    finally:
        f.assumed = known
    f.statement("} else {")
    f.lines.extend(general)
    f.statement("}")


def _preferred(if_true, if_false, targets: Sequence[Buffer]) -> bool | None:
    """Which side of a selection computes: True for ``if_true``, False for ``if_false``, None if
    neither is plainly so."""
    def kind(x):  # 0: a number, 1: an old value of a target, 2: a value
        if not isinstance(x, Var):
            return 0
        return 1 if any(x.name.startswith(f"{t.name}[") for t in targets) else 2
    a, b = kind(if_true), kind(if_false)
    return None if a == b else a > b


def _fixed_element(name: str, targets: Sequence[Buffer]) -> bool:
    """Whether ``name`` is an array element at a fixed position that no target covers (so the
    loops do not change it)."""
    found = _CONSTANT_ELEMENT.match(name)
    if found is None:
        return False
    position = int(found.group(1))
    return not any(name.startswith(f"{t.name}[") and t.first <= position < t.first + t.size for t in targets)


def store_together(stores: Sequence[tuple[Buffer, View]]) -> None:
    """One loop writing each view of ``stores`` (all of one shape) into its target: every
    element's values are computed (their common parts once) before any of them is written, so a
    value may read another's target at the position it writes. Specialised for the masks it
    selects on (:func:`_specialised`)."""
    _specialised(stores[0][1].f, lambda: _store_loops(stores), [target for target, _ in stores])


def _store_loops(stores: Sequence[tuple[Buffer, View]]) -> None:
    f, shape = stores[0][1].f, stores[0][1].shape
    with _Loops(f, shape) as index:
        written = []
        for target, view in stores:
            value = view.element(index)
            if target.mask:
                operand = f.mask_operand(value)
                operand = f.emit_mask(operand).name if len(stores) > 1 else operand
            else:
                operand = f.operand(_number(value))
                operand = f.emit(operand).name if len(stores) > 1 else operand
            written.append((target, operand))
        for target, operand in written:
            f.statement(f"{target.name}[{Index(target.first) + _flat(index, shape)}] = {operand};")


def _is_mask_valued(view: View) -> bool:
    """Whether the view's elements are truth values (evaluated on a throwaway function)."""
    source = view.source
    if isinstance(source, Buffer):
        return source.mask
    if isinstance(source, Uniform):
        return isinstance(source.value, bool)
    if isinstance(source, Numbers):
        return source.boolean
    probe = Function(view.f.ctype)
    return isinstance(_probe(view, probe), Mask | bool)


def _probe(view: View, f: Function):
    """The element of ``view`` evaluated on stand-ins in ``f`` (to learn its kind, no code kept)."""
    def rebuilt(v):
        if not isinstance(v, View):
            return v if not isinstance(v, Var) else (Mask if isinstance(v, Mask) else Var)(f, "x")
        source = v.source
        if isinstance(source, Buffer):
            return View(Buffer(f, "x", 0, source.size, source.mask), v.shape, v.offset, v.strides)
        if isinstance(source, Elementwise):
            inputs = [rebuilt(x) for x in source.inputs]
            return View(Elementwise(f, source.fn, inputs, source.shape), v.shape, v.offset, v.strides)
        if isinstance(source, Reshaped):
            return View(Reshaped(rebuilt(source.view)), v.shape, v.offset, v.strides)
        return v
    return rebuilt(view).element([0] * view.ndim)


def statements_per_element(view: View) -> int:
    """How many statements one element of ``view`` takes (evaluated on a throwaway function)."""
    probe = Function(view.f.ctype)
    _probe(view, probe)
    return len(probe.lines)


def materialize(view: View) -> View:
    """The view stored in scratch space (a loop), as a contiguous buffer's view; a contiguous
    buffer view is itself."""
    if is_contiguous_buffer(view):
        return view
    f = view.f
    target = Buffer(f, "T", f.reserve(max(1, view.size)), view.size, _is_mask_valued(view))
    store(view, target)
    return View(target, view.shape)


# --- operations ----------------------------------------------------------------------------------


def elementwise(fn: Callable, *arguments) -> View:
    """``fn`` elementwise over the arguments (views, object arrays, scalars) with NumPy's
    broadcasting, as a lazy view: evaluated inside whichever loop consumes it."""
    f = function_of(*arguments)
    if f is None:
        raise ValueError("an elementwise operation on constants alone is folded, not lowered")
    shapes = [a.shape for a in arguments if isinstance(a, View | np.ndarray)]
    shape = np.broadcast_shapes(*shapes) if shapes else ()
    inputs = []
    for a in arguments:
        if isinstance(a, np.ndarray) and a.ndim == 0:
            a = a[()]
        if isinstance(a, View | np.ndarray):
            view = as_view(f, a)
            if view.shape != tuple(shape) and view.lazy and view.size > 1:
                view = materialize(view)  # an expensive value repeated along a broadcast: computed once
            inputs.append(view.broadcast_to(shape))
        else:
            inputs.append(a)
    return View(Elementwise(f, fn, inputs, shape), shape)


def reduce(x: View, dims: tuple[int, ...], keepdim: bool, combine: Callable, identity) -> View:
    """``combine`` over the dimensions ``dims`` of ``x`` (sorted, non-negative), from ``identity``:
    a loop over the kept positions around one over the reduced ones."""
    f = x.f
    inner = _unflattened(x, dims)
    if inner is not None:  # a reduction over dimensions a reshape merged: over the original ones, no division
        kept_shape = tuple(x.shape[d] for d in range(x.ndim) if d not in dims)
        result = reduce(inner[0], inner[1], False, combine, identity).reshape(kept_shape)
        return result.reshape([1 if d in dims else s for d, s in enumerate(x.shape)]) if keepdim else result
    kept = [d for d in range(x.ndim) if d not in dims]
    moved = x.transpose([*kept, *dims])
    kept_shape = tuple(x.shape[d] for d in kept)
    reduced_shape = tuple(x.shape[d] for d in dims)
    mask = isinstance(identity, bool)
    out = Buffer(f, "T", f.reserve(max(1, math.prod(kept_shape))), math.prod(kept_shape), mask)
    if identity is True and isinstance(_probe(moved, Function(f.ctype)), Finite):
        _specialised(f, lambda: _all_finite(f, moved, kept_shape, reduced_shape, out))
    else:
        _reduce_loops(f, moved, kept_shape, reduced_shape, combine, identity, out)
    result = View(out, kept_shape)
    if keepdim:
        result = result.reshape([1 if d in dims else s for d, s in enumerate(x.shape)])
    return result


def _reduce_loops(f, moved: View, kept_shape, reduced_shape, combine, identity, out: Buffer) -> None:
    mask = isinstance(identity, bool)
    with _Loops(f, kept_shape) as outer:
        accumulator = f.emit_mask(f.mask_operand(identity)) if mask else f.emit(f.operand(identity))
        with _Loops(f, reduced_shape) as inner:
            value = combine(accumulator, moved.element([*outer, *inner]))
            f.statement(f"{accumulator.name} = {f.mask_operand(value) if mask else f.operand(_number(value))};")
        f.statement(f"T[{Index(out.first) + _flat(outer, kept_shape)}] = {accumulator.name};")


def _all_finite(f, moved: View, kept_shape, reduced_shape, out: Buffer) -> None:
    """``all`` of isfinite tests (:class:`~neurosmc.codegen.symbolic.Finite`): their residues
    or-ed into one accumulator, compared with 0 once after the loop (two statements an element
    fewer, and a chain of ors, one cycle each). An element that is some other truth value (a
    test and-ed with a constant, say) joins as the residue it stands for: +0 where true, NaN
    where false."""
    with _Loops(f, kept_shape) as outer:
        accumulator = f.emit(f.constant(0.0))
        with _Loops(f, reduced_shape) as inner:
            value = moved.element([*outer, *inner])
            if isinstance(value, Finite):
                residue = value.residue
            elif isinstance(value, Mask):
                residue = f.select(value, 0.0, math.nan)
            else:
                residue = 0.0 if value else math.nan
            if isinstance(residue, Var) or residue != 0.0:
                f.statement(f"{accumulator.name} = {accumulator.name} | {f.operand(residue)};")
        f.statement(f"T[{Index(out.first) + _flat(outer, kept_shape)}] = {Finite(f, accumulator).name};")


def _unflattened(x: View, dims: tuple[int, ...]) -> tuple[View, tuple[int, ...]] | None:
    """(``x`` before a reshape that merged its trailing dimensions, the dimensions to reduce there)
    when ``dims`` are exactly the merged ones (an elementwise operation of such reshapes counts);
    else None."""
    if dims != tuple(range(x.ndim - len(dims), x.ndim)):
        return None
    inner_shape = _reshaped_from(x)
    if inner_shape is None:
        return None
    kept = math.prod(x.shape[: x.ndim - len(dims)])
    for j in range(len(inner_shape)):
        if math.prod(inner_shape[:j]) == kept:
            inner = _unflatten(x, inner_shape)
            return None if inner is None else (inner, tuple(range(j, len(inner_shape))))
    return None


def _identity_view(x: View) -> bool:
    """Whether ``x`` is its source's elements in row-major order."""
    if x.shape != tuple(x.source.shape) and len(x.source.shape) != 1:
        return False
    if len(x.source.shape) == 1:
        return x.offset == (0,) and x.strides == tuple((math.prod(x.shape[j + 1:]),) for j in range(x.ndim)) \
            and x.size == x.source.shape[0]
    return x.offset == (0,) * x.ndim and x.strides == tuple(tuple(int(d == j) for d in range(x.ndim))
                                                             for j in range(x.ndim))


def _reshaped_from(x: View) -> tuple[int, ...] | None:
    """The shape a reshape inside ``x`` (itself, or an input of its elementwise operation) came from."""
    if not _identity_view(x):
        return None
    if isinstance(x.source, Reshaped):
        return x.source.view.shape
    if isinstance(x.source, Elementwise):
        for v in x.source.inputs:
            if isinstance(v, View):
                found = _reshaped_from(v)
                if found is not None:
                    return found
    return None


def _unflatten(x: View, shape: tuple[int, ...]) -> View | None:
    """``x`` (a row-major reshape of something of ``shape``) in ``shape``, without division: None
    where that is not a matter of strides."""
    if all(all(s == 0 for s in step) for step in x.strides):  # one element everywhere (a broadcast scalar)
        return View(x.source, shape, x.offset, [(0,) * len(x.offset)] * len(shape))
    if not _identity_view(x):
        return None
    if isinstance(x.source, Reshaped):
        return x.source.view if x.source.view.shape == tuple(shape) else None
    if isinstance(x.source, Buffer):
        return View(x.source, shape)
    if isinstance(x.source, Elementwise):
        inputs = []
        for v in x.source.inputs:
            inputs.append(_unflatten(v, shape) if isinstance(v, View) else v)
            if inputs[-1] is None:
                return None
        return View(Elementwise(x.f, x.source.fn, inputs, shape), shape)
    return None


def matmul(a, b, multiply: Callable, add: Callable) -> View:
    """torch.matmul's shapes (vectors, matrices, broadcast batches) as loops: every output a sum
    over k of ``multiply(a[.., i, k], b[.., k, j])``, blocks of :data:`BLOCK` outputs along the
    longer output dimension, each split into partial sums until the block has
    :data:`ACCUMULATORS` independent chains."""
    f = function_of(a, b)
    a, b = as_view(f, a), as_view(f, b)
    vector_a, vector_b = a.ndim == 1, b.ndim == 1
    a = a.expand_dims(0) if vector_a else a
    b = b.expand_dims(1) if vector_b else b
    if a.shape[-1] != b.shape[-2]:
        raise ValueError(f"matmul of shapes {a.shape} and {b.shape}")
    rows, inner, cols = a.shape[-2], a.shape[-1], b.shape[-1]
    batch = tuple(np.broadcast_shapes(a.shape[:-2], b.shape[:-2]))
    if inner == 1:  # an outer product: elementwise, left lazy for its consumer
        out = elementwise(multiply, a, b)
    else:
        a = materialize(a) if a.lazy else a  # read once per block of outputs: computed once
        b = materialize(b) if b.lazy else b
        a, b = a.broadcast_to(batch + (rows, inner)), b.broadcast_to(batch + (inner, cols))
        out = _product_loops(f, a, b, batch, rows, inner, cols, multiply, add)
    if vector_a:
        out = out.squeeze(-2)
    if vector_b:
        out = out.squeeze(-1)
    return out


def _product_loops(f: Function, a: View, b: View, batch, rows: int, inner: int, cols: int, multiply, add) -> View:
    out = Buffer(f, "T", f.reserve(max(1, math.prod(batch) * rows * cols)), math.prod(batch) * rows * cols)
    along_cols = cols >= rows  # the block runs along the longer output dimension
    length, other = (cols, rows) if along_cols else (rows, cols)
    with _Loops(f, (*batch, other)) as outer:
        batch_index, fixed = outer[:-1], outer[-1]
        whole = length - length % BLOCK if length >= BLOCK else 0
        if whole:
            name = f.loop_index()
            f.statement(f"for (int64_t {name} = 0; {name} < {whole}; {name} += {BLOCK}) {{")
            f.open_scope()
            _product_block(f, a, b, batch_index, fixed, Index.of(name), BLOCK, inner, along_cols, out,
                           (*batch, rows, cols), multiply, add)
            f.close_scope()
            f.statement("}")
        if length - whole:
            _product_block(f, a, b, batch_index, fixed, Index(whole), length - whole, inner, along_cols, out,
                           (*batch, rows, cols), multiply, add)
    return View(out, (*batch, rows, cols))


def _product_block(f, a, b, batch_index, fixed, start: Index, count: int, inner: int, along_cols: bool, out,
                   out_shape, multiply, add) -> None:
    """``count`` outputs from ``start`` along the block's dimension, ``parts`` partial sums each."""
    parts = max(1, min(inner, -(-ACCUMULATORS // count)))

    def term(u: int, k):
        i, j = (fixed, start + u) if along_cols else (start + u, fixed)
        return multiply(a.element([*batch_index, i, k]), b.element([*batch_index, k, j]))

    sums = [[f.emit(f.operand(_number(term(u, p)))) for p in range(parts)] for u in range(count)]
    steps = (inner - parts) // parts
    if steps:
        k = f.loop_index()
        f.statement(f"for (int64_t {k} = {parts}; {k} < {parts + steps * parts}; {k} += {parts}) {{")
        f.open_scope()
        for p in range(parts):
            for u in range(count):
                value = add(sums[u][p], term(u, Index.of(k) + p))
                f.statement(f"{sums[u][p].name} = {f.operand(_number(value))};")
        f.close_scope()
        f.statement("}")
    for kk in range(parts + steps * parts, inner):  # the k's left over, unrolled
        p = kk % parts
        for u in range(count):
            value = add(sums[u][p], term(u, kk))
            f.statement(f"{sums[u][p].name} = {f.operand(_number(value))};")
    for u in range(count):
        total = sums[u][0]
        for p in range(1, parts):
            total = add(total, sums[u][p])
        i, j = (fixed, start + u) if along_cols else (start + u, fixed)
        position = _flat([*batch_index, i, j], out_shape)
        f.statement(f"T[{Index(out.first) + position}] = {f.operand(_number(total))};")


# the NumPy functions a view answers itself (View.__array_function__)
NUMPY_FUNCTIONS = {
    np.transpose: lambda x, axes=None: x.transpose(axes) if axes is not None else x.transpose(),
    np.swapaxes: lambda x, a, b: x.swapaxes(a, b),
    np.expand_dims: lambda x, axis: x.expand_dims(axis),
    np.squeeze: lambda x, axis=None: x.squeeze(axis),
    np.broadcast_to: lambda x, shape, subok=False: x.broadcast_to(shape),
    np.take: lambda x, index, axis=None: x.take(index, axis) if axis is not None else np.take(to_objects(x), index),
    np.moveaxis: lambda x, source, destination: x.transpose(_moved_axes(x.ndim, source, destination)),
    np.flip: lambda x, axis=None: x.flip(axis),
    np.reshape: lambda x, shape, *args, **kwargs: x.reshape(shape),
    np.shape: lambda x: x.shape,
    np.ndim: lambda x: x.ndim,
}


def _moved_axes(ndim: int, source, destination) -> list[int]:
    source = [source] if isinstance(source, int) else list(source)
    destination = [destination] if isinstance(destination, int) else list(destination)
    source = [s % ndim for s in source]
    destination = [d % ndim for d in destination]
    order = [d for d in range(ndim) if d not in source]
    for dest, src in sorted(zip(destination, source, strict=True)):
        order.insert(dest, src)
    return order


def concatenate(f: Function, parts: Sequence, axis: int) -> View:
    """np.concatenate of views and object arrays: each part stored into its slice of one buffer."""
    views = [as_view(f, p) for p in parts]
    shape = list(views[0].shape)
    axis = axis % len(shape)
    shape[axis] = sum(v.shape[axis] for v in views)
    mask = _is_mask_valued(views[0])
    out = Buffer(f, "T", f.reserve(max(1, math.prod(shape))), math.prod(shape), mask)
    whole, start = View(out, shape), 0
    for v in views:
        key = [slice(None)] * len(shape)
        key[axis] = slice(start, start + v.shape[axis])
        part = whole[tuple(key)]
        with _Loops(f, v.shape) as index:
            value = v.element(index)
            operand = f.mask_operand(value) if mask else f.operand(_number(value))
            f.statement(f"T[{Index(out.first) + part._source_index(index)[0]}] = {operand};")
        start += v.shape[axis]
    return whole


NUMPY_FUNCTIONS[np.concatenate] = lambda arrays, axis=0, **kwargs: concatenate(function_of(*arrays), arrays, axis)
NUMPY_FUNCTIONS[np.stack] = lambda arrays, axis=0, **kwargs: concatenate(
    function_of(*arrays), [np.expand_dims(a, axis) if isinstance(a, View) else np.expand_dims(np.asarray(
        a, dtype=object), axis) for a in arrays], axis)


# --- stores of new state ---------------------------------------------------------------------------
