"""Lower an aten graph (captured from ordinary torch code) onto symbolic per-seed scalars.

A graph captured for ONE seed (:mod:`neurosmc.codegen.capture`) is interpreted node by node on
NumPy object arrays of the same shapes as torch's tensors, whose elements are Python numbers
(constants) or :class:`~neurosmc.codegen.symbolic.Var` values (one per seed: a SIMD lane each).
NumPy's broadcasting, ``matmul``, reshapes, transposes and reductions work on object arrays as they
do on numbers, so shapes follow torch's exactly and each element operation records one statement.
A node whose inputs are all constants is evaluated by torch itself (constant folding with torch's
own semantics). Tensor constants of a floating type held by the traced code (a controller's gains,
say) are handed to a ``constant`` callback, which may turn them into run-time data so that a new
value does not mean a new kernel; Python numbers in the graph are compiled in.

:data:`SUPPORTED` lists the aten operations; anything else raises :class:`UnsupportedOperation`
naming the operation and the component, which the fast path turns into a fallback.

Element kinds: a floating or integer tensor holds numbers and Vars, a bool tensor holds Python
bools and :class:`~neurosmc.codegen.symbolic.Mask` values. The generated code computes in one
floating type (the run's), so conversions between floating types are the identity there and
integers are held exactly as floating values (below 2^53 in float64, 2^24 in float32).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import fx

from neurosmc.codegen import arrays as array_form
from neurosmc.codegen.arrays import View
from neurosmc.codegen.symbolic import Mask, Var, literal


class UnsupportedOperation(Exception):
    """An operation of a captured graph that the lowering does not know (or cannot lower here)."""

    def __init__(self, operation: str, component: str, detail: str = ""):
        self.operation, self.component, self.detail = operation, component, detail
        which = "which the fused kernel does not support" if "," not in operation else (
            "which the fused kernel does not support (any of them)")
        super().__init__(f"{component} uses {operation}, {which}" + (f" ({detail})" if detail else ""))


# --- element-level operations: numbers (folded by Python) or symbolic values -------------------


def as_number(x):
    """A bool or mask as the number 1/0; numbers and Vars unchanged."""
    if isinstance(x, bool):
        return float(x)
    if isinstance(x, Mask):
        return x.value()
    return x


_value = as_number


def _truth(x):
    """A number or Var as a truth value (x ≠ 0); bools and masks unchanged."""
    if isinstance(x, bool | Mask):
        return x
    if isinstance(x, int | float):
        return x != 0
    return x != 0.0


def _symbolic(x) -> bool:
    return isinstance(x, Var)


def _unary(number: Callable, symbolic: Callable) -> Callable:
    def apply(x):
        x = _value(x)
        return symbolic(x) if _symbolic(x) else number(x)
    return apply


def _sign(x):
    return x.sign() if _symbolic(x) else float((x > 0) - (x < 0)) if x == x else 0.0


def _extreme(method: str, keeps: Callable) -> Callable:
    """torch.maximum or torch.minimum on elements: NaN propagates."""
    def apply(a, b):
        a, b = _value(a), _value(b)
        if _symbolic(a):
            return getattr(a, method)(b)
        if _symbolic(b):
            return getattr(b, method)(a)
        return a if (a != a or keeps(a, b)) else b
    return apply


_maximum = _extreme("maximum", operator.ge)
_minimum = _extreme("minimum", operator.le)
_maximum.identity, _minimum.identity = -math.inf, math.inf


def _where(condition, a, b):
    condition = _truth(condition)
    if isinstance(condition, bool):
        return a if condition else b
    if isinstance(a, bool | Mask) and isinstance(b, bool | Mask):
        return condition.function.select(condition, a, b)
    return condition.function.select(condition, _value(a), _value(b))


def _compare(op: Callable):
    def apply(a, b):
        a, b = _value(a), _value(b)
        if _symbolic(a) or _symbolic(b):
            if not _symbolic(a):  # a number on the left: swap the comparison
                flipped = {operator.lt: operator.gt, operator.le: operator.ge, operator.gt: operator.lt,
                           operator.ge: operator.le}.get(op, op)
                return flipped(b, a)
            return op(a, b)
        return bool(op(a, b))
    return apply


def _logical(op: str):
    def apply(a, b):
        a, b = _truth(a), _truth(b)
        if isinstance(a, bool) and isinstance(b, bool):
            return {"and": a and b, "or": a or b, "xor": a != b}[op]
        if isinstance(a, bool):
            a, b = b, a
        return {"and": operator.and_, "or": operator.or_, "xor": operator.xor}[op](a, b)
    if op in ("and", "or"):
        apply.identity = op == "and"
    return apply


def _equal(a, b):
    if isinstance(a, bool | Mask) or isinstance(b, bool | Mask):  # bools: equal where they do not differ
        return _not(_logical("xor")(a, b))
    return _compare(operator.eq)(a, b)


def _not(a):
    a = _truth(a)
    return (not a) if isinstance(a, bool) else ~a


def _pow(x, exponent):
    """x ** c, as torch's CPU kernel special-cases the small exponents, and ATen's vectorised pow
    otherwise (either side may be a number or a per-seed value: pow.Tensor_Scalar, .Scalar, .Tensor_Tensor)."""
    x, exponent = _value(x), _value(exponent)
    if not _symbolic(x) and not _symbolic(exponent):
        return _ieee(np.power)(x, exponent)
    if _symbolic(exponent):
        base = x if _symbolic(x) else exponent.function.broadcast(literal(float(x)))
        return base.pow(exponent)
    special = {2: lambda: x * x, 3: lambda: x * x * x, 1: lambda: x, 0: lambda: 1.0, 0.5: x.sqrt, -0.5: x.rsqrt,
               -1: x.reciprocal, -2: lambda: (x * x).reciprocal()}
    if exponent in special:
        return special[exponent]()
    return x.pow(float(exponent))


def _softplus(x, beta, threshold):
    x = _value(x)
    scaled = x * beta
    if not _symbolic(x):
        return x if scaled > threshold else _ieee(lambda v: np.log1p(np.exp(v)) / beta)(scaled)
    soft = scaled.exp().log1p() / beta
    return x.function.select(scaled > threshold, x, soft)


def _softplus_backward(grad, x, beta, threshold):
    grad, x = _value(grad), _value(x)
    scaled = x * beta
    if not _symbolic(scaled):  # the branch is known: no exponential of a large number is formed
        if scaled > threshold:
            return grad
        z = _NUMBER_UNARY["exp"](scaled)
        return grad * z / (z + 1.0)
    z = scaled.exp()
    return scaled.function.select(scaled > threshold, grad, grad * z / (z + 1.0))


def _ieee(function: Callable) -> Callable:
    """A function of numbers with IEEE results (inf, NaN) where Python's math would raise."""
    def apply(*numbers):
        with np.errstate(all="ignore"):
            return float(function(*(np.float64(x) for x in numbers)))
    return apply


def _erf(x):
    return math.erf(x) if x == x else x


_NUMBER_UNARY = {
    "exp": _ieee(np.exp), "expm1": _ieee(np.expm1), "log": _ieee(np.log), "log1p": _ieee(np.log1p),
    "tanh": _ieee(np.tanh), "sqrt": _ieee(np.sqrt), "sin": _ieee(np.sin), "cos": _ieee(np.cos), "abs": abs,
    "sigmoid": _ieee(lambda x: 1.0 / (1.0 + np.exp(-x))), "rsqrt": _ieee(lambda x: 1.0 / np.sqrt(x)),
    "reciprocal": _ieee(lambda x: 1.0 / x), "neg": operator.neg,
    "atan": _ieee(np.arctan), "asin": _ieee(np.arcsin), "acos": _ieee(np.arccos), "tan": _ieee(np.tan),
    "sinh": _ieee(np.sinh), "cosh": _ieee(np.cosh), "asinh": _ieee(np.arcsinh), "acosh": _ieee(np.arccosh),
    "atanh": _ieee(np.arctanh), "erf": lambda x: _erf(float(x)), "erfc": lambda x: math.erfc(float(x)) if x == x else x,
    "log2": _ieee(np.log2), "log10": _ieee(np.log10), "exp2": _ieee(np.exp2), "floor": _ieee(np.floor),
    "ceil": _ieee(np.ceil), "trunc": _ieee(np.trunc), "round": _ieee(np.round),
    "frac": _ieee(lambda x: x - np.trunc(x)),
}
_divide = _ieee(np.divide)
UNARY = {name: _unary(number, (lambda x, m=name: getattr(x, m)()) if name != "neg" else operator.neg)
         for name, number in _NUMBER_UNARY.items()}
UNARY["sign"] = UNARY["sgn"] = lambda x: _sign(_value(x))
UNARY["relu"] = lambda x: _maximum(x, 0.0)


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


TABLE: dict[str, Callable] = {
    # arithmetic
    "aten::add": _binary_arith("add"), "aten::sub": _binary_arith("sub"), "aten::rsub": _binary_arith("rsub"),
    "aten::mul": _binary_arith("mul"), "aten::div": _binary_arith("div"),
    "aten::pow": lambda node, x, exponent: _map(_pow, x, exponent),
    "aten::atan2": _elementwise(_atan2),
    "aten::square": lambda node, x: _map(lambda v: _pow(v, 2), x),
    # elementwise functions
    **{f"aten::{name}": _elementwise(fn) for name, fn in UNARY.items()},
    "aten::softplus": lambda node, x, beta=1, threshold=20: _map(lambda v: _softplus(v, beta, threshold), x),
    "aten::clamp": lambda node, x, min=None, max=None: _clamp(x, min, max),
    "aten::clamp_min": lambda node, x, min: _clamp(x, min, None),
    "aten::clamp_max": lambda node, x, max: _clamp(x, None, max),
    "aten::maximum": _elementwise(_maximum), "aten::minimum": _elementwise(_minimum),
    "aten::where": lambda node, c, a, b: _map(_where, c, a, b),
    "aten::masked_fill": lambda node, x, mask, value: _map(_where, mask, value, x),
    # derivatives autograd writes as their own operations
    "aten::tanh_backward": _elementwise(lambda g, y: _value(g) * (1.0 - _value(y) * _value(y))),
    "aten::sigmoid_backward": _elementwise(lambda g, y: _value(g) * (1.0 - _value(y)) * _value(y)),
    "aten::threshold_backward": lambda node, g, x, threshold: _map(
        lambda gv, xv: _where(_compare(operator.le)(xv, threshold), 0.0, gv), g, x),
    "aten::softplus_backward": lambda node, g, x, beta, threshold: _map(
        lambda gv, xv: _softplus_backward(gv, xv, beta, threshold), g, x),
    "aten::hardsigmoid_backward": _hardsigmoid_backward,
    "aten::hardshrink_backward": _shrink_backward, "aten::softshrink_backward": _shrink_backward,
    # comparisons and logic
    "aten::eq": _elementwise(_equal),
    "aten::ne": _elementwise(_compare(operator.ne)),
    "aten::lt": _elementwise(_compare(operator.lt)), "aten::le": _elementwise(_compare(operator.le)),
    "aten::gt": _elementwise(_compare(operator.gt)), "aten::ge": _elementwise(_compare(operator.ge)),
    "aten::logical_and": _elementwise(_logical("and")), "aten::logical_or": _elementwise(_logical("or")),
    "aten::logical_xor": _elementwise(_logical("xor")), "aten::logical_not": _elementwise(_not),
    "aten::bitwise_and": _elementwise(_logical("and")), "aten::bitwise_or": _elementwise(_logical("or")),
    "aten::bitwise_xor": _elementwise(_logical("xor")), "aten::bitwise_not": _elementwise(_not),
    "aten::isfinite": _elementwise(lambda x: x.is_finite() if _symbolic(_value(x)) else math.isfinite(_value(x))),
    # reductions over the non-seed dimensions
    "aten::sum": lambda node, x, dims=None, keepdim=False, dtype=None: _reduce(_map(_value, x), dims, keepdim, _add),
    "aten::mean": lambda node, x, dims=None, keepdim=False, dtype=None: _map(
        lambda v: v / float(math.prod(x.shape[d] for d in _dims(dims, x.ndim)) or 1),
        _reduce(_map(_value, x), dims, keepdim, _add)),
    "aten::amax": lambda node, x, dims=(), keepdim=False: _reduce(x, dims, keepdim, _maximum),
    "aten::amin": lambda node, x, dims=(), keepdim=False: _reduce(x, dims, keepdim, _minimum),
    "aten::all": lambda node, x, dims=None, keepdim=False: _reduce(_map(_truth, x), dims, keepdim,
                                                                   _logical("and")),
    "aten::any": lambda node, x, dims=None, keepdim=False: _reduce(_map(_truth, x), dims, keepdim,
                                                                   _logical("or")),
    "aten::var": _variance, "aten::var_mean": lambda node, *args, **kwargs: _variance(node, *args, **kwargs, mean=True),
    "aten::std": lambda node, *args, **kwargs: _map(UNARY["sqrt"], _variance(node, *args, **kwargs)),
    "aten::max": _max_or_min(True), "aten::min": _max_or_min(False),
    "aten::argmax": lambda node, x, dim=None, keepdim=False: _extreme_with_index(x, dim, keepdim, True)[1],
    "aten::argmin": lambda node, x, dim=None, keepdim=False: _extreme_with_index(x, dim, keepdim, False)[1],
    "aten::cumsum": _cumulative,
    "aten::linalg_vector_norm": lambda node, x, ord=2, dim=None, keepdim=False, dtype=None: _norm(x, ord, dim,
                                                                                                 keepdim),
    # products
    "aten::mm": lambda node, a, b: _matmul(a, b), "aten::bmm": lambda node, a, b: _matmul(a, b),
    "aten::mv": lambda node, a, b: _matmul(a, b), "aten::dot": lambda node, a, b: _matmul(a, b),
    "aten::matmul": lambda node, a, b: _matmul(a, b),
    "aten::addmm": lambda node, c, a, b, beta=1, alpha=1: _map(
        lambda x, y: _add(_value(x) * beta if beta != 1 else x, _value(y) * alpha if alpha != 1 else y),
        c, _matmul(a, b)),
    "aten::baddbmm": lambda node, c, a, b, beta=1, alpha=1: _map(
        lambda x, y: _add(_value(x) * beta if beta != 1 else x, _value(y) * alpha if alpha != 1 else y),
        c, _matmul(a, b)),
    # shapes and views
    "aten::view": lambda node, x, shape: x.reshape(_shape(shape, x.size)),
    "aten::_unsafe_view": lambda node, x, shape: x.reshape(_shape(shape, x.size)),
    "aten::reshape": lambda node, x, shape: x.reshape(_shape(shape, x.size)),
    "aten::permute": lambda node, x, dims: np.transpose(x, dims),
    "aten::transpose": lambda node, x, a, b: np.swapaxes(x, a, b),
    "aten::t": lambda node, x: x.T,
    "aten::unsqueeze": lambda node, x, dim: np.expand_dims(x, dim % (x.ndim + 1)),
    "aten::squeeze": lambda node, x, dims=None: _squeeze(x, dims),
    "aten::expand": lambda node, x, shape, implicit=False: _expand(x, shape),
    "aten::slice": lambda node, x, dim=0, start=None, end=None, step=1: _slice(x, dim, start, end, step),
    "aten::select": lambda node, x, dim, index: np.take(x, index, axis=dim),
    "aten::narrow": lambda node, x, dim, start, length: _slice(x, dim, start, start + length),
    "aten::index_select": lambda node, x, dim, index: np.take(x, np.asarray(index.tolist(), dtype=np.int64),
                                                              axis=dim),
    "aten::index": _index,
    "aten::cat": lambda node, tensors, dim=0: as_array(np.concatenate([t for t in tensors if t.size or t.ndim > 1],
                                                                      axis=dim)),
    "aten::stack": lambda node, tensors, dim=0: as_array(np.stack(tensors, axis=dim)),
    "aten::split": lambda node, x, size, dim=0: [_slice(x, dim, i, i + size) for i in range(0, x.shape[dim], size)],
    "aten::split_with_sizes": lambda node, x, sizes, dim=0: [
        _slice(x, dim, start, start + size) for start, size in zip(np.cumsum([0, *sizes[:-1]]).tolist(), sizes,
                                                                   strict=True)],
    "aten::unbind": lambda node, x, dim=0: [np.take(x, i, axis=dim) for i in range(x.shape[dim])],
    "aten::flip": lambda node, x, dims: np.flip(x, dims),
    "aten::gather": _gather,
    "aten::as_strided": _as_strided,
    # writes into parts of a tensor (in-place code, functionalised), as new tensors
    "aten::copy": _copy, "aten::slice_scatter": _slice_scatter, "aten::select_scatter": _select_scatter,
    "aten::index_put": _index_put, "aten::scatter": _scatter, "aten::scatter_add": lambda node, x, dim, index, src:
    _scatter(node, x, dim, index, src, reduce="add"), "aten::as_strided_scatter": _as_strided_scatter,
    "aten::_trilinear": _trilinear, "aten::rrelu_with_noise_functional": _rrelu_eval,
    "aten::clone": _identity, "aten::alias": _identity, "aten::detach": _identity,
    "aten::lift_fresh_copy": _identity, "aten::contiguous": _identity,
    "aten::_to_copy": _to_copy, "aten::to": _to_copy,
    # values that depend only on an input's shape
    **{f"aten::{name}": _shape_only for name in ("zeros_like", "ones_like", "full_like", "new_zeros", "new_ones",
                                                 "new_full")},
}

# tensors filled with a number: the argument holding it
_FILLS = {"aten::scalar_tensor": 0, "aten::full": 1}

# tensors made without values (torch.empty and its kin): the lowering gives them zeros
_UNINITIALISED = frozenset(f"aten::{name}" for name in ("empty", "empty_like", "new_empty", "new_empty_strided",
                                                         "empty_strided", "empty_permuted"))

SUPPORTED = tuple(sorted(name.removeprefix("aten::") for name in TABLE))

# the README's list of the supported operations, generated from the table by :func:`supported_markdown`
GROUPS = (
    ("arithmetic", ("add", "sub", "rsub", "mul", "div", "neg", "pow", "square", "reciprocal")),
    ("functions", ("exp", "expm1", "exp2", "log", "log1p", "log2", "log10", "tanh", "sigmoid", "relu", "softplus",
                   "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "asinh", "acosh", "atanh",
                   "erf", "erfc", "sqrt", "rsqrt", "abs", "sign", "sgn", "floor", "ceil", "trunc", "round", "frac",
                   "rrelu_with_noise_functional")),
    ("limits and choices", ("clamp", "clamp_min", "clamp_max", "maximum", "minimum", "where", "masked_fill")),
    ("comparisons and logic", ("eq", "ne", "lt", "le", "gt", "ge", "logical_and", "logical_or", "logical_xor",
                               "logical_not", "bitwise_and", "bitwise_or", "bitwise_xor", "bitwise_not", "isfinite")),
    ("reductions over non-seed dimensions", ("sum", "mean", "var", "var_mean", "std", "amax", "amin", "max", "min",
                                             "argmax", "argmin", "all", "any", "cumsum", "linalg_vector_norm")),
    ("products", ("mm", "bmm", "mv", "dot", "matmul", "addmm", "baddbmm", "_trilinear")),
    ("shapes and views", ("view", "_unsafe_view", "reshape", "permute", "transpose", "t", "unsqueeze", "squeeze",
                          "expand", "slice", "select", "narrow", "index_select", "index", "gather", "as_strided", "cat",
                          "stack", "split", "split_with_sizes", "unbind", "flip", "clone", "alias", "detach",
                          "lift_fresh_copy", "contiguous", "_to_copy", "to")),
    ("writes into part of a tensor (in-place code, as torch functionalises it)", (
        "copy", "slice_scatter", "select_scatter", "index_put", "scatter", "scatter_add", "as_strided_scatter")),
    ("derivatives autograd writes as operations of their own", (
        "tanh_backward", "sigmoid_backward", "threshold_backward", "softplus_backward", "hardsigmoid_backward",
        "hardshrink_backward",
        "softshrink_backward")),
    ("values that depend on a shape only", ("zeros_like", "ones_like", "full_like", "new_zeros", "new_ones",
                                            "new_full")),
)


def supported_markdown() -> str:
    """The README's list of supported operations: every entry of :data:`TABLE`, by group."""
    grouped = [name for _, names in GROUPS for name in names]
    if sorted(grouped) != sorted(SUPPORTED):
        raise AssertionError(f"GROUPS and TABLE differ: {sorted(set(SUPPORTED) ^ set(grouped))}")
    return "\n".join(f"- {title}: " + ", ".join(f"`{name}`" for name in names) for title, names in GROUPS)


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


def _packet(target) -> str:
    name = target.name() if hasattr(target, "name") else str(target)
    return name.split(".")[0]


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
