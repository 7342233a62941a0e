"""The lowering's element semantics: each operation on one element, a Python number (folded
while the code is generated) or a symbolic value (a statement on a SIMD lane), with torch's
rules for NaN, signed zeros, integers and booleans."""

from __future__ import annotations

import math
import operator
from collections.abc import Callable

import numpy as np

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


def _packet(target) -> str:
    name = target.name() if hasattr(target, "name") else str(target)
    return name.split(".")[0]
