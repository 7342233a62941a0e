"""The lowering of captured aten graphs onto SIMD lanes, op by op, against torch on the same seeds:
forward values and the VJPs autograd writes for them, in one generated kernel per group."""

from __future__ import annotations

import functools
import math
import re

import numpy as np
import pytest
import torch

from docs_tools import pages as docs_pages
from neurosmc.codegen import arrays, cpu_kernel
from neurosmc.codegen.capture import CaptureError, capture
from neurosmc.codegen.lowering import SUPPORTED, Lowering, UnsupportedOperation, supported_markdown
from neurosmc.codegen.symbolic import Function, helpers_source
from neurosmc.simulation import fused_loop

WIDTH = fused_loop.vector_width("double")
B = 3 * WIDTH + 3  # three vectors of seeds and a remainder
# the lowering's two forms: element by element (the default limit, for these small tensors) and
# the array form's loops (every tensor, at limit 0)
FORMS = pytest.mark.parametrize("unroll_limit", [None, 0], ids=["unrolled", "loops"])


def lowered(function, per_seed: dict[str, torch.Tensor], shared: dict[str, torch.Tensor] | None = None,
            unroll_limit: int | None = None):
    """Run ``function`` (one seed's torch code) as a generated kernel over the B seeds of
    ``per_seed`` ((B, ...) tensors; bool ones become masks); ``shared`` tensors are the same for
    every seed. ``unroll_limit``: the lowering's (0: every tensor in the array form, loops).
    Returns its outputs as (B, ...) tensors."""
    shared = shared or {}
    captured = capture(function, {**{k: v[:1] for k, v in per_seed.items()}, **shared})
    f, rows = Function("double"), []

    def row(values):
        rows.append(values.to(torch.float64))
        return f.argument("P", len(rows) - 1)

    def array(values, shape, mask=False):
        out = np.empty(int(np.prod(shape)), dtype=object)
        for i, v in enumerate(values):
            out[i] = (v > 0.5) if mask else v
        return out.reshape(shape)

    def per_seed_array(t):
        flat = t.reshape(B, -1)
        return array([row(flat[:, i]) for i in range(flat.shape[1])], (1, *t.shape[1:]), t.dtype == torch.bool)

    def data(t):  # a tensor constant of the code: run-time data, the same for every seed
        flat = t.detach().reshape(-1)
        return array([row(torch.full((B,), float(v), dtype=torch.float64)) for v in flat], tuple(t.shape))

    inputs = [per_seed_array(per_seed[k]) if k in per_seed else array(
        [row(torch.full((B,), float(v), dtype=torch.float64)) for v in shared[k].reshape(-1)], tuple(shared[k].shape),
        shared[k].dtype == torch.bool) for k in captured.inputs]
    outputs = Lowering("the test", data, unroll_limit=unroll_limit).run(captured.graph, inputs)
    outputs = [arrays.to_objects(arrays.materialize(v)) if isinstance(v, arrays.View) else v for v in outputs]
    stored = 0
    for value in outputs:
        for v in value.reshape(-1):
            if isinstance(v, bool) or hasattr(v, "value") and type(v).__name__ == "Mask":
                v = f.select(v, 1.0, 0.0)
            f.statement(f"{f.operand(v)}.store(out + {stored} * padded + b);")
            stored += 1
    padded = -(-B // WIDTH) * WIDTH
    source = f"""
using V = at::vec::Vectorized<double>;
{helpers_source("double")}
extern "C" void kernel(const double* params, double* out, int64_t padded) {{
{chr(10).join(f.constant_lines())}
    for (int64_t b = 0; b < padded; b += V::size()) {{
        V T[{max(1, f.scratch)}];
        V P[{max(1, len(rows))}];
        for (int64_t j = 0; j < {len(rows)}; ++j) P[j] = V::loadu(params + j * padded + b);
{chr(10).join(f.lines)}
    }}
}}
"""
    kernel, _ = cpu_kernel.build(source, ["const double*", "double*", "int64_t"])
    table = torch.stack(rows)
    table = torch.cat([table, table[:, -1:].expand(-1, padded - B)], 1).contiguous()
    out = torch.empty(stored, padded, dtype=torch.float64)
    kernel(table, out, padded)
    results, first = {}, 0
    for name, value in zip(captured.outputs, outputs, strict=True):
        size = value.size
        results[name] = out[first: first + size, :B].t().reshape(B, *value.shape[1:])
        first += size
    return results


def _inputs():
    g = torch.Generator().manual_seed(0)
    x = torch.randn(B, 4, generator=g, dtype=torch.float64)
    y = torch.randn(B, 4, generator=g, dtype=torch.float64)
    x[0, 0] = 0.0  # sign, relu and abs at exactly zero
    y[1] = x[1]  # ties for maximum, minimum, where
    return x, y


def elementwise(x, y):
    """Every supported elementwise operation, on (B, 4) inputs."""
    m = torch.tensor([[1.0, -2.0, 0.5, 3.0], [0.25, 1.0, -1.0, 2.0], [1.5, 0.0, 1.0, -0.5],
                      [2.0, 1.0, 0.0, 1.0]], dtype=x.dtype)  # a constant: run-time data
    positive = x.abs() + 0.5
    mask = x > y
    return {
        "add": x + y, "sub": x - 2.0 * y, "rsub": 1.5 - x, "mul": x * y, "div": x / (y.abs() + 1.0), "neg": -x,
        "pow2": x**2, "pow3": x**3, "sqrt_pow": positive**0.5, "rsqrt_pow": positive**-0.5, "inv_pow": positive**-1,
        "square": torch.square(x), "exp": torch.exp(x), "expm1": torch.expm1(x), "log": torch.log(positive),
        "log1p": torch.log1p(positive), "tanh": torch.tanh(x), "sigmoid": torch.sigmoid(x), "relu": torch.relu(x),
        "softplus": torch.nn.functional.softplus(3.0 * x, beta=2.0, threshold=4.0), "sin": torch.sin(x),
        "cos": torch.cos(x), "sqrt": torch.sqrt(positive), "rsqrt": torch.rsqrt(positive),
        "reciprocal": torch.reciprocal(positive), "abs": x.abs(), "sign": torch.sign(x), "sgn": torch.sgn(x),
        "clamp": x.clamp(-0.5, 0.7), "clamp_min": x.clamp(min=0.1), "clamp_max": x.clamp(max=-0.1),
        "maximum": torch.maximum(x, y), "minimum": torch.minimum(x, y), "where": torch.where(mask, x, y),
        "where_scalar": torch.where(mask, x, 0.0), "masked_fill": x.masked_fill(mask, 2.0),
        "compare": (x >= y).double() + (x <= y).double() * 2 + (x == y).double() * 4 + (x != y).double() * 8
        + (x < 0.3).double() * 16,
        "logic": (mask & (x > 0)).double() + (mask | (y > 0)).double() * 2 + (~mask).double() * 4
        + (mask ^ (y > 0)).double() * 8,
        "isfinite": torch.isfinite(x / (x - x[:, :1])).double(),
        "bool_choices": torch.where(mask, True, y > 0).double() + (x > 0).masked_fill(y > 0, True).double() * 2
        + torch.where(mask, y > 0, False).double() * 4,
        "matmul": x @ m, "einsum": torch.einsum("bi,bj->bij", x, y).reshape(x.shape[0], -1),
        "bmm": torch.bmm(x[:, None, :], torch.stack([m] * x.shape[0]))[:, 0],
        "sum": x.sum(-1, keepdim=True), "mean": y.mean(1), "amax": x.amax(-1), "amin": y.amin(-1),
        "all_any": (x > -1).all(-1).double() + (x > 1).any(-1).double() * 2,
        "norm": torch.linalg.vector_norm(x, dim=-1), "norm1": torch.linalg.vector_norm(x, ord=1, dim=-1),
        "cat": torch.cat([x, y[:, :2]], 1), "stack": torch.stack([x, y], -1).reshape(x.shape[0], -1),
        "views": x.reshape(-1, 2, 2).transpose(1, 2).reshape(x.shape[0], 4) + x[:, None, :].expand(-1, 3, -1)[:, 2],
        "slices": x[:, 1:3] * y[:, ::2] + x[:, -1:], "select": x[:, 2] - y.unbind(1)[0],
        "split": torch.split(x, 2, dim=1)[1] + torch.chunk(y, 2, dim=1)[0], "flip": torch.flip(x, [1]),
        "index": x[:, [3, 0]] + x.index_select(1, torch.tensor([1, 2])),
        "zeros_like": torch.zeros_like(x) + torch.ones_like(y) * 2 + torch.full_like(x, 3.0),
        "dtype": x.to(torch.float64) + mask.to(x.dtype),  # one floating type in the kernel: no rounding to float32
    }


@pytest.mark.every_isa
@FORMS
def test_every_elementwise_and_structural_operation_matches_torch(unroll_limit):
    x, y = _inputs()
    got = lowered(elementwise, {"x": x, "y": y}, unroll_limit=unroll_limit)
    expected = elementwise(x, y)
    assert got.keys() == expected.keys()
    for name, value in expected.items():
        torch.testing.assert_close(got[name], value, rtol=1e-13, atol=1e-14, msg=lambda m, name=name: f"{name}: {m}")


def _vjp_case(x, y, w, cotangent):
    """A function of learned parameters (w) through many operations, and its VJP by autograd."""
    def forward(p):
        hidden = torch.einsum("bhi,bi->bh", p["w"], x)  # (B, 3)
        parts = torch.cat([torch.tanh(hidden), torch.sigmoid(hidden), torch.relu(hidden),
                           torch.nn.functional.softplus(hidden), torch.exp(-hidden.square()),
                           torch.log(hidden.abs() + 1.0), torch.sqrt(hidden.abs() + 0.1), torch.sin(hidden),
                           torch.cos(hidden), hidden.clamp(-0.5, 0.5), torch.where(hidden > 0, hidden, 0.3 * hidden),
                           torch.abs(hidden) * p["b"], hidden ** 3 / (1.0 + p["b"] ** 2)], 1)
        pooled = torch.stack([parts.mean(1), torch.linalg.vector_norm(parts, dim=1), parts.amax(1)], 1)
        return pooled + p["b"] * y[:, :3]

    params = {"w": w, "b": y[:, 3:4].clone()}
    out, pullback = torch.func.vjp(forward, params)
    (grads,) = pullback(cotangent)
    return {"out": out, "grad_w": grads["w"], "grad_b": grads["b"]}


@pytest.mark.every_isa
@FORMS
def test_vjps_as_autograd_computes_them_match_torch(unroll_limit):
    x, y = _inputs()
    g = torch.Generator().manual_seed(1)
    w = torch.randn(B, 3, 4, generator=g, dtype=torch.float64)
    cotangent = torch.randn(B, 3, generator=g, dtype=torch.float64)
    got = lowered(_vjp_case, {"x": x, "y": y, "w": w, "cotangent": cotangent}, unroll_limit=unroll_limit)
    for name, value in _vjp_case(x, y, w, cotangent).items():
        torch.testing.assert_close(got[name], value, rtol=1e-12, atol=1e-13, msg=lambda m, name=name: f"{name}: {m}")
    assert got["grad_w"].abs().max() > 1e-3  # the check has teeth


@FORMS
def test_shared_inputs_and_in_place_code(unroll_limit):
    """Inputs shared by every seed (a reference sample) and in-place updates (functionalised)."""
    x, y = _inputs()

    def code(x, shared):
        z = x.clone()
        z += shared
        z.mul_(2.0)
        return {"z": z, "sum": z.sum(1)}

    shared = torch.tensor([0.5, -1.0, 2.0, 0.0], dtype=torch.float64)
    got = lowered(code, {"x": x}, {"shared": shared}, unroll_limit=unroll_limit)
    torch.testing.assert_close(got["z"], (x + shared) * 2.0, rtol=1e-15, atol=0)


@pytest.mark.parametrize("operation, named", [
    (lambda x: torch.special.erfcx(x), r"the test uses aten\.special_erfcx"),  # an operation it does not know
    (lambda x: torch.div(x, 3.0, rounding_mode="floor"), r"aten\.div.*rounding_mode='floor'"),  # nor this overload
])
def test_what_the_lowering_does_not_take_is_named(operation, named):
    captured = capture(lambda x: {"y": operation(x)}, {"x": torch.zeros(1, 2, dtype=torch.float64)})
    f = Function("double")
    inputs = [np.array([[f.argument("P", 0), f.argument("P", 1)]], dtype=object)]
    with pytest.raises(UnsupportedOperation, match=named):
        Lowering("the test").run(captured.graph, inputs)


def test_code_that_branches_on_a_value_is_a_capture_error():
    def code(x):
        return {"y": x * 2 if bool(x.sum() > 0) else x}  # data-dependent: one branch would be baked in

    with pytest.raises(CaptureError, match=r"branches on a tensor's value at test_lowering.py:\d+ in code "
                                           r"\(`return .* if bool\(x.sum\(\) > 0\) else x}`\)"):
        capture(code, {"x": torch.ones(1, 2)})


def test_the_docs_list_the_supported_operations():
    """The documentation's list is the one generated from the lowering's table (paste
    ``supported_markdown()`` into it when an operation is added)."""
    section = docs_pages.section("Supported operations")
    assert supported_markdown() in section
    listed = set(re.findall(r"`([a-z_0-9]+)`", supported_markdown()))
    assert listed == set(SUPPORTED)


def more_operations(x, y):
    """The operations torch's decompositions lead to, and the ones they leave whole, on (B, 4)."""
    positive = x.abs() + 0.5
    h = x * 2.0
    h[:, 0] = 0.0  # index assignment into a non-seed dimension
    h[:, 2:4] = h[:, 2:4] * y[:, :2]
    values, indices = x.max(-1, keepdim=True)
    smallest = y.min(1)
    outer = torch.tanh(x[:, :, None] * y[:, None, :])  # (B, 4, 4), computed lazily in the array form
    return {
        # reshapes the array form cannot express by strides: a transposed lazy value flattened (each
        # element by division), and a reduction over what a flatten merged (over the original dims)
        "flattened_transpose": outer.transpose(1, 2).reshape(x.shape[0], -1),
        "flattened_reductions": torch.isfinite(outer.reshape(x.shape[0], -1)).all(-1).double()
        + outer.reshape(x.shape[0], -1).sum(-1) + outer.transpose(1, 2).reshape(x.shape[0], 2, 8).amax(-1).sum(-1),
        "pow_any": positive ** 1.5 + positive ** -0.3 + 2.0 ** x + positive ** y, "atan": torch.atan(x),
        "atan2": torch.atan2(x, y) + torch.atan2(x, torch.full_like(x, -1.0)), "erf": torch.erf(x),
        "erfc": torch.erfc(x),
        "trig": torch.tan(0.5 * x) + torch.asin(0.5 * torch.tanh(x)) + torch.acos(0.3 * y.tanh()),
        "hyperbolic": torch.sinh(x) + torch.cosh(y) + torch.asinh(x) + torch.acosh(positive + 1.0)
        + torch.atanh(0.5 * torch.tanh(y)),
        "logs": torch.log2(positive) + torch.log10(positive) + torch.exp2(x),
        "rounding": torch.floor(3 * x) + torch.ceil(3 * y) * 2 + torch.trunc(3 * x) * 4 + torch.round(3 * y) * 8
        + torch.frac(3 * x),
        "var": x.var(-1, keepdim=True), "var_biased": x.var(1, correction=0), "std": y.std(-1),
        "var_mean": torch.stack(torch.var_mean(x, -1), 1), "max": values + indices, "min": smallest.values
        + smallest.indices, "argmax": x.argmax(-1).double() + y.argmin(1).double(),
        "cumsum": x.cumsum(-1), "assigned": h, "index_put": x.index_fill(1, torch.tensor([1, 3]), -2.0),
        "gather": torch.gather(y, 1, indices.expand(-1, 2)),
        "scatter": torch.zeros_like(x).scatter(1, indices, values),
        "where_nan": torch.where(torch.isfinite(torch.log(x)), torch.log(x.abs() + 1), 0.0),
    }


@pytest.mark.every_isa
@FORMS
def test_more_operations_match_torch(unroll_limit):
    x, y = _inputs()
    got = lowered(more_operations, {"x": x, "y": y}, unroll_limit=unroll_limit)
    for name, value in more_operations(x, y).items():
        torch.testing.assert_close(got[name], value, rtol=1e-13, atol=1e-13, msg=lambda m, name=name: f"{name}: {m}")
    assert (got["max"] % 1 != 0).all() and got["assigned"][:, 0].abs().max() == 0  # indices added; the zeroed column


# every layer and activation of torch.nn that acts per sample (RReLU and Dropout in eval mode)
ACTIVATIONS = ("ReLU", "ReLU6", "LeakyReLU", "ELU", "SELU", "CELU", "GELU", "SiLU", "Mish", "Softplus", "Softsign",
               "Tanh", "Tanhshrink", "Sigmoid", "Hardsigmoid", "Hardswish", "Hardtanh", "Hardshrink", "Softshrink",
               "LogSigmoid", "Threshold", "GLU", "Softmin", "Softmax", "LogSoftmax", "RReLU", "Identity", "Dropout")


@functools.cache
def _layers() -> dict[str, torch.nn.Module]:
    torch.manual_seed(0)
    nn = torch.nn
    arguments = {"Threshold": (0.1, 0.0), "Softmin": (-1,), "Softmax": (-1,), "LogSoftmax": (-1,)}
    layers = {name: getattr(nn, name)(*arguments.get(name, ())) for name in ACTIVATIONS}
    layers["GELU_tanh"] = nn.GELU(approximate="tanh")
    layers.update(Linear=nn.Linear(4, 3), Bilinear=nn.Bilinear(4, 4, 2), LayerNorm=nn.LayerNorm(4),
                  RMSNorm=nn.RMSNorm(4), PReLU=nn.PReLU(4),
                  Flatten=nn.Sequential(nn.Unflatten(1, (2, 2)), nn.Flatten()),
                  Sequential=nn.Sequential(nn.Linear(4, 5), nn.LayerNorm(5), nn.SiLU(), nn.GELU(), nn.Linear(5, 2)))
    for layer in layers.values():
        layer.double().eval()
        for p in layer.parameters():  # away from the defaults (LayerNorm's 1 and 0), so each parameter shows
            p.data.add_(0.1 * torch.randn_like(p))
    return layers


def layer_outputs_and_vjps(x, y, cotangent):
    """Each layer on the seed's input: its output and the VJP of a cotangent, w.r.t. the input
    and every parameter (as autograd computes it; the parameters the same for every seed)."""
    out = {}
    for name, layer in _layers().items():
        params = dict(layer.named_parameters())

        def forward(p, u, layer=layer, name=name):
            return torch.func.functional_call(layer, p, (u, y) if name == "Bilinear" else (u,))

        value, pullback = torch.func.vjp(forward, params, x)
        grads, grad_x = pullback(cotangent[:, : value.shape[1]].contiguous())
        out[name] = value
        out[f"{name} dx"] = grad_x
        out.update({f"{name} d{k}": g.reshape(1, -1).expand(x.shape[0], -1) if x.shape[0] == 1 else g.reshape(1, -1)
                    for k, g in grads.items()})
    return out


@pytest.mark.every_isa
@FORMS
def test_every_per_sample_torch_nn_layer_fuses_forward_and_vjp(unroll_limit):
    x, y = _inputs()
    cotangent = torch.randn(B, 4, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    got = lowered(layer_outputs_and_vjps, {"x": x, "y": y, "cotangent": cotangent}, unroll_limit=unroll_limit)
    for b in (0, WIDTH + 1, B - 1):  # seeds of the first, second and last vector, each against torch alone
        expected = layer_outputs_and_vjps(x[b: b + 1], y[b: b + 1], cotangent[b: b + 1])
        assert got.keys() == expected.keys()
        for name, value in expected.items():
            torch.testing.assert_close(got[name][b: b + 1], value, rtol=1e-12, atol=1e-13,
                                       msg=lambda m, name=name: f"{name}: {m}")
    assert {name.split(" ")[0] for name in got} >= set(ACTIVATIONS) | {"Linear", "Bilinear", "LayerNorm", "RMSNorm"}


def test_constant_arrays_in_the_array_form_keep_their_values_exactly():
    """Compile-time arrays: all equal is one number (its sign of zero kept: −0.0 and 0.0 differ),
    a boolean array gives bools at a known position and masks at a loop's."""
    f = Function("double")
    mixed = arrays.as_view(f, np.array([-0.0, 0.0, -0.0], dtype=object))
    assert not isinstance(mixed.source, arrays.Uniform)
    assert [repr(mixed.element([i])) for i in range(3)] == ["-0.0", "0.0", "-0.0"]
    zeros = arrays.as_view(f, np.array([-0.0, -0.0], dtype=object))
    assert isinstance(zeros.source, arrays.Uniform) and repr(zeros.element([1])) == "-0.0"
    mask = arrays.as_view(f, np.array([True, False], dtype=object))
    assert mask.element([0]) is True and mask.element([1]) is False
    assert type(mask.element([arrays.Index.of("i0")])).__name__ == "Mask"


def _stored_in_place(values: dict[str, torch.Tensor], new_values) -> tuple[dict[str, torch.Tensor], str]:
    """Run :func:`arrays.store_arrays` on state arrays ``values`` (name: (B, 8, 8)) held in one
    in-place array L: ``new_values(views)`` gives each one's new value from views of the old ones.
    Returns the arrays after the kernel and its body's code."""
    f, names = Function("double"), list(values)
    size = 64
    views = {name: arrays.View(arrays.Buffer(f, "L", i * size, size), (8, 8)) for i, name in enumerate(names)}
    new = new_values(views)
    arrays.store_arrays(f, [(views[name].source, new[name]) for name in names])
    padded = -(-B // WIDTH) * WIDTH
    rows = len(names) * size
    source = f"""
using V = at::vec::Vectorized<double>;
{helpers_source("double")}
extern "C" void kernel(double* state, int64_t padded) {{
{chr(10).join(f.constant_lines())}
    for (int64_t b = 0; b < padded; b += V::size()) {{
        V T[{max(1, f.scratch)}];
        V L[{rows}];
        for (int64_t j = 0; j < {rows}; ++j) L[j] = V::loadu(state + j * padded + b);
{chr(10).join(f.lines)}
        for (int64_t j = 0; j < {rows}; ++j) L[j].store(state + j * padded + b);
    }}
}}
"""
    kernel, _ = cpu_kernel.build(source, ["double*", "int64_t"])
    table = torch.cat([values[name].reshape(B, size).t() for name in names])
    table = torch.cat([table, table[:, -1:].expand(-1, padded - B)], 1).contiguous()
    kernel(table, padded)
    out = {name: table[i * size:(i + 1) * size, :B].t().reshape(B, 8, 8) for i, name in enumerate(names)}
    return out, "\n".join(f.lines)


def test_in_place_stores_of_one_shape_share_a_loop_only_where_their_reads_allow():
    """A weight and its momentum updated in place from each other's old values at the same
    position: one loop writes both. A value that reads another's target elsewhere (transposed)
    must be stored in order, in loops of their own; both give what torch's simultaneous update gives."""
    g = torch.Generator().manual_seed(1)
    w, m, a = (torch.randn(B, 8, 8, generator=g, dtype=torch.float64) for _ in range(3))

    def aligned(v):
        return {"w": arrays.elementwise(lambda x, y: x + 0.5 * y, v["w"], v["m"]),
                "m": arrays.elementwise(lambda x, y: 0.9 * y - 0.1 * x, v["w"], v["m"])}

    got, code = _stored_in_place({"w": w, "m": m}, aligned)
    torch.testing.assert_close(got["w"], w + 0.5 * m, rtol=1e-15, atol=0)
    torch.testing.assert_close(got["m"], 0.9 * m - 0.1 * w, rtol=1e-15, atol=0)
    assert code.count("for (") == 2  # one loop nest of two dimensions for both stores

    def transposed(v):  # w reads m's old value at the mirrored position, so w is stored first
        return {"w": arrays.elementwise(lambda x, y: x + y, v["w"], v["m"].transpose(1, 0)),
                "m": arrays.elementwise(lambda x, y: 2.0 * y, v["a"], v["m"]), "a": v["a"]}

    got, code = _stored_in_place({"w": w, "m": m, "a": a}, transposed)
    torch.testing.assert_close(got["w"], w + m.transpose(1, 2), rtol=1e-15, atol=0)
    torch.testing.assert_close(got["m"], 2.0 * m, rtol=1e-15, atol=0)
    torch.testing.assert_close(got["a"], a, rtol=0, atol=0)
    assert code.count("for (") == 4  # two loop nests, in order
    stored = re.findall(r"^L\[(.*)\] = ", code, re.MULTILINE)
    assert len(stored) == 2 and stored[0].endswith("i0") and stored[1].endswith("+ 64")  # w, then m


def test_torch_isfinite_is_captured_whole():
    """torch.isfinite is composite (decomposed before a decomposition table sees it): it is folded
    back into one node, and lowered as x − x == 0 (the decomposition is 4 statements)."""
    captured = capture(lambda x: {"all": torch.isfinite(x).all(-1)}, {"x": torch.zeros(1, 4, dtype=torch.float64)})
    targets = [str(node.target) for node in captured.graph.graph.nodes if node.op == "call_function"]
    assert targets == ["aten.isfinite.default", "aten.all.dim"]
    x = torch.tensor([[1.0, -0.0, 2.0, 3.0]] * B, dtype=torch.float64)
    x[1, 2], x[2, 0], x[3, 3] = math.inf, -math.inf, math.nan
    got = lowered(lambda x: {"finite": torch.isfinite(x)}, {"x": x})
    assert torch.equal(got["finite"].bool(), torch.isfinite(x))


@pytest.mark.every_isa
@pytest.mark.parametrize("columns", [6, 40], ids=["unrolled", "loops"])
def test_all_of_isfinite_tests_matches_torch(columns):
    """``all`` over isfinite tests (the divergence check of every learned weight) or-s the tests'
    residues x − x; it must still be false exactly where torch's is, for every kind of value."""
    g = torch.Generator().manual_seed(3)
    a = torch.randn(B, 2, columns, generator=g, dtype=torch.float64) * 1e300
    b = torch.randn(B, 2, columns, generator=g, dtype=torch.float64)
    a[0, 0, 0], a[1, 1, -1], a[2, 0, 3], b[3, 1, 2], b[4, 0, 0] = math.inf, -math.inf, math.nan, math.nan, math.inf
    a[5, 0, 1], b[5, 1, 1], a[6, 1, 0] = 5e-324, -0.0, 1.7e308  # a denormal, −0 and the largest finite: finite
    a[7] = a[7] * 1e10  # overflows to ±inf where |a| > 1.8e298
    a[8, 0] = a[8, 0] * 0.0 + math.inf

    def code(a, b):
        return {"both": (torch.isfinite(a) & torch.isfinite(b)).all(-1),
                "every": torch.isfinite(a * 2.0).reshape(a.shape[0], -1).all(-1),
                "with_a_comparison": (torch.isfinite(a) & (b < 3.0)).all(-1),
                "none": (~torch.isfinite(b)).any(-1),
                "with_constants": (torch.isfinite(a) & (torch.arange(a.shape[-1]) != 1)).all(-1),
                "and_true": (torch.isfinite(b) & (torch.arange(a.shape[-1]) >= 0)).all(-1)}

    got = lowered(code, {"a": a, "b": b})
    expected = code(a, b)
    assert expected["both"].logical_not().any() and expected["both"].any()
    for key, value in expected.items():
        assert torch.equal(got[key].bool(), value), key
