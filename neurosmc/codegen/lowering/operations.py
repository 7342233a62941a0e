"""The lowering's operations table: each aten operation on the object arrays (or the array
form's views) of one seed's tensors, by its documentation group; the list the docs print is
generated from it. (Over 600 lines on purpose: each operation's lowering sits beside
the table entry that names it, which a split would pull apart.)"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import fx

from neurosmc.codegen import arrays as array_form
from neurosmc.codegen.arrays import View
from neurosmc.codegen.lowering.elements import (
    UNARY,
    UnsupportedOperation,
    _compare,
    _divide,
    _equal,
    _ieee,
    _logical,
    _maximum,
    _minimum,
    _not,
    _packet,
    _pow,
    _softplus,
    _softplus_backward,
    _symbolic,
    _truth,
    _value,
    _where,
)
from neurosmc.codegen.symbolic import Mask, Var, literal

# --- arrays ----------------------------------------------------------------------------------


def as_array(values) -> np.ndarray | View:
    """An object array of ``values`` (nested lists or an array), elements kept as they are; a
    view of the array form stays one."""
    if isinstance(values, View) or (isinstance(values, np.ndarray) and values.dtype == object):
        return values
    if isinstance(values, np.ndarray):
        return _objects(values.tolist(), values.shape)
    out = np.empty((), dtype=object)
    out[()] = values
    return out


def _objects(nested, shape) -> np.ndarray:
    out = np.empty(shape, dtype=object)
    if out.ndim == 0:
        out[()] = nested
        return out
    flat = out.reshape(-1)
    for i, x in enumerate(np.array(nested, dtype=object).reshape(-1)):
        flat[i] = x
    return out


def from_tensor(t: torch.Tensor) -> np.ndarray:
    """A tensor's values as an object array of Python numbers (bools for a bool tensor)."""
    t = t.detach().cpu()
    return _objects(t.tolist(), tuple(t.shape))


def is_constant(array) -> bool:
    if isinstance(array, View):
        return False
    if not isinstance(array, np.ndarray):
        return not isinstance(array, Var)
    return not any(isinstance(x, Var) for x in array.reshape(-1))


def _map(fn: Callable, *arrays) -> np.ndarray | View:
    """Elementwise ``fn`` with NumPy broadcasting; Python numbers broadcast as scalars. Above the
    unroll limit (or on a view) the same ``fn`` is one loop body of the array form."""
    if _array_form(*arrays):
        return array_form.elementwise(fn, *arrays)
    ufunc = np.frompyfunc(fn, len(arrays), 1)
    return as_array(np.asarray(ufunc(*arrays), dtype=object))


def _array_form(*values, size: int | None = None) -> bool:
    """Whether an operation on ``values`` takes the array form: one is a view, or the operation's
    size (by default its broadcast output's) passes the unroll limit and some value is per seed."""
    if any(isinstance(v, View) for v in values):
        return True
    if size is None:
        shapes = [v.shape for v in values if isinstance(v, np.ndarray)]
        size = math.prod(np.broadcast_shapes(*shapes)) if shapes else 1
    return size > array_form.limit() and array_form.function_of(*values) is not None


def _dims(dims, ndim: int) -> tuple[int, ...]:
    if dims is None or (isinstance(dims, Sequence) and len(dims) == 0):
        return tuple(range(ndim))
    if isinstance(dims, int):
        dims = [dims]
    return tuple(sorted(d % ndim if ndim else 0 for d in dims))


def _tree(items: list, combine: Callable):
    """items combined pairwise, a tree of depth log2(n): n − 1 operations as a sequential sum has,
    whose chains of dependent ones (what bounds a kernel's time) are log2(n) long, not n."""
    while len(items) > 1:
        items = [combine(items[i], items[i + 1]) if i + 1 < len(items) else items[i] for i in range(0, len(items), 2)]
    return items[0]


def _reduce(array: np.ndarray, dims, keepdim: bool, combine: Callable) -> np.ndarray:
    dims = _dims(dims, array.ndim)
    if array.ndim == 0:
        return array
    identity = getattr(combine, "identity", None)
    if identity is not None and _array_form(array, size=array.size):
        view = array_form.as_view(array_form.function_of(array), array)
        return array_form.reduce(view, dims, keepdim, combine, identity)
    if isinstance(array, View):  # a combination the loops do not know: element by element
        array = array_form.to_objects(array)
    moved = np.moveaxis(array, dims, range(array.ndim - len(dims), array.ndim))
    kept_shape = moved.shape[: array.ndim - len(dims)]
    flat = moved.reshape(*kept_shape, -1)
    out = np.empty(kept_shape, dtype=object)
    for index in np.ndindex(*kept_shape):
        out[index] = _tree(list(flat[index]), combine)
    if keepdim:
        out = out.reshape([1 if d in dims else s for d, s in enumerate(array.shape)])
    return as_array(out)


def _add(a, b):
    a, b = _value(a), _value(b)
    if _is_zero(a):
        return b
    return a + b


_add.identity = -0.0  # x + (−0) is x for every x, −0 included


def _is_zero(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and x == 0


def _multiply(x, y):
    return _value(x) * _value(y)


def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """torch.matmul's shapes (vectors, matrices, batches broadcast), each dot product a tree
    (loops in the array form, above the unroll limit of multiply-adds)."""
    work = a.size * (b.shape[-1] if b.ndim > 1 else 1)
    if _array_form(a, b, size=work):
        return array_form.matmul(a, b, _multiply, _add)
    a, b = _map(_value, a), _map(_value, b)
    vector_a, vector_b = a.ndim == 1, b.ndim == 1
    a = a[None, :] if vector_a else a
    b = b[:, None] if vector_b else b
    if a.shape[-1] != b.shape[-2]:
        raise ValueError(f"matmul of shapes {a.shape} and {b.shape}")
    products = _map(lambda x, y: x * y, a[..., :, :, None], b[..., None, :, :])  # (..., i, k, j)
    out = _reduce(products, -2, False, _add)
    if vector_a:
        out = out[..., 0, :]
    if vector_b:
        out = out[..., 0]
    return as_array(out)


def _norm(x: np.ndarray, order, dims, keepdim: bool) -> np.ndarray:
    if order == 2:
        squares = _map(lambda v: _value(v) * _value(v), x)
        return _map(UNARY["sqrt"], _reduce(squares, dims, keepdim, _add))
    if order == 1:
        return _reduce(_map(UNARY["abs"], x), dims, keepdim, _add)
    if order == math.inf:
        return _reduce(_map(UNARY["abs"], x), dims, keepdim, _maximum)
    raise UnsupportedOperation("aten.linalg_vector_norm", "", f"ord={order}: 1, 2 and inf are supported")


def _shape(shape: Sequence[int], numel: int) -> list[int]:
    shape = list(shape)
    if -1 in shape:
        known = math.prod(s for s in shape if s != -1)
        shape[shape.index(-1)] = numel // known if known else 0
    return shape


def _slice(x: np.ndarray, dim: int = 0, start=None, end=None, step: int = 1) -> np.ndarray:
    index = [slice(None)] * x.ndim
    size = x.shape[dim]
    start = 0 if start is None else start
    end = size if end is None else min(end, size)
    index[dim] = slice(start, end, step)
    return x[tuple(index)]


def _expand(x: np.ndarray, shape: Sequence[int]) -> np.ndarray:
    lead = len(shape) - x.ndim
    target = [s if s != -1 else x.shape[i - lead] for i, s in enumerate(shape)]
    return np.broadcast_to(x, target)


def _squeeze(x: np.ndarray, dims=None) -> np.ndarray:
    if dims is None:
        return x.squeeze()
    dims = [dims] if isinstance(dims, int) else dims
    dims = tuple(d % x.ndim for d in dims if x.shape[d % x.ndim] == 1) if x.ndim else ()
    return x.squeeze(axis=dims) if dims else x


def _squeeze_in_place(node, x, dims=None):
    """``x.squeeze_(dims)`` where nothing else reads x (the pattern torch's matmul of a vector and a
    matrix decomposes into: ``u.unsqueeze(0).mm(W).squeeze_(0)``): the squeezed value; refused where
    another operation reads x after it changed."""
    source = node.args[0]
    if isinstance(source, fx.Node) and len(source.users) > 1:
        raise UnsupportedOperation("aten.squeeze_", "", "an in-place squeeze of a tensor other operations read")
    return _squeeze(x, dims)


def _clamp(x, low=None, high=None):
    if low is not None:
        x = _map(_maximum, x, low)
    if high is not None:
        x = _map(_minimum, x, high)
    return x


def _elementwise(fn: Callable) -> Callable:
    return lambda node, *args, **kwargs: _map(fn, *args)


def _div(a, b):
    a, b = _value(a), _value(b)
    return a / b if _symbolic(a) or _symbolic(b) else _divide(a, b)


def _binary_arith(op: str) -> Callable:
    def apply(node, a, b, alpha=1, rounding_mode=None):
        if rounding_mode is not None:
            raise UnsupportedOperation("aten.div", "", f"rounding_mode={rounding_mode!r}")
        boolean = _dtype(node) == torch.bool
        if op == "mul":
            return _map(_logical("and") if boolean else (lambda x, y: _value(x) * _value(y)), a, b)
        if op == "add":
            if boolean:
                return _map(_logical("or"), a, b)
            return _map(lambda x, y: _add(x, _value(y) * alpha if alpha != 1 else y), a, b)
        if op == "sub":
            return _map(lambda x, y: _value(x) - (_value(y) * alpha if alpha != 1 else _value(y)), a, b)
        if op == "rsub":
            return _map(lambda x, y: _value(y) - (_value(x) * alpha if alpha != 1 else _value(x)), a, b)
        if op == "div":
            return _map(_div, a, b)
        raise AssertionError(op)
    return apply


def _dtype(node: fx.Node):
    value = node.meta.get("val")
    return getattr(value, "dtype", None)


def _to_copy(node, x, dtype=None, **_):
    if dtype == torch.bool:
        return _map(_truth, x)
    if dtype is not None and not dtype.is_floating_point:  # to an integer type
        if all(isinstance(v, bool | Mask) or not _symbolic(v) for v in x.reshape(-1)):
            return _map(lambda v: _value(v) if _symbolic(v) else int(v), x)  # masks: 0 or 1, exact; numbers truncate
        raise UnsupportedOperation("aten._to_copy", "", f"a per-seed value converted to {dtype} (truncation)")
    return _map(_value, x) if (dtype is not None and dtype.is_floating_point) else x


def _index(node, x, indices):
    if not all(i is None or is_constant(i) for i in indices):
        raise UnsupportedOperation("aten.index", "", "indices that depend on the seed")
    if any(i is not None and any(isinstance(v, bool) for v in i.reshape(-1)) for i in indices):
        raise UnsupportedOperation("aten.index", "", "a boolean mask as index")
    key = tuple(slice(None) if i is None else np.asarray(i.tolist(), dtype=np.int64) for i in indices)
    return as_array(x[key])


def _identity(node, x, *args, **kwargs):
    return x


def _shape_only(node, *args, **kwargs):
    """An operation whose result depends on its input's shape and type only (``zeros_like``):
    torch evaluates it on a stand-in of that shape."""
    def stand_in(spec, value):
        if isinstance(spec, fx.Node) and isinstance(value, np.ndarray | View):
            meta = spec.meta["val"]
            return torch.zeros(meta.shape, dtype=meta.dtype)
        return value

    if any(isinstance(value, Var) for value in [*args[1:], *kwargs.values()]):
        raise UnsupportedOperation(_packet(node.target).replace("::", "."), "", "a fill value that depends on the seed")
    call_args = [stand_in(spec, value) for spec, value in zip(node.args, args, strict=True)]
    return from_tensor(node.target(*call_args, **kwargs))


def _atan2(a, b):
    a, b = _value(a), _value(b)
    if _symbolic(a):
        return a.atan2(b)
    if _symbolic(b):
        return b.function.broadcast(literal(float(a))).atan2(b)
    return _ieee(np.arctan2)(a, b)


def _variance(node, x, dims=None, correction=None, keepdim=False, unbiased=None, mean=False):
    """torch.var (and var_mean): the mean of the squared deviations from the mean, divided by
    N − correction (1 by default)."""
    if correction is None:
        correction = 1 if unbiased is None or unbiased else 0
    x = _map(_value, x)
    count = float(math.prod(x.shape[d] for d in _dims(dims, x.ndim)) or 1)
    average = _map(lambda v: v / count, _reduce(x, dims, True, _add))
    squares = _map(lambda v, m: (_value(v) - m) * (_value(v) - m), x, average)
    variance = _map(lambda v: v / max(count - correction, 0.0) if count - correction > 0 else _div(v, 0.0),
                    _reduce(squares, dims, keepdim, _add))
    if not mean:
        return variance
    return [variance, average if keepdim else as_array(average.reshape(variance.shape))]


def _extreme_with_index(x: np.ndarray, dim, keepdim: bool, larger: bool) -> list[np.ndarray]:
    """(values, indices) of torch.max / torch.min over ``dim``: the first extreme, NaN taken over
    any number (as torch does)."""
    if dim is None:
        x, dim = as_array(x.reshape(-1)), 0
    dim = dim % x.ndim if x.ndim else 0
    moved = np.moveaxis(x, dim, -1)
    values = np.empty(moved.shape[:-1], dtype=object)
    indices = np.empty(moved.shape[:-1], dtype=object)
    for index in np.ndindex(*moved.shape[:-1]):
        best, at = _value(moved[index + (0,)]), 0
        for i in range(1, moved.shape[-1]):
            candidate = _value(moved[index + (i,)])
            better = _compare(operator.gt if larger else operator.lt)(candidate, best)
            nan = _logical("and")(_compare(operator.ne)(candidate, candidate), _compare(operator.eq)(best, best))
            take = _logical("or")(better, nan)
            best, at = _where(take, candidate, best), _where(take, float(i), at)
        values[index], indices[index] = best, at
    if keepdim:
        values, indices = np.expand_dims(values, dim), np.expand_dims(indices, dim)
    return [as_array(values), as_array(indices)]


def _max_or_min(larger: bool) -> Callable:
    """torch.max / torch.min: over everything (a value), or over ``dim`` (values and indices)."""
    def apply(node, x, dim=None, keepdim=False):
        if dim is None:
            return _reduce(x, None, False, _maximum if larger else _minimum)
        return _extreme_with_index(x, dim, keepdim, larger)
    return apply


def _gather(node, x, dim, index, sparse_grad=False):
    """out[..., i, ...] = x[..., index[..., i, ...], ...] along ``dim``; a per-seed index picks by
    comparison with every position (one select each)."""
    dim = dim % x.ndim
    out = np.empty(index.shape, dtype=object)
    for position in np.ndindex(*index.shape):
        chosen = index[position]
        column = [x[position[:dim] + (j,) + position[dim + 1:]] for j in range(x.shape[dim])]
        if not _symbolic(_value(chosen)):
            out[position] = column[int(chosen)]
            continue
        value = column[0]
        for j in range(1, len(column)):
            value = _where(_compare(operator.eq)(chosen, float(j)), column[j], value)
        out[position] = value
    return as_array(out)


def _scatter(node, x, dim, index, src=None, value=None, reduce=None):
    """A copy of x with x[..., index[..., i, ...], ...] = src[..., i, ...] along ``dim`` (the last
    write wins, as torch's does for repeated indices on the CPU); ``reduce="add"`` adds."""
    if reduce not in (None, "add", "sum"):
        raise UnsupportedOperation("aten.scatter", "", f"reduce={reduce!r}")
    dim = dim % x.ndim
    out = np.array(x, dtype=object, copy=True)
    source = np.broadcast_to(src, index.shape) if src is not None else np.full(index.shape, value, dtype=object)
    for position in np.ndindex(*index.shape):
        chosen, new = index[position], source[position]
        for j in range(x.shape[dim]):
            target = position[:dim] + (j,) + position[dim + 1:]
            update = _add(out[target], new) if reduce is not None else new
            if not _symbolic(_value(chosen)):
                if int(chosen) == j:
                    out[target] = update
                continue
            out[target] = _where(_compare(operator.eq)(chosen, float(j)), update, out[target])
    return as_array(out)


def _slice_key(ndim: int, dim: int, start, end, step, size: int) -> tuple:
    key = [slice(None)] * ndim
    key[dim] = slice(0 if start is None else start, size if end is None else min(end, size), step)
    return tuple(key)


def _slice_scatter(node, x, src, dim=0, start=None, end=None, step=1):
    out = np.array(x, dtype=object, copy=True)
    out[_slice_key(x.ndim, dim % x.ndim, start, end, step, x.shape[dim])] = src
    return as_array(out)


def _select_scatter(node, x, src, dim, index):
    out = np.array(x, dtype=object, copy=True)
    key = [slice(None)] * x.ndim
    key[dim % x.ndim] = index
    out[tuple(key)] = src
    return as_array(out)


def _index_put(node, x, indices, values, accumulate=False):
    if not all(i is None or is_constant(i) for i in indices):
        raise UnsupportedOperation("aten.index_put", "", "indices that depend on the seed")
    key = tuple(slice(None) if i is None else np.asarray(i.tolist()) for i in indices)
    out = np.array(x, dtype=object, copy=True)
    if accumulate:
        selected = out[key]
        out[key] = _map(_add, selected, np.broadcast_to(values, selected.shape))
    else:
        out[key] = values
    return as_array(out)


def _storage(node: fx.Node, x: np.ndarray) -> np.ndarray:
    """x's elements in the order of its memory (as_strided indexes that), for a contiguous x."""
    meta = node.args[0].meta.get("val")
    if meta is not None and not meta.is_contiguous():
        raise UnsupportedOperation("aten.as_strided", "", "a view of a tensor that is not contiguous")
    return x.reshape(-1)


def _strided_positions(size, stride, offset) -> np.ndarray:
    positions = np.full(tuple(size), int(offset or 0), dtype=np.int64)
    for d, (n, step) in enumerate(zip(size, stride, strict=True)):
        shape = [1] * len(size)
        shape[d] = n
        positions = positions + (np.arange(n) * step).reshape(shape)
    return positions


def _as_strided(node, x, size, stride, storage_offset=None):
    return as_array(_storage(node, x)[_strided_positions(size, stride, storage_offset)])


def _as_strided_scatter(node, x, src, size, stride, storage_offset=None):
    flat = np.array(_storage(node, x), dtype=object, copy=True)
    flat[_strided_positions(size, stride, storage_offset).reshape(-1)] = np.asarray(src, dtype=object).reshape(-1)
    return as_array(flat.reshape(x.shape))


def _copy(node, x, src, non_blocking=False):
    """copy(x, src): src's values in x's shape (and x's type)."""
    out = as_array(np.broadcast_to(src, x.shape))
    return _map(_truth, out) if _dtype(node) == torch.bool else _map(_value, out)


def _cumulative(node, x, dim, dtype=None):
    dim = dim % x.ndim
    out = np.array(_map(_value, x), dtype=object, copy=True)
    moved = np.moveaxis(out, dim, -1)
    for i in range(1, moved.shape[-1]):
        moved[..., i] = _map(_add, moved[..., i - 1], moved[..., i])
    return as_array(out)


def _trilinear(node, i1, i2, i3, expand1, expand2, expand3, sumdim, unroll_dim=1):
    """aten._trilinear (nn.Bilinear): the three inputs, each unsqueezed at its expand dims,
    multiplied, summed over ``sumdim``."""
    def unsqueezed(x, dims):
        for d in sorted(dims):
            x = np.expand_dims(x, d)
        return x

    product = _map(lambda a, b, c: _value(a) * _value(b) * _value(c), unsqueezed(i1, expand1),
                   unsqueezed(i2, expand2), unsqueezed(i3, expand3))
    return _reduce(product, list(sumdim), False, _add) if len(sumdim) else product


def _rrelu_eval(node, x, noise, lower=1.0 / 8.0, upper=1.0 / 3.0, training=False, generator=None):
    """RReLU outside training: a leaky ReLU of slope (lower + upper) / 2 (the noise untouched)."""
    if training:
        raise UnsupportedOperation("aten.rrelu_with_noise", "", "training mode draws random slopes")
    slope = (lower + upper) / 2.0
    return [_map(lambda v: _where(_compare(operator.ge)(v, 0.0), v, _value(v) * slope), x), noise]


_ONE_SIXTH_FLOAT = float(np.float32(1.0) / np.float32(6.0))  # what torch's hardsigmoid_backward scales by


def _hardsigmoid_backward(node, grad, x):
    """hardsigmoid's derivative as torch's CPU kernel computes it: grad/6 (its 1/6 a float32
    constant in every dtype) on (−3, 3), else 0."""
    inside = lambda v: _logical("and")(_compare(operator.gt)(v, -3.0), _compare(operator.lt)(v, 3.0))  # noqa: E731
    return _map(lambda g, v: _where(inside(v), _value(g) * _ONE_SIXTH_FLOAT, 0.0), grad, x)


def _shrink_backward(node, grad, x, lambd):
    """hardshrink's and softshrink's derivative: 0 inside [−λ, λ], the gradient outside."""
    return _map(lambda g, v: _where(_logical("and")(_compare(operator.ge)(v, -lambd), _compare(operator.le)(v, lambd)),
                                    0.0, g), grad, x)


# The operations, each under the documentation group the docs list it in (supported_markdown): the
# aten name (no overload) -> its lowering, called as fn(node, *args, **kwargs) on object arrays or views.
OPERATIONS: dict[str, dict[str, Callable]] = {
    'arithmetic': {
        'add': _binary_arith("add"),
        'sub': _binary_arith("sub"),
        'rsub': _binary_arith("rsub"),
        'mul': _binary_arith("mul"),
        'div': _binary_arith("div"),
        'neg': _elementwise(UNARY['neg']),
        'pow': lambda node, x, exponent: _map(_pow, x, exponent),
        'square': lambda node, x: _map(lambda v: _pow(v, 2), x),
        'reciprocal': _elementwise(UNARY['reciprocal']),
    },
    'functions': {
        'exp': _elementwise(UNARY['exp']),
        'expm1': _elementwise(UNARY['expm1']),
        'exp2': _elementwise(UNARY['exp2']),
        'log': _elementwise(UNARY['log']),
        'log1p': _elementwise(UNARY['log1p']),
        'log2': _elementwise(UNARY['log2']),
        'log10': _elementwise(UNARY['log10']),
        'tanh': _elementwise(UNARY['tanh']),
        'sigmoid': _elementwise(UNARY['sigmoid']),
        'relu': _elementwise(UNARY['relu']),
        'softplus': lambda node, x, beta=1, threshold=20: _map(lambda v: _softplus(v, beta, threshold), x),
        'sin': _elementwise(UNARY['sin']),
        'cos': _elementwise(UNARY['cos']),
        'tan': _elementwise(UNARY['tan']),
        'asin': _elementwise(UNARY['asin']),
        'acos': _elementwise(UNARY['acos']),
        'atan': _elementwise(UNARY['atan']),
        'atan2': _elementwise(_atan2),
        'sinh': _elementwise(UNARY['sinh']),
        'cosh': _elementwise(UNARY['cosh']),
        'asinh': _elementwise(UNARY['asinh']),
        'acosh': _elementwise(UNARY['acosh']),
        'atanh': _elementwise(UNARY['atanh']),
        'erf': _elementwise(UNARY['erf']),
        'erfc': _elementwise(UNARY['erfc']),
        'sqrt': _elementwise(UNARY['sqrt']),
        'rsqrt': _elementwise(UNARY['rsqrt']),
        'abs': _elementwise(UNARY['abs']),
        'sign': _elementwise(UNARY['sign']),
        'sgn': _elementwise(UNARY['sgn']),
        'floor': _elementwise(UNARY['floor']),
        'ceil': _elementwise(UNARY['ceil']),
        'trunc': _elementwise(UNARY['trunc']),
        'round': _elementwise(UNARY['round']),
        'frac': _elementwise(UNARY['frac']),
        'rrelu_with_noise_functional': _rrelu_eval,
    },
    'limits and choices': {
        'clamp': lambda node, x, min=None, max=None: _clamp(x, min, max),
        'clamp_min': lambda node, x, min: _clamp(x, min, None),
        'clamp_max': lambda node, x, max: _clamp(x, None, max),
        'maximum': _elementwise(_maximum),
        'minimum': _elementwise(_minimum),
        'where': lambda node, c, a, b: _map(_where, c, a, b),
        'masked_fill': lambda node, x, mask, value: _map(_where, mask, value, x),
    },
    'comparisons and logic': {
        'eq': _elementwise(_equal),
        'ne': _elementwise(_compare(operator.ne)),
        'lt': _elementwise(_compare(operator.lt)),
        'le': _elementwise(_compare(operator.le)),
        'gt': _elementwise(_compare(operator.gt)),
        'ge': _elementwise(_compare(operator.ge)),
        'logical_and': _elementwise(_logical("and")),
        'logical_or': _elementwise(_logical("or")),
        'logical_xor': _elementwise(_logical("xor")),
        'logical_not': _elementwise(_not),
        'bitwise_and': _elementwise(_logical("and")),
        'bitwise_or': _elementwise(_logical("or")),
        'bitwise_xor': _elementwise(_logical("xor")),
        'bitwise_not': _elementwise(_not),
        'isfinite': _elementwise(lambda x: x.is_finite() if _symbolic(_value(x)) else math.isfinite(_value(x))),
    },
    'reductions over non-seed dimensions': {
        'sum': lambda node, x, dims=None, keepdim=False, dtype=None: _reduce(_map(_value, x), dims, keepdim, _add),
        'mean': lambda node, x, dims=None, keepdim=False, dtype=None: _map(
                lambda v: v / float(math.prod(x.shape[d] for d in _dims(dims, x.ndim)) or 1),
                _reduce(_map(_value, x), dims, keepdim, _add)),
        'var': _variance,
        'var_mean': lambda node, *args, **kwargs: _variance(node, *args, **kwargs, mean=True),
        'std': lambda node, *args, **kwargs: _map(UNARY["sqrt"], _variance(node, *args, **kwargs)),
        'amax': lambda node, x, dims=(), keepdim=False: _reduce(x, dims, keepdim, _maximum),
        'amin': lambda node, x, dims=(), keepdim=False: _reduce(x, dims, keepdim, _minimum),
        'max': _max_or_min(True),
        'min': _max_or_min(False),
        'argmax': lambda node, x, dim=None, keepdim=False: _extreme_with_index(x, dim, keepdim, True)[1],
        'argmin': lambda node, x, dim=None, keepdim=False: _extreme_with_index(x, dim, keepdim, False)[1],
        'all': lambda node, x, dims=None, keepdim=False: _reduce(_map(_truth, x), dims, keepdim,
                                                                           _logical("and")),
        'any': lambda node, x, dims=None, keepdim=False: _reduce(_map(_truth, x), dims, keepdim,
                                                                           _logical("or")),
        'cumsum': _cumulative,
        'linalg_vector_norm': lambda node, x, ord=2, dim=None, keepdim=False, dtype=None: _norm(x, ord, dim,
                                                                                                         keepdim),
    },
    'products': {
        'mm': lambda node, a, b: _matmul(a, b),
        'bmm': lambda node, a, b: _matmul(a, b),
        'mv': lambda node, a, b: _matmul(a, b),
        'dot': lambda node, a, b: _matmul(a, b),
        'matmul': lambda node, a, b: _matmul(a, b),
        'addmm': lambda node, c, a, b, beta=1, alpha=1: _map(
                lambda x, y: _add(_value(x) * beta if beta != 1 else x, _value(y) * alpha if alpha != 1 else y),
                c, _matmul(a, b)),
        'baddbmm': lambda node, c, a, b, beta=1, alpha=1: _map(
                lambda x, y: _add(_value(x) * beta if beta != 1 else x, _value(y) * alpha if alpha != 1 else y),
                c, _matmul(a, b)),
        '_trilinear': _trilinear,
    },
    'shapes and views': {
        'view': lambda node, x, shape: x.reshape(_shape(shape, x.size)),
        '_unsafe_view': lambda node, x, shape: x.reshape(_shape(shape, x.size)),
        'reshape': lambda node, x, shape: x.reshape(_shape(shape, x.size)),
        'permute': lambda node, x, dims: np.transpose(x, dims),
        'transpose': lambda node, x, a, b: np.swapaxes(x, a, b),
        't': lambda node, x: x.T,
        'unsqueeze': lambda node, x, dim: np.expand_dims(x, dim % (x.ndim + 1)),
        'squeeze': lambda node, x, dims=None: _squeeze(x, dims),
        'squeeze_': _squeeze_in_place,
        'expand': lambda node, x, shape, implicit=False: _expand(x, shape),
        'slice': lambda node, x, dim=0, start=None, end=None, step=1: _slice(x, dim, start, end, step),
        'select': lambda node, x, dim, index: np.take(x, index, axis=dim),
        'narrow': lambda node, x, dim, start, length: _slice(x, dim, start, start + length),
        'index_select': lambda node, x, dim, index: np.take(x, np.asarray(index.tolist(), dtype=np.int64),
                                                                      axis=dim),
        'index': _index,
        'gather': _gather,
        'as_strided': _as_strided,
        'cat': lambda node, tensors, dim=0: as_array(np.concatenate([t for t in tensors if t.size or t.ndim > 1],
                                                                              axis=dim)),
        'stack': lambda node, tensors, dim=0: as_array(np.stack(tensors, axis=dim)),
        'split': lambda node, x, size, dim=0: [_slice(x, dim, i, i + size) for i in range(0, x.shape[dim], size)],
        'split_with_sizes': lambda node, x, sizes, dim=0: [
                _slice(x, dim, start, start + size) for start, size in zip(np.cumsum([0, *sizes[:-1]]).tolist(), sizes,
                                                                           strict=True)],
        'unbind': lambda node, x, dim=0: [np.take(x, i, axis=dim) for i in range(x.shape[dim])],
        'flip': lambda node, x, dims: np.flip(x, dims),
        'clone': _identity,
        'alias': _identity,
        'detach': _identity,
        'lift_fresh_copy': _identity,
        'contiguous': _identity,
        '_to_copy': _to_copy,
        'to': _to_copy,
    },
    'writes into part of a tensor (in-place code, as torch functionalises it)': {
        'copy': _copy,
        'slice_scatter': _slice_scatter,
        'select_scatter': _select_scatter,
        'index_put': _index_put,
        'scatter': _scatter,
        'scatter_add': lambda node, x, dim, index, src:
            _scatter(node, x, dim, index, src, reduce="add"),
        'as_strided_scatter': _as_strided_scatter,
    },
    'derivatives autograd writes as operations of their own': {
        'tanh_backward': _elementwise(lambda g, y: _value(g) * (1.0 - _value(y) * _value(y))),
        'sigmoid_backward': _elementwise(lambda g, y: _value(g) * (1.0 - _value(y)) * _value(y)),
        'threshold_backward': lambda node, g, x, threshold: _map(
                lambda gv, xv: _where(_compare(operator.le)(xv, threshold), 0.0, gv), g, x),
        'softplus_backward': lambda node, g, x, beta, threshold: _map(
                lambda gv, xv: _softplus_backward(gv, xv, beta, threshold), g, x),
        'hardsigmoid_backward': _hardsigmoid_backward,
        'hardshrink_backward': _shrink_backward,
        'softshrink_backward': _shrink_backward,
    },
    'values that depend on a shape only': {
        'zeros_like': _shape_only,
        'ones_like': _shape_only,
        'full_like': _shape_only,
        'new_zeros': _shape_only,
        'new_ones': _shape_only,
        'new_full': _shape_only,
    },
}
TABLE: dict[str, Callable] = {f"aten::{name}": fn for group in OPERATIONS.values() for name, fn in group.items()}

# tensors filled with a number: the argument holding it
_FILLS = {"aten::scalar_tensor": 0, "aten::full": 1}

# tensors made without values (torch.empty and its kin): the lowering gives them zeros
_UNINITIALISED = frozenset(f"aten::{name}" for name in ("empty", "empty_like", "new_empty", "new_empty_strided",
                                                         "empty_strided", "empty_permuted"))

SUPPORTED = tuple(sorted(name.removeprefix("aten::") for name in TABLE))

def supported_markdown() -> str:
    """The docs' list of supported operations: every entry of :data:`OPERATIONS`, by its group."""
    return "\n".join(f"- {title}: " + ", ".join(f"`{name}`" for name in group) for title, group in OPERATIONS.items())
