"""The array form of the lowering: large tensors as strided views of per-seed arrays, their
operations as loops.

The scalar form (:mod:`neurosmc.codegen.lowering` on NumPy object arrays) writes one statement per
tensor element, which is right for the small tensors of a controller or the paper's network but
makes the generated code (and its build time) grow with a network's weights. Here a tensor above
:data:`UNROLL_LIMIT` elements is a :class:`View`: a shape whose element ``idx`` is
``source[offset + Σ_j idx_j · stride_j]`` of a source, which is

- a :class:`Buffer`, a C++ array of SIMD vectors ``V`` (one lane per seed of the group): the
  kernel's large state ``L``, its large per-seed data ``Q``, or the per-thread scratch ``T`` where
  the loops below write what they make;
- :class:`Elementwise`, an element operation of the lowering applied to other views, made lazily:
  nothing is emitted until a consumer asks for an element, so chains of elementwise operations
  become one loop body (and the gradient of a weight feeds its momentum update without being
  stored);
- :class:`Uniform` (one number) or :class:`Numbers` (compile-time numbers).

Views, transposes, broadcasts, slices and no-copy reshapes only change the strides. A reduction
or a matrix product is a loop nest (the product with several independent accumulators per
block, so that it runs at the multiply-add units' rate rather than their latency's); an element
operation is the SAME Python function the scalar form applies to each element (:func:`elementwise`),
here applied once to symbolic elements whose names are C++ index expressions, inside a loop.

Shapes are one seed's (the graph's); the seeds are the lanes of ``V``.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import re
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from neurosmc.codegen.symbolic import Finite, Function, Mask, Var

UNROLL_LIMIT = 64  # a tensor of more elements than this (a product of more multiply-adds) is lowered as loops

_limit: contextvars.ContextVar[int] = contextvars.ContextVar("unroll_limit", default=UNROLL_LIMIT)
ACCUMULATORS = 8  # independent multiply-add chains a product's block keeps (latency × units of a core)
BLOCK = 8  # outputs of a product computed together (each input element loaded once per block)


@contextlib.contextmanager
def unroll_limit(limit: int) -> Iterator[None]:
    """Inside the block, tensors of more than ``limit`` elements take the array form."""
    if limit < 0:
        raise ValueError(f"the unroll limit must be at least 0, got {limit}")
    token = _limit.set(int(limit))
    try:
        yield
    finally:
        _limit.reset(token)


def limit() -> int:
    """The unroll limit in effect (:data:`UNROLL_LIMIT` unless :func:`unroll_limit` set one)."""
    return _limit.get()


# --- index expressions ---------------------------------------------------------------------------


class Index:
    """An affine integer expression of loop indices: const + Σ coef · name."""

    __slots__ = ("const", "terms")

    def __init__(self, const: int = 0, terms: tuple[tuple[str, int], ...] = ()):
        self.const, self.terms = int(const), tuple((n, c) for n, c in terms if c != 0)

    @staticmethod
    def of(x) -> Index:
        if isinstance(x, Index):
            return x
        if isinstance(x, str):
            return Index(0, ((x, 1),))
        return Index(int(x))

    def __add__(self, other) -> Index:
        other = Index.of(other)
        terms = dict(self.terms)
        for name, coef in other.terms:
            terms[name] = terms.get(name, 0) + coef
        return Index(self.const + other.const, tuple(terms.items()))

    def scaled(self, k: int) -> Index:
        return Index(self.const * k, tuple((n, c * k) for n, c in self.terms))

    @property
    def is_constant(self) -> bool:
        return not self.terms

    def __eq__(self, other) -> bool:
        return isinstance(other, Index) and self.const == other.const and sorted(self.terms) == sorted(other.terms)

    __hash__ = None

    def __str__(self) -> str:
        parts = [(name if c == 1 else f"{c} * {name}") for name, c in self.terms]
        if self.const or not parts:
            parts.append(str(self.const))
        return " + ".join(parts)


# --- sources ---------------------------------------------------------------------------------------


class Buffer:
    """``size`` vectors of a C++ array ``name`` (``L``, ``Q``, ``T``) from element ``first``;
    ``mask``: its elements are per-seed truth values."""

    def __init__(self, f: Function, name: str, first: int, size: int, mask: bool = False):
        self.f, self.name, self.first, self.size, self.mask = f, name, first, size, mask
        self.shape = (size,)

    def element(self, index: Sequence[Index]) -> Var:
        position = Index(self.first) + index[0]
        return (Mask if self.mask else Var)(self.f, f"{self.name}[{position}]")

    def reads(self, index: Sequence[Index]) -> list[tuple[Buffer, Index]]:
        return [(self, Index(self.first) + index[0])]


class Uniform:
    """One number (or bool) at every position."""

    shape = ()

    def __init__(self, f: Function, value):
        self.f, self.value = f, value

    def element(self, index: Sequence[Index]):
        return self.value

    def reads(self, index):
        return []


class Numbers:
    """Compile-time numbers that differ (a constant mask or table): a static array of the kernel."""

    def __init__(self, f: Function, values: Sequence, boolean: bool):
        self.f, self.values, self.boolean = f, list(values), boolean
        self.shape = (len(self.values),)

    def element(self, index: Sequence[Index]):
        if index[0].is_constant:
            value = self.values[index[0].const]
            return bool(value) if self.boolean else value
        name = self.f.number_array(tuple(float(v) for v in self.values))
        value = self.f.broadcast(f"{name}[{index[0]}]")
        return value != 0.0 if self.boolean else value

    def reads(self, index):
        return []


class Elementwise:
    """``fn`` of the elements of ``inputs`` (views of ``shape`` itself, or scalars), evaluated when
    an element is asked for."""

    def __init__(self, f: Function, fn: Callable, inputs: Sequence, shape: tuple[int, ...]):
        self.f, self.fn, self.inputs, self.shape = f, fn, list(inputs), tuple(shape)

    def element(self, index: Sequence[Index]):
        key = (id(self), tuple(str(i) for i in index))
        made = self.f.memo.get(key)  # one evaluation per element per block, however often it is read
        if made is None:
            made = (self, self.fn(*(x.element(index) if isinstance(x, View) else x for x in self.inputs)))
            self.f.memo[key] = made
        return made[1]

    def reads(self, index):
        return [r for x in self.inputs if isinstance(x, View) for r in x.reads(index)]


class Reshaped:
    """``view``'s elements in row-major order, in another shape (the view's source shape is its
    shape; the element at a position is found by dividing the row-major position)."""

    def __init__(self, view: View):
        self.view, self.f, self.shape = view, view.f, (view.size,)

    def _inner(self, index: Sequence[Index]) -> list[Index]:
        position = index[0]
        out, step = [], 1
        for size in reversed(self.view.shape):
            if position.is_constant:
                out.append(Index((position.const // step) % size))
            elif size == 1:
                out.append(Index(0))
            else:
                divided = f"({position})" if step == 1 else f"(({position}) / {step})"
                # a term of its own, parenthesised: a coefficient multiplies all of it
                out.append(Index.of(f"({divided} % {size})") if step * size < self.view.size else Index.of(divided))
            step *= size
        return list(reversed(out))

    def element(self, index: Sequence[Index]):
        return self.view.element(self._inner(index))

    def reads(self, index: Sequence[Index]):
        return self.view.reads(self._inner(index))


# --- views -------------------------------------------------------------------------------------------


class View:
    """A tensor of ``shape`` whose element ``idx`` is ``source[offset + Σ_j idx_j · strides[j]]``
    (``offset`` and each ``strides[j]`` a tuple over the source's dimensions).

    It answers what the lowering's handlers ask of a NumPy array (``shape``, ``reshape``,
    ``transpose``, indexing, ``np.expand_dims``, ``np.broadcast_to``, ...), and converts to an
    object array of its elements where a handler needs one (:func:`to_objects`)."""

    __array_priority__ = 100

    def __init__(self, source, shape: Sequence[int], offset: Sequence[int] | None = None,
                 strides: Sequence[Sequence[int]] | None = None):
        self.source, self.shape = source, tuple(int(s) for s in shape)
        dims = len(source.shape)
        if strides is None:  # the source itself, row-major
            if math.prod(self.shape) != math.prod(source.shape):
                raise ValueError(f"a view of shape {self.shape} over a source of shape {source.shape}")
            if dims == 1:
                steps = [math.prod(self.shape[j + 1:]) for j in range(len(self.shape))]
                strides = [(s,) for s in steps]
            else:
                if self.shape != tuple(source.shape):
                    raise ValueError(f"a view of shape {self.shape} over a source of shape {source.shape}")
                strides = [tuple(int(d == j) for d in range(dims)) for j in range(len(self.shape))]
        self.offset = tuple(offset) if offset is not None else (0,) * dims
        self.strides = tuple(tuple(s) for s in strides)

    @property
    def f(self) -> Function:
        return self.source.f

    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    dtype = np.dtype(object)

    def _source_index(self, index: Sequence) -> list[Index]:
        index = [Index.of(i) for i in index]
        out = []
        for d, start in enumerate(self.offset):
            position = Index(start)
            for i, step in zip(index, self.strides, strict=True):
                if step[d]:
                    position = position + i.scaled(step[d])
            out.append(position)
        return out

    def element(self, index: Sequence):
        """The element at ``index`` (ints or :class:`Index` expressions of loop indices)."""
        return self.source.element(self._source_index(index))

    def reads(self, index: Sequence) -> list[tuple[Buffer, Index]]:
        """The buffers' positions this element reads (for the stores' ordering)."""
        return self.source.reads(self._source_index(index))

    @property
    def lazy(self) -> bool:
        """Whether its elements are computed when read (not stored anywhere)."""
        return isinstance(self.source, Elementwise | Reshaped)

    def _with(self, shape, offset, strides) -> View:
        return View(self.source, shape, offset, strides)

    # shape operations: strides only
    def transpose(self, *axes) -> View:
        axes = axes[0] if len(axes) == 1 and isinstance(axes[0], Sequence) else axes
        axes = [a % self.ndim for a in axes] if axes else list(reversed(range(self.ndim)))
        return self._with([self.shape[a] for a in axes], self.offset, [self.strides[a] for a in axes])

    @property
    def T(self) -> View:  # noqa: N802 - NumPy's name
        return self.transpose()

    def swapaxes(self, a: int, b: int) -> View:
        axes = list(range(self.ndim))
        axes[a % self.ndim], axes[b % self.ndim] = axes[b % self.ndim], axes[a % self.ndim]
        return self.transpose(axes)

    def expand_dims(self, axis: int) -> View:
        zero = (0,) * len(self.offset)
        shape, strides = list(self.shape), list(self.strides)
        shape.insert(axis, 1)
        strides.insert(axis, zero)
        return self._with(shape, self.offset, strides)

    def squeeze(self, axis=None) -> View:
        axes = range(self.ndim) if axis is None else [axis] if isinstance(axis, int) else axis
        axes = {a % self.ndim for a in axes if self.shape[a % self.ndim] == 1}
        keep = [d for d in range(self.ndim) if d not in axes]
        return self._with([self.shape[d] for d in keep], self.offset, [self.strides[d] for d in keep])

    def broadcast_to(self, shape: Sequence[int]) -> View:
        shape = tuple(shape)
        lead = len(shape) - self.ndim
        if lead < 0:
            raise ValueError(f"cannot broadcast {self.shape} to {shape}")
        zero = (0,) * len(self.offset)
        strides = [zero] * lead
        for d, size in enumerate(self.shape):
            if size == shape[lead + d]:
                strides.append(self.strides[d])
            elif size == 1:
                strides.append(zero)
            else:
                raise ValueError(f"cannot broadcast {self.shape} to {shape}")
        return self._with(shape, self.offset, strides)

    def flip(self, axes) -> View:
        axes = [axes] if isinstance(axes, int) else list(range(self.ndim)) if axes is None else axes
        offset, strides = list(self.offset), list(self.strides)
        for a in (a % self.ndim for a in axes):
            offset = [o + (self.shape[a] - 1) * s for o, s in zip(offset, strides[a], strict=True)]
            strides[a] = tuple(-s for s in strides[a])
        return self._with(self.shape, offset, strides)

    def __getitem__(self, key):
        key = key if isinstance(key, tuple) else (key,)
        if any(isinstance(k, np.ndarray | list) for k in key):  # an index array: element by element
            return to_objects(self)[key]
        if Ellipsis in key:
            at = key.index(Ellipsis)
            fill = self.ndim - sum(1 for k in key if k is not None and k is not Ellipsis)
            key = key[:at] + (slice(None),) * fill + key[at + 1:]
        key = key + (slice(None),) * (self.ndim - sum(1 for k in key if k is not None))
        shape, strides, offset = [], [], list(self.offset)
        zero = (0,) * len(self.offset)
        d = 0
        for k in key:
            if k is None:
                shape.append(1)
                strides.append(zero)
                continue
            size, step = self.shape[d], self.strides[d]
            if isinstance(k, slice):
                start, stop, by = k.indices(size)
                offset = [o + start * s for o, s in zip(offset, step, strict=True)]
                shape.append(len(range(start, stop, by)))
                strides.append(tuple(s * by for s in step))
            else:
                i = int(k) % size if -size <= int(k) < size else None
                if i is None:
                    raise IndexError(f"index {k} out of range for size {size}")
                offset = [o + i * s for o, s in zip(offset, step, strict=True)]
            d += 1
        if not shape:  # every dimension indexed: the element itself, as NumPy gives it
            return View(self.source, (), offset, ()).element(())
        return self._with(shape, offset, strides)

    def take(self, index, axis: int):
        if not isinstance(index, int | np.integer):
            return np.take(to_objects(self), index, axis=axis)
        key = [slice(None)] * self.ndim
        key[axis % self.ndim] = int(index)
        return self[tuple(key)]

    def reshape(self, *shape) -> View:
        shape = shape[0] if len(shape) == 1 and isinstance(shape[0], Sequence) else shape
        shape = _filled(shape, self.size)
        if shape == list(self.shape):
            return self
        strides = _reshaped_strides(self.shape, self.strides, shape, len(self.offset))
        if strides is not None:
            return self._with(shape, self.offset, strides)
        # not expressible as strides (a lazy value's or a broadcast's dimensions merged): each
        # element found by its row-major position (integer division by constants), nothing stored
        return View(Reshaped(self), shape)

    def tolist(self):
        return to_objects(self).tolist()

    def __iter__(self):
        for i in range(self.shape[0]):
            yield self[i]

    def __len__(self) -> int:
        return self.shape[0]

    def __array__(self, dtype=None, copy=None):
        return to_objects(self)

    def __array_function__(self, func, types, args, kwargs):
        handler = _NUMPY.get(func)
        if handler is not None:
            return handler(*args, **kwargs)
        return func(*_objects_in(args), **_objects_in(kwargs))  # anything else: element by element

    def __repr__(self) -> str:
        return f"View({type(self.source).__name__}, shape={self.shape})"


def _filled(shape, numel: int) -> list[int]:
    shape = [int(s) for s in shape]
    if -1 in shape:
        known = math.prod(s for s in shape if s != -1)
        shape[shape.index(-1)] = numel // known if known else 0
    return shape


def _reshaped_strides(old_shape, old_strides, new_shape, dims: int):
    """Strides of ``new_shape`` over the same elements in row-major order, or None where that
    needs a copy (NumPy's no-copy reshape, each stride a vector over the source's dimensions)."""
    zero = (0,) * dims
    old = [(s, st) for s, st in zip(old_shape, old_strides, strict=True) if s != 1]
    new_strides = [zero] * len(new_shape)
    oi = ni = 0
    while ni < len(new_shape) and oi < len(old):
        oj, nj = oi + 1, ni + 1
        np_, op = new_shape[ni], old[oi][0]
        while np_ != op:
            if np_ < op:
                if nj >= len(new_shape):
                    return None
                np_ *= new_shape[nj]
                nj += 1
            else:
                if oj >= len(old):
                    return None
                op *= old[oj][0]
                oj += 1
        for k in range(oi, oj - 1):  # the old dimensions merged must be contiguous in one another
            if old[k][1] != tuple(old[k + 1][0] * s for s in old[k + 1][1]):
                return None
        new_strides[nj - 1] = old[oj - 1][1]
        for k in range(nj - 1, ni, -1):
            new_strides[k - 1] = tuple(new_shape[k] * s for s in new_strides[k])
        ni, oi = nj, oj
    return new_strides


def _objects_in(value):
    if isinstance(value, View):
        return to_objects(value)
    if isinstance(value, list | tuple):
        return type(value)(_objects_in(v) for v in value)
    if isinstance(value, dict):
        return {k: _objects_in(v) for k, v in value.items()}
    return value


# --- conversions -------------------------------------------------------------------------------------


def function_of(*values) -> Function | None:
    """The generated function the values belong to (None when all are numbers)."""
    for value in values:
        if isinstance(value, View):
            return value.f
        if isinstance(value, Var):
            return value.function
        if isinstance(value, np.ndarray) and value.dtype == object:
            for x in value.reshape(-1):
                if isinstance(x, Var):
                    return x.function
        if isinstance(value, list | tuple):
            found = function_of(*value)
            if found is not None:
                return found
    return None


def as_view(f: Function, value) -> View:
    """An object array (or a scalar) as a view: constants as numbers, per-seed elements stored
    in scratch space (one statement each)."""
    if isinstance(value, View):
        return value
    array = np.asarray(value, dtype=object) if not isinstance(value, np.ndarray) else value
    flat = list(array.reshape(-1))
    if not any(isinstance(x, Var) for x in flat):
        if flat and all(type(x) is type(flat[0]) and repr(x) == repr(flat[0]) for x in flat):  # −0.0 is not 0.0
            return View(Uniform(f, flat[0]), array.shape, (), [()] * array.ndim)
        if not flat:
            return View(Uniform(f, 0.0), array.shape, (), [()] * array.ndim)
        boolean = all(isinstance(x, bool) for x in flat)
        return View(Numbers(f, [float(x) for x in flat], boolean), array.shape)
    mask = any(isinstance(x, Mask) for x in flat)
    buffer = Buffer(f, "T", f.reserve(len(flat)), len(flat), mask)
    for i, x in enumerate(flat):
        operand = f.mask_operand(x) if mask else f.operand(_number(x))
        f.statement(f"T[{buffer.first + i}] = {operand};")
    return View(buffer, array.shape)


def _number(x):
    return float(x) if isinstance(x, bool) else x


def to_objects(view: View) -> np.ndarray:
    """The view's elements as an object array (Vars naming buffer elements cost nothing; a lazy
    element emits its statements, once each)."""
    out = np.empty(view.shape, dtype=object)
    for index in np.ndindex(*view.shape):
        out[index] = view.element(index)
    return out


def is_contiguous_buffer(view: View) -> bool:
    """Whether the view is its buffer's elements in row-major order."""
    if not isinstance(view.source, Buffer):
        return False
    expected = 1
    for size, (step,) in zip(reversed(view.shape), reversed(view.strides), strict=True):
        if size != 1 and step != expected:
            return False
        expected *= size
    return view.size == view.source.size and view.offset == (0,) if view.size else True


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


_NUMPY = {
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


_NUMPY[np.concatenate] = lambda arrays, axis=0, **kwargs: concatenate(function_of(*arrays), arrays, axis)
_NUMPY[np.stack] = lambda arrays, axis=0, **kwargs: concatenate(
    function_of(*arrays), [np.expand_dims(a, axis) if isinstance(a, View) else np.expand_dims(np.asarray(
        a, dtype=object), axis) for a in arrays], axis)


# --- stores of new state ---------------------------------------------------------------------------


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
