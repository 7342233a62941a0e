"""The torch internals the fast path uses, reached from this module only.

- the C++ kernel builder and loader, ``torch._inductor.codecache.CppPythonBindingsCodeCache
  .load_pybinding``: builds generated C++ with the compiler, flags and disk cache that
  ``torch.compile`` uses on the CPU; its error ``torch._inductor.exc.CppCompileError`` carries the
  compiler's output;
- the C++ headers a kernel includes, :data:`PRELUDE`: the prefix ``torch.compile``'s CPU kernels
  include (its precompiled header) and ATen's SIMD vector ``at::vec::Vectorized``, which that
  prefix leaves out when the instruction set is the scalar ``default`` (``ATEN_CPU_CAPABILITY``);
- graph capture, ``torch.fx.experimental.proxy_tensor.make_fx``: aten graphs of component code
  (experimental, not underscored);
- ``torch._dynamo.config.recompile_limit``: the compiled-plant path compiles one graph per shape;
- the loader's conventions, to load a kernel built before without the tool chain's start-up (it
  probes the compiler and the CPU in subprocesses, about two seconds per process): the module it
  builds is entered as ``<name>.kernel``, reads ``_TORCHINDUCTOR_PYOBJECT_TENSOR_DATA_PTR`` from the
  environment. The built kernels are kept in this project's own per-user cache (:func:`cache_dir`).

They are private or experimental, so they may change with any torch release. :data:`TESTED`
is the torch release they were checked on (the floor of ``pyproject.toml``'s range, and the
version CI pins; a test checks all three agree and that each API below is there).
:func:`missing` says what this torch lacks, so that ``sim.backend=auto`` can fall back to the eager
loop with a reason instead of failing.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import importlib.util
import math
import os
import platform
import re
import shutil
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import torch

TESTED = "2.13"  # the release these APIs were checked on; pyproject's floor and CI's pin

PRELUDE = """#include <torch/csrc/inductor/cpp_prefix.h>
#include <ATen/cpu/vec/functional.h>
#include <ATen/cpu/vec/vec.h>
#include <cstdint>
#include <cmath>
"""


class KernelBuildError(RuntimeError):
    """The generated source did not compile (or this torch cannot build CPU kernels)."""

    compiler_output: str = ""


@functools.cache
def missing() -> str | None:
    """Why this torch cannot run the fused kernel (None when it can)."""
    try:
        from torch._inductor.codecache import CppPythonBindingsCodeCache
        from torch.fx.experimental.proxy_tensor import make_fx  # noqa: F401
    except ImportError as exc:
        return f"torch {torch.__version__} lacks an API the fused kernel uses ({exc}; tested with {TESTED})"
    if not callable(getattr(CppPythonBindingsCodeCache, "load_pybinding", None)):
        return (f"torch {torch.__version__} has no CppPythonBindingsCodeCache.load_pybinding "
                f"(the fused kernel was tested with torch {TESTED})")
    return None


def make_fx(function: Callable) -> Callable:
    """torch's graph capture at the aten level (real tensors, mutations functionalised), through
    :func:`decompositions`: composite operations arrive as the primitive ones they are made of."""
    from torch.fx.experimental.proxy_tensor import make_fx as capture

    traced = capture(torch.func.functionalize(function, remove="mutations"), tracing_mode="real",
                     decomposition_table=decompositions())

    def graph(*arguments):
        module = traced(*arguments)
        _fold_isfinite(module)
        return module

    return graph


def _decomposed_isfinite(x):  # what torch.isfinite arrives as (it is CompositeImplicitAutograd)
    aten = torch.ops.aten
    return aten.mul.Tensor(aten.eq.Tensor(x, x), aten.ne.Scalar(aten.abs.default(x), math.inf))


def _isfinite(x):
    return torch.ops.aten.isfinite.default(x)


def _fold_isfinite(module: torch.fx.GraphModule) -> None:
    """``torch.isfinite`` whole again: a composite operation is decomposed before a decomposition
    table can keep it, into (x == x) & (|x| != inf), 4 statements where the lowering's isfinite is
    one, x − x, and a conjunction of isfinite tests one more, an or (``symbolic.Finite``), once per
    learned weight and memory element in the divergence check."""
    from torch.fx import subgraph_rewriter

    subgraph_rewriter.replace_pattern(module, _decomposed_isfinite, _isfinite)


# Composite operations that torch's core ATen set keeps whole (an inference graph wants them as one
# kernel) but which are a few primitives each: decomposed too, with torch's own decompositions.
_ALSO_DECOMPOSED = ("native_layer_norm", "native_layer_norm_backward", "_softmax", "_softmax_backward_data",
                    "_log_softmax", "_log_softmax_backward_data", "gelu", "gelu_backward", "silu", "silu_backward",
                    "mish", "hardswish", "hardsigmoid", "hardtanh", "hardtanh_backward", "elu", "elu_backward",
                    "leaky_relu", "leaky_relu_backward", "celu", "selu", "relu6", "glu", "prelu", "threshold",
                    "logsumexp", "rrelu_with_noise_backward")
# lowered whole: one reduction each, fewer statements than their parts (the decomposition of all is
# not-any-not: the divergence check's 3 statements for 2; isfinite, composite, is folded back after
# the capture instead, by :func:`_fold_isfinite`); hardsigmoid_backward
# because torch's own kernel scales by 1/6 rounded to float32 in every dtype and its decomposition does not
_LOWERED_WHOLE = ("var", "var_mean", "std", "hardsigmoid_backward", "all", "any")


@functools.cache
def decompositions() -> dict:
    """The decomposition table of the capture: ``torch._decomp.core_aten_decompositions()`` (the
    core ATen set that ``torch.compile`` and ``torch.export`` lower to) and :data:`_ALSO_DECOMPOSED`,
    less :data:`_LOWERED_WHOLE`; empty where this torch lacks the API."""
    try:
        from torch._decomp import core_aten_decompositions, get_decompositions
    except ImportError:
        return {}
    aten = torch.ops.aten
    table = dict(core_aten_decompositions())
    table.update(get_decompositions([getattr(aten, name) for name in _ALSO_DECOMPOSED if hasattr(aten, name)]))
    return {op: fn for op, fn in table.items()
            if str(getattr(op, "_schema", op)).split("(")[0].removeprefix("aten::").split(".")[0] not in _LOWERED_WHOLE}


_COMPILER_ERROR = re.compile(r"^(?:\S*/)?([^/\s]+):(\d+):(\d+): (?:fatal )?error: (.*)$")


def first_compiler_error(output: str) -> str:
    """The compiler's first diagnostic (``file:line:col: error: ...``) in ``output``; else the
    last line saying what failed (a missing compiler, say)."""
    for line in output.splitlines():
        match = _COMPILER_ERROR.match(line.strip())
        if match:
            name, row, col, message = match.groups()
            return f"{name}:{row}:{col}: error: {message}"
    lines = [line.strip() for line in output.splitlines() if line.strip()]
    wanted = [line for line in lines if "not found" in line or "No such file" in line or "error" in line.lower()]
    return (wanted or lines or ["no output"])[-1]


def load_pybinding(argument_types: Sequence[str], source: str,
                   extra_flags: Sequence[str] = ()) -> tuple[Callable, bool]:
    """Build ``source`` (which defines ``extern "C" void kernel(...)``) with torch's CPU tool chain
    and return it as a Python function, with whether it was built now (False: from the cache);
    :class:`KernelBuildError` with the compiler's first error.

    A kernel built before (the same source, flags, torch, Python and CPU) is loaded from this
    module's own copy in the cache; an entry that does not load (cut short, corrupt) is rebuilt.
    Processes building the same kernel at once (the jobs of a sweep) wait for one build."""
    reason = missing()
    if reason is not None:
        raise KernelBuildError(reason)
    key = _key(argument_types, source, extra_flags)
    directory = _cache_dir()
    copy = directory / f"{key}.so"
    with open(directory / f"{key}.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if copy.exists() and _intact(copy):  # (a cut-short module can crash the loader: checked first)
            try:
                return _load(copy, key), False
            except Exception:  # any failure to load means: build it again
                pass
        copy.unlink(missing_ok=True)
        _digest_path(copy).unlink(missing_ok=True)
        return _build(argument_types, source, extra_flags, copy), True


def _build(argument_types: Sequence[str], source: str, extra_flags: Sequence[str], copy: Path) -> Callable:
    from torch._inductor.codecache import CppPythonBindingsCodeCache

    try:
        kernel = CppPythonBindingsCodeCache.load_pybinding(list(argument_types), source, extra_flags=tuple(extra_flags))
    except Exception as exc:  # the tool chain's message is long: the compiler's first error, the rest kept
        output = str(exc)
        error = KernelBuildError(f"the generated kernel did not build ({first_compiler_error(output)}); without a "
                                 "working C++ compiler only sim.backend=eager runs")
        error.compiler_output = output
        raise error from exc
    built = getattr(sys.modules.get(getattr(kernel, "__module__", "") or ""), "__file__", None)
    if built is not None:
        _store(Path(built), copy)
    return kernel


@functools.cache
def _cpu() -> str:
    """What the kernel is compiled for (``-march=native``): the CPU's model and instruction sets where
    the system says (a shared cache directory across different machines then keeps them apart)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return platform.processor()
    wanted = [line for line in lines if line.startswith(("model name", "flags", "Features", "CPU part"))]
    return "\n".join(dict.fromkeys(wanted))


def _key(argument_types: Sequence[str], source: str, extra_flags: Sequence[str]) -> str:
    parts = [torch.__version__, sys.version, platform.machine(), torch.backends.cpu.get_cpu_capability(), _cpu(),
             repr(list(argument_types)), repr(list(extra_flags)), source]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:40]


CACHE_ENV = "NEUROSMC_CACHE_DIR"  # where the built kernels are kept, overriding the platform's cache location


def cache_dir() -> Path:
    """The directory this user's built kernels are kept in: ``$NEUROSMC_CACHE_DIR`` when set, else
    the platform's per-user cache location (``$XDG_CACHE_HOME/neurosmc`` or ``~/.cache/neurosmc`` on
    Linux, ``~/Library/Caches/neurosmc`` on macOS, ``%LOCALAPPDATA%\\neurosmc\\Cache`` on Windows).
    Deleting it is safe: kernels are built again when next needed. (The compiler's own
    intermediate files stay in torch's, ``TORCHINDUCTOR_CACHE_DIR``.)"""
    given = os.environ.get(CACHE_ENV)
    if given:
        return Path(given).expanduser()
    home = Path.home()
    if sys.platform == "darwin":
        return home / "Library" / "Caches" / "neurosmc"
    if sys.platform.startswith("win"):
        return Path(os.environ.get("LOCALAPPDATA", home / "AppData" / "Local")) / "neurosmc" / "Cache"
    return Path(os.environ.get("XDG_CACHE_HOME") or home / ".cache") / "neurosmc"


def _cache_dir() -> Path:
    path = cache_dir() / "kernels"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise KernelBuildError(f"the kernel cache {path} cannot be made ({exc.strerror}); set {CACHE_ENV} to a "
                               "writable directory") from None
    return path


def _digest_path(copy: Path) -> Path:
    return copy.with_suffix(".sha256")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _intact(copy: Path) -> bool:
    """Whether a cached module is the whole file its build stored: its SHA-256 matches the digest
    written after it (a module cut short or changed, or one without its digest, is not loaded)."""
    try:
        return _digest_path(copy).read_text().strip() == _digest(copy)
    except OSError:
        return False


def _store(built: Path, copy: Path) -> None:
    """Copy a built module into the cache atomically (a reader sees the whole file or none), then
    its digest, which marks it complete."""
    for target, write in ((copy, lambda t: shutil.copyfile(built, t)),
                          (_digest_path(copy), lambda t: Path(t).write_text(_digest(built) + "\n"))):
        handle, temporary = tempfile.mkstemp(dir=copy.parent, suffix=".part")
        os.close(handle)
        try:
            write(temporary)
            os.replace(temporary, target)
        except OSError:
            Path(temporary).unlink(missing_ok=True)
            return


def _load(path: Path, key: str) -> Callable:
    name = f"neurosmc_{key}.kernel"  # the built module's init function is PyInit_kernel
    module = sys.modules.get(name)
    if module is None:
        os.environ["_TORCHINDUCTOR_PYOBJECT_TENSOR_DATA_PTR"] = str(
            torch._C._dynamo.guards._torchinductor_pyobject_tensor_data_ptr)
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[name] = module
    return module.kernel


def instruction_sets() -> tuple[str, ...]:
    """The SIMD instruction sets this CPU runs that ATen (and so the fused kernel, which is built
    for torch's) can be told to use with ``ATEN_CPU_CAPABILITY``: the one torch picks here first,
    then the narrower ones (an AVX-512 machine also runs the AVX2 and scalar kernels)."""
    native = torch.backends.cpu.get_cpu_capability().lower()
    order = ("avx512", "avx2", "default")
    return order[order.index(native):] if native in order else ("default",)


def raise_recompile_limit(limit: int) -> None:
    """Let ``torch.compile`` keep ``limit`` versions of one function per process (the compiled
    plant compiles one per batch size, dtype and arm; a sweep in one process makes several)."""
    config = torch._dynamo.config
    name = "recompile_limit" if hasattr(config, "recompile_limit") else "cache_size_limit"
    setattr(config, name, max(getattr(config, name), limit))


APIS = ("torch._inductor.codecache.CppPythonBindingsCodeCache.load_pybinding",
        "torch._inductor.exc.CppCompileError",
        "torch._C._dynamo.guards._torchinductor_pyobject_tensor_data_ptr",
        "torch.fx.experimental.proxy_tensor.make_fx",
        "torch._decomp.core_aten_decompositions",
        "torch._decomp.get_decompositions",
        "torch._dynamo.config.recompile_limit")
