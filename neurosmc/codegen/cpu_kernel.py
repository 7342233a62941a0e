"""Build generated C++ into a function callable from Python, with torch's own CPU tool chain.

The source is compiled the way ``torch.compile`` compiles its CPU kernels (the same compiler,
flags, SIMD instruction set and on-disk cache, through its Python-bindings loader), so a machine
that runs the compiled plant runs this too, and the vector type ``at::vec::Vectorized`` with its
vectorised ``sin``, ``cos``, ``tanh`` is available. A built kernel is cached on disk by the hash of
its source: the same arm, components and dtype build once per machine.

Arguments are passed as tensors (their data pointers) or Python ints; the call costs about a
microsecond.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

PRELUDE = """#include <torch/csrc/inductor/cpp_prefix.h>
#include <cstdint>
"""


class KernelBuildError(RuntimeError):
    """The generated source did not compile (or this torch has no CPU kernel loader)."""


def build(source: str, argument_types: Sequence[str], extra_flags: Sequence[str] = ()) -> tuple[Callable, float]:
    """Compile ``source`` (which defines ``extern "C" void kernel(...)``) and load it.

    Args:
        source: C++ after :data:`PRELUDE` (prepended here).
        argument_types: the C types of kernel's arguments in order, e.g. ``["double*", "int64_t"]``.
        extra_flags: compiler flags after torch's own (a later flag wins).

    Returns:
        (the kernel as a Python function taking tensors and ints, seconds spent building it).
    """
    try:
        from torch._inductor.codecache import CppPythonBindingsCodeCache
    except ImportError as exc:  # pragma: no cover - depends on the torch build
        raise KernelBuildError(f"this torch build cannot compile CPU kernels: {exc}") from exc
    start = time.perf_counter()
    try:
        kernel = CppPythonBindingsCodeCache.load_pybinding(list(argument_types), PRELUDE + source,
                                                       extra_flags=tuple(extra_flags))
    except Exception as exc:  # the compiler's output is long: its first error line, the rest kept
        lines = str(exc).strip().splitlines()
        first = next((line.strip() for line in lines if "error" in line.lower()), lines[-1] if lines else "")
        error = KernelBuildError(f"the generated kernel did not build ({first}); sim.fuse=false runs the "
                                 "fast path without it")
        error.compiler_output = str(exc)
        raise error from exc
    return kernel, time.perf_counter() - start
