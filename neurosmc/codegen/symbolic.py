"""Symbolic scalars that record the arithmetic done on them as vectorised C++.

A :class:`Var` stands for one value per seed. Library code that works on Python floats and (B,)
tensors with ``+ - * /``, unary minus and the methods ``sin cos sqrt abs tanh sign exp log ...``
(for instance :mod:`neurosmc.robot.unrolled`, or an aten graph through
:mod:`neurosmc.codegen.lowering`) runs unchanged on Vars; every operation appends one statement to
its :class:`Function`, on ``V``, the CPU's SIMD vector of doubles (or floats), so the statement
acts on as many seeds at once as the vector holds. Python floats stay constants, and arithmetic
with an exact 0 or 1 folds away (x + 0, x * 1, x * 0) as it does in the unrolled dynamics.

    f = Function("double")
    x, y = f.argument("x", 0), f.argument("x", 1)
    z = (x * y).sin() + 1.0         # records: V t0 = x[0] * x[1]; V t1 = t0.sin(); V t2 = t1 + c0;

Comparisons give :class:`Mask` values (all bits set where true) for :meth:`Function.select`,
combined with ``& | ~``. Values are immutable; ``Function.lines`` is the straight-line body, in
program order.
"""

from __future__ import annotations

import math
from fractions import Fraction

CTYPES = ("double", "float")

# π to 50 digits, for splitting π/2 into parts that each fit the element type
_PI = Fraction("3.14159265358979323846264338327950288419716939937510")


def _split(value: Fraction, parts: int, ctype: str) -> list[float]:
    """value ≈ sum of ``parts`` numbers each exact in ``ctype`` (each the rounded remainder)."""
    import struct

    out = []
    for _ in range(parts):
        part = float(value)
        if ctype == "float":
            part = struct.unpack("f", struct.pack("f", part))[0]
        out.append(part)
        value -= Fraction(part)
    return out


def helpers_source(ctype: str) -> str:
    """C++ helpers the generated statements call, for ``V`` of ``ctype``: ``sincos_v(x, out)``
    puts sin x and cos x in out[0], out[1], sharing one range reduction. x − n π/2 with
    n = round(2x/π) (π/2 in three parts, fused multiply-adds), then the Taylor polynomials of sin
    and cos to degree 17 and 18 on |r| ≤ π/4 (truncation below 1e-19 relative), then the quadrant.
    Accurate to an ulp or two for |x| well past any joint angle (tested against torch.sin/cos);
    NaN and ±inf give NaN. At the scalar instruction set (no fused multiply-add, which the
    reduction needs) the C library's sin and cos instead."""
    if ctype not in CTYPES:
        raise ValueError(f"ctype must be one of {CTYPES}, got {ctype!r}")
    p1, p2, p3 = _split(_PI / 2, 3, ctype)
    two_over_pi = float(2 / _PI)
    sin_terms = [(-1) ** k / math.factorial(2 * k + 1) for k in range(1, 9)]  # r³ .. r¹⁷
    cos_terms = [(-1) ** k / math.factorial(2 * k) for k in range(1, 10)]  # r² .. r¹⁸

    def horner(terms, z):
        expr = f"V(static_cast<{ctype}>({terms[-1]!r}))"
        for t in reversed(terms[:-1]):
            expr = f"at::vec::fmadd({expr}, {z}, V(static_cast<{ctype}>({t!r})))"
        return expr

    return f"""
#if !defined(CPU_CAPABILITY_AVX512) && !defined(CPU_CAPABILITY_AVX2)
// the scalar instruction set: at::vec::fmadd is a multiply and an add there (no FMA), which the
// range reduction below needs exact; the C library's sin and cos, element by element, instead
static inline void sincos_v(const V& x, V* out) {{
    out[0] = x.sin();
    out[1] = x.cos();
}}
#else
static inline void sincos_v(const V& x, V* out) {{
    const V zero(static_cast<{ctype}>(0)), one(static_cast<{ctype}>(1));
    const V n = (x * V(static_cast<{ctype}>({two_over_pi!r}))).round();
    V r = at::vec::fmadd(n.neg(), V(static_cast<{ctype}>({p1!r})), x);
    r = at::vec::fmadd(n.neg(), V(static_cast<{ctype}>({p2!r})), r);
    r = at::vec::fmadd(n.neg(), V(static_cast<{ctype}>({p3!r})), r);
    const V z = r * r;
    const V s = at::vec::fmadd(r * z, {horner(sin_terms, "z")}, r);
    const V c = at::vec::fmadd(z, {horner(cos_terms, "z")}, one);
    const V quadrant = n - V(static_cast<{ctype}>(4)) * (n * V(static_cast<{ctype}>(0.25))).floor();  // n mod 4
    const V two(static_cast<{ctype}>(2)), three(static_cast<{ctype}>(3));
    const V odd = (quadrant == one) | (quadrant == three);
    const V sin_x = V::blendv(s, c, odd), cos_x = V::blendv(c, s, odd);
    out[0] = V::blendv(sin_x, sin_x.neg(), quadrant >= two);
    out[1] = V::blendv(cos_x, cos_x.neg(), (quadrant == one) | (quadrant == two));
}}
#endif
"""


class Function:
    """The body of one generated C++ function (or loop body) over SIMD vectors ``V``.

    Args:
        ctype: ``double`` or ``float``, the element type of ``V``.
    """

    def __init__(self, ctype: str = "double"):
        if ctype not in CTYPES:
            raise ValueError(f"ctype must be one of {CTYPES}, got {ctype!r}")
        self.ctype = ctype
        self.lines: list[str] = []
        self._constants: dict[str, str] = {}  # repr of the value (exact, keeps −0.0) -> name
        self._sincos: dict[str, list[Var]] = {}  # argument name -> [sin, cos]
        self._count = 0
        self._true = False  # whether the all-ones mask constant is used
        self._scopes: list[tuple[dict, dict]] = []  # the sin/cos memo and element memo of each enclosing block
        self.memo: dict = {}  # values of the array form's lazy elements made in this block (arrays.Elementwise)
        self._loops = 0
        self.scratch = 0  # V elements of per-thread scratch space the code uses (``T[...]``, see :meth:`reserve`)
        self._arrays: dict[tuple, str] = {}  # compile-time number arrays (values -> name)
        self.assumed: dict[str, bool] = {}  # masks known to be all set or all clear here (a loop's fast copy)
        self.selections: list | None = None  # (mask name, if_true, if_false) of each select, while recorded

    def mark(self) -> int:
        """A point in the code made so far, for :meth:`made_before`."""
        return self._count

    def made_before(self, name: str, mark: int) -> bool:
        """Whether ``name`` is a value this function made before ``mark`` (not in code after it)."""
        return name.startswith("t") and name[1:].isdigit() and int(name[1:]) < mark

    def _fresh_name(self) -> str:
        self._count += 1
        return f"t{self._count - 1}"

    def emit(self, expression: str) -> Var:
        """A new value ``V t<i> = expression;``."""
        name = self._fresh_name()
        self.lines.append(f"V {name} = {expression};")
        return Var(self, name)

    def statement(self, text: str) -> None:
        """A statement with no value (a store, an assignment)."""
        self.lines.append(text)

    def argument(self, array: str, index: int) -> Var:
        """The value ``array[index]`` of a ``V`` array the generated code provides."""
        return Var(self, f"{array}[{index}]")

    def broadcast(self, expression: str) -> Var:
        """A scalar C++ expression (one value for every seed) as a vector."""
        return self.emit(f"V(static_cast<{self.ctype}>({expression}))")

    def constant(self, value: float) -> str:
        """The name of a vector holding ``value`` in every lane (declared once per function)."""
        key = literal(float(value))
        if key not in self._constants:
            self._constants[key] = f"c{len(self._constants)}"
        return self._constants[key]

    def constant_lines(self) -> list[str]:
        lines = [f"const V {name}(static_cast<{self.ctype}>({value}));" for value, name in self._constants.items()]
        if self._true:  # every bit set: what a comparison that holds gives (no floating literal has it)
            zero = self._constants[literal(0.0)]
            lines.append(f"const V mask_true = {zero} == {zero};")
        for values, name in self._arrays.items():
            lines.append(f"static const {self.ctype} {name}[] = {{{', '.join(values)}}};")
        return lines

    def call(self, function: str, inputs: list, outputs: int, *extra: str) -> list[Var]:
        """``function(in, *extra, out)`` on a generated helper: in, the inputs as a V array; out,
        a fresh V array of ``outputs`` values, returned as Vars."""
        name = self._fresh_name()
        args = ", ".join(self.operand(x) for x in inputs)
        passed = ", ".join([*extra, name])
        self.lines.append(f"V {name}[{outputs}]; "
                          f"{{ const V in[{len(inputs)}] = {{{args}}}; {function}(in, {passed}); }}")
        return [Var(self, f"{name}[{i}]") for i in range(outputs)]

    def open_scope(self) -> None:
        """A C++ block starts (``if (...) {``, a loop's body): values made inside it die at its
        end, so the sin/cos memo must not hand them out afterwards. Blocks nest."""
        self._scopes.append((self._sincos, self.memo))
        self._sincos, self.memo = dict(self._sincos), dict(self.memo)

    def close_scope(self) -> None:
        """The innermost block opened by :meth:`open_scope` ends."""
        self._sincos, self.memo = self._scopes.pop()

    def loop_index(self) -> str:
        """A fresh name for a loop's index (``i<j>``, an ``int64_t``)."""
        self._loops += 1
        return f"i{self._loops - 1}"

    def reserve(self, size: int) -> int:
        """``size`` vectors of the per-thread scratch array ``T`` (where the array form keeps the
        tensors it makes): the first one's index. Every reservation is its own (nothing is reused
        within a sample), so a value written there stays valid to the end of the sample."""
        first = self.scratch
        self.scratch += size
        return first

    def number_array(self, values: tuple[float, ...]) -> str:
        """The name of a compile-time array of these numbers (``static const <ctype> k<j>[]``),
        declared once per function with the constants."""
        key = tuple(literal(float(v)) for v in values)
        if key not in self._arrays:
            self._arrays[key] = f"k{len(self._arrays)}"
        return self._arrays[key]

    def sincos(self, x: Var) -> list[Var]:
        """[sin x, cos x] from one call of the ``sincos_v`` helper (made once per argument)."""
        if x.name not in self._sincos:
            name = self._fresh_name()
            self.lines.append(f"V {name}[2]; sincos_v({x.name}, {name});")
            self._sincos[x.name] = [Var(self, f"{name}[0]"), Var(self, f"{name}[1]")]
        return self._sincos[x.name]

    def select(self, mask: Var | bool, if_true: Scalar, if_false: Scalar) -> Scalar:
        """Lane by lane, ``if_true`` where ``mask`` is set, else ``if_false`` (a Mask when both are)."""
        if isinstance(mask, bool):
            return if_true if mask else if_false
        if mask.name in self.assumed:
            return if_true if self.assumed[mask.name] else if_false
        if self.selections is not None:
            self.selections.append((mask.name, if_true, if_false))
        if isinstance(if_true, Mask | bool) and isinstance(if_false, Mask | bool):
            return self.emit_mask(f"V::blendv({self.mask_operand(if_false)}, {self.mask_operand(if_true)}, "
                                  f"{mask.name})")
        return self.emit(f"V::blendv({self.operand(if_false)}, {self.operand(if_true)}, {mask.name})")

    def emit_mask(self, expression: str) -> Mask:
        """A new mask ``V t<i> = expression;``."""
        name = self._fresh_name()
        self.lines.append(f"V {name} = {expression};")
        return Mask(self, name)

    def mask_operand(self, x) -> str:
        """A mask, or a Python bool as the all-ones or all-zeros vector."""
        if isinstance(x, bool):
            zero = self.constant(0.0)
            if not x:
                return zero
            self._true = True
            return "mask_true"
        if isinstance(x, Mask):
            return self.operand(x)
        raise TypeError(f"{x!r} is not a mask")

    def operand(self, x) -> str:
        if isinstance(x, Var):
            if x.function is not self:
                raise ValueError("a value of one generated function used in another")
            return x.name
        if isinstance(x, (int, float)) and not isinstance(x, bool):
            return self.constant(x)
        raise TypeError(f"cannot use {type(x).__name__} in generated code")


def literal(value: float) -> str:
    """A C++ literal of ``value`` (exact: repr round-trips; keeps −0.0); inf and NaN by macro."""
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return repr(value)


def _is(x, value: float) -> bool:
    return isinstance(x, float | int) and not isinstance(x, bool) and x == value


class Var:
    """One value per seed inside a :class:`Function`; arithmetic records statements."""

    __slots__ = ("function", "name")

    def __init__(self, function: Function, name: str):
        self.function, self.name = function, name

    def _binary(self, other, op: str, reverse: bool = False, result: type | None = None) -> Var:
        if not isinstance(other, (Var, int, float)) or isinstance(other, bool):
            return NotImplemented
        a, b = self.function.operand(self), self.function.operand(other)
        text = f"{b} {op} {a}" if reverse else f"{a} {op} {b}"
        return self.function.emit_mask(text) if result is Mask else self.function.emit(text)

    # arithmetic; an exact 0 or 1 on either side folds away (x * 0 -> 0 as in the unrolled dynamics)
    def __add__(self, other):
        return self if _is(other, 0.0) else self._binary(other, "+")

    def __radd__(self, other):
        return self if _is(other, 0.0) else self._binary(other, "+", True)

    def __sub__(self, other):
        return self if _is(other, 0.0) else self._binary(other, "-")

    def __rsub__(self, other):
        return -self if _is(other, 0.0) else self._binary(other, "-", True)

    def __mul__(self, other):
        if _is(other, 0.0):
            return 0.0
        return self if _is(other, 1.0) else -self if _is(other, -1.0) else self._binary(other, "*")

    def __rmul__(self, other):
        if _is(other, 0.0):
            return 0.0
        return self if _is(other, 1.0) else -self if _is(other, -1.0) else self._binary(other, "*", True)

    def __truediv__(self, other):
        return self if _is(other, 1.0) else self._binary(other, "/")

    def __rtruediv__(self, other): return self._binary(other, "/", True)

    # comparisons: masks with all bits set where true (IEEE: false wherever a NaN is involved)
    def __lt__(self, other): return self._binary(other, "<", result=Mask)
    def __le__(self, other): return self._binary(other, "<=", result=Mask)
    def __gt__(self, other): return self._binary(other, ">", result=Mask)
    def __ge__(self, other): return self._binary(other, ">=", result=Mask)
    def __ne__(self, other): return self._binary(other, "!=", result=Mask)

    def _method(self, name: str) -> Var:
        return self.function.emit(f"{self.name}.{name}()")

    def __neg__(self): return self._method("neg")
    def sin(self): return self.function.sincos(self)[0]
    def cos(self): return self.function.sincos(self)[1]
    def sqrt(self): return self._method("sqrt")
    def rsqrt(self): return self._method("rsqrt")
    def reciprocal(self): return self._method("reciprocal")
    def abs(self): return self._method("abs")
    def tanh(self): return self._method("tanh")
    def exp(self): return self._method("exp")
    def expm1(self): return self._method("expm1")
    def log(self): return self._method("log")
    def log1p(self): return self._method("log1p")

    def pow(self, other) -> Var:
        """self ** other lane by lane (ATen's vectorised pow, within an ulp of std::pow)."""
        f = self.function
        return f.emit(f"{f.operand(self)}.pow({f.operand(other)})")

    def atan2(self, other) -> Var:
        """atan2(self, other): the angle of (other, self), as torch.atan2."""
        f = self.function
        return f.emit(f"{f.operand(self)}.atan2({f.operand(other)})")

    # more of ATen's vectorised functions, one statement each
    def atan(self): return self._method("atan")
    def asin(self): return self._method("asin")
    def acos(self): return self._method("acos")
    def tan(self): return self._method("tan")
    def sinh(self): return self._method("sinh")
    def cosh(self): return self._method("cosh")
    def asinh(self): return self._method("asinh")
    def acosh(self): return self._method("acosh")
    def atanh(self): return self._method("atanh")
    def erf(self): return self._method("erf")
    def erfc(self): return self._method("erfc")
    def log2(self): return self._method("log2")
    def log10(self): return self._method("log10")
    def exp2(self): return self._method("exp2")
    def floor(self): return self._method("floor")
    def ceil(self): return self._method("ceil")
    def trunc(self): return self._method("trunc")
    def round(self): return self._method("round")
    def frac(self): return self._method("frac")

    def sigmoid(self) -> Var:
        """1 / (1 + e^{−x}), as torch's vectorised CPU kernel computes it."""
        return (1.0 + (-self).exp()).reciprocal()

    def maximum(self, other) -> Var:
        """The larger of the two lane by lane; NaN if either is NaN (torch.maximum)."""
        f = self.function
        return f.emit(f"at::vec::maximum({f.operand(self)}, {f.operand(other)})")

    def minimum(self, other) -> Var:
        f = self.function
        return f.emit(f"at::vec::minimum({f.operand(self)}, {f.operand(other)})")

    def sign(self) -> Var:
        """−1, 0 or 1 as torch.sign (0 at 0)."""
        f = self.function
        zero, one = f.constant(0.0), f.constant(1.0)
        positive = f"V::blendv({zero}, {one}, {zero} < {self.name})"
        return f.emit(f"{positive} - V::blendv({zero}, {one}, {self.name} < {zero})")

    def is_finite(self) -> Finite:
        """A mask: set where the value is neither infinite nor NaN (x − x is 0 exactly then)."""
        return Finite(self.function, self - self)

    def __eq__(self, other):  # a mask, like the other comparisons (Vars are not hashable)
        return self._binary(other, "==", result=Mask)

    __hash__ = None

    def __bool__(self):
        raise TypeError("a generated value has no truth value while the code is generated; use Function.select")

    def __repr__(self) -> str:
        return f"Var({self.name})"


class Mask(Var):
    """A per-seed truth value: all bits set in a lane where true. ``& | ^ ~`` combine masks (and
    Python bools); :meth:`value` is 1.0 or 0.0."""

    __slots__ = ()

    def _logical(self, other, op: str) -> Mask | bool:
        f = self.function
        if isinstance(other, bool):
            if op == "&":
                return self if other else False
            if op == "|":
                return True if other else self
            return ~self if other else self
        if not isinstance(other, Mask):
            return NotImplemented
        return f.emit_mask(f"{self.name} {op} {other.name}")

    def __and__(self, other): return self._logical(other, "&")
    __rand__ = __and__
    def __or__(self, other): return self._logical(other, "|")
    __ror__ = __or__
    def __xor__(self, other): return self._logical(other, "^")
    __rxor__ = __xor__

    def __invert__(self) -> Mask:
        # the all-ones pattern is a NaN, which compares unequal to 0; the all-zeros pattern is 0.0
        return self.function.emit_mask(f"{self.name} == {self.function.constant(0.0)}")

    def value(self) -> Var:
        """1.0 where set, else 0.0."""
        return self.function.select(self, 1.0, 0.0)

    def __repr__(self) -> str:
        return f"Mask({self.name})"


class Finite(Mask):
    """``torch.isfinite`` as a mask that keeps its residue x − x: +0 (no bit set) where x is
    finite, NaN elsewhere. A conjunction of such tests is the bitwise or of their residues, one
    statement where comparisons and ands take three, and ``all`` over a weight tensor accumulates
    residues (what the divergence check does for every learned weight and sample). The comparison
    is written at once; the C++ compiler drops it where only the residue is used."""

    __slots__ = ("residue",)

    def __init__(self, function: Function, residue: Var):
        super().__init__(function, function.emit_mask(f"{residue.name} == {function.constant(0.0)}").name)
        self.residue = residue

    def _logical(self, other, op: str) -> Mask | bool:
        if op == "&" and isinstance(other, Finite):
            f = self.function
            return Finite(f, f.emit(f"{self.residue.name} | {other.residue.name}"))
        return super()._logical(other, op)

    def __and__(self, other): return self._logical(other, "&")
    __rand__ = __and__

    def __repr__(self) -> str:
        return f"Finite({self.name})"


Scalar = Var | float


class Lanes(list):
    """A list of scalars with elementwise + − and scaling, so that code written for (B, n)
    tensors (the integrators) runs on n symbolic joints: ``qd + 0.5 * h * a``."""

    def _zip(self, other, op):
        if isinstance(other, list):
            if len(other) != len(self):
                raise ValueError(f"{len(self)} lanes combined with {len(other)}")
            return Lanes(op(a, b) for a, b in zip(self, other, strict=True))
        return Lanes(op(a, other) for a in self)

    def __add__(self, other): return self._zip(other, lambda a, b: a + b)
    def __radd__(self, other): return self._zip(other, lambda a, b: b + a)
    def __sub__(self, other): return self._zip(other, lambda a, b: a - b)
    def __rsub__(self, other): return self._zip(other, lambda a, b: b - a)
    def __mul__(self, other): return self._zip(other, lambda a, b: a * b)
    def __rmul__(self, other): return self._zip(other, lambda a, b: b * a)
    def __neg__(self): return Lanes(-a for a in self)
