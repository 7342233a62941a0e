"""Build generated C++ into a function callable from Python, with torch's own CPU tool chain.

The source is compiled the way ``torch.compile`` compiles its CPU kernels (the same compiler,
flags, SIMD instruction set and on-disk cache, through its Python-bindings loader, reached in
:mod:`neurosmc.codegen.torch_api`), so the vector type ``at::vec::Vectorized`` with its vectorised
``exp``, ``log``, ``tanh``, ... is available. A built kernel is cached on disk by the hash of its
source: the same arm, components and dtype build once per machine, and processes running at once
(the jobs of a sweep) share the cache.

Arguments are passed as tensors (their data pointers) or Python ints; the call costs about a
microsecond.
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Callable, Sequence

from neurosmc.codegen.torch_api import PRELUDE, KernelBuildError, load_pybinding

__all__ = ["PRELUDE", "KernelBuildError", "available_cores", "build", "vector_width"]


def build(source: str, argument_types: Sequence[str], extra_flags: Sequence[str] = (),
          built: list | None = None) -> tuple[Callable, float]:
    """Compile ``source`` (which defines ``extern "C" void kernel(...)``) and load it.

    Args:
        source: C++ after :data:`PRELUDE` (prepended here).
        argument_types: the C types of kernel's arguments in order, e.g. ``["double*", "int64_t"]``.
        extra_flags: compiler flags after torch's own (a later flag wins).

        built: a list that gets True appended when the kernel was compiled now, False when it came
            from the cache.

    Returns:
        (the kernel as a Python function taking tensors and ints, seconds spent building or loading it).
    Raises:
        KernelBuildError: with the compiler's first error line (the whole output in
            ``compiler_output``).
    """
    start = time.perf_counter()
    kernel, compiled = load_pybinding(argument_types, PRELUDE + source, extra_flags)
    if built is not None:
        built.append(compiled)
    return kernel, time.perf_counter() - start


@functools.cache
def vector_width(ctype: str) -> int:
    """Seeds per SIMD vector of the generated code on this machine (8 doubles with AVX-512)."""
    source = f'extern "C" void kernel(int64_t* out) {{ out[0] = at::vec::Vectorized<{ctype}>::size(); }}\n'
    kernel, _ = build(source, ["int64_t*"])
    import torch

    out = torch.zeros(1, dtype=torch.int64)
    kernel(out)
    return int(out.item())


@functools.cache
def available_cores() -> int:
    """CPUs this process may run on (the threads a kernel, or a routine of the run, may use)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
