"""The array form's values: index expressions, sources (buffers, uniforms, compile-time
numbers, lazy elementwise values) and strided views of them; conversions to and from the
scalar form's object arrays. Nothing here emits a loop."""

from __future__ import annotations

import contextlib
import contextvars
import math
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from neurosmc.codegen.symbolic import Function, Mask, Var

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
        from neurosmc.codegen.arrays.loops import NUMPY_FUNCTIONS  # (the loops are built from views)

        handler = NUMPY_FUNCTIONS.get(func)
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
