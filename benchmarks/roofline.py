"""What the machine itself allows a learning network's sample, measured with the kernel's own
compiler, flags and threads (the benchmark's network-size section puts it beside each network):

- :func:`measured_peak`: the float64 rate of independent fused multiply-adds on every core, the
  arithmetic peak a kernel can reach here (the clock a core runs at under load, not the nominal
  one /proc/cpuinfo gives).
- :func:`traffic_floor`: the rate of a kernel that does nothing but move a network's learned
  arrays (its weights W and the learning rule's memory M, one SIMD vector of seeds a group, each
  group's arrays contiguous, as the fused kernel keeps them) through the passes a sample makes
  over them, with one multiply-add an element: no kernel making those passes can be faster.

The passes of one sample (``Pass``: the arrays read, the arrays written):

- :data:`KERNEL_PASSES`, the fused kernel's: the forward pass reads W, the VJP reads W, the
  divergence check computes every new weight and memory (reads W and M) and the store computes
  them again and writes them (reads and writes W and M).
- :data:`EXACT_PASSES`, the fewest any kernel needs within a sample while a seed caught
  diverging keeps its old weights: the forward pass (W) comes before the update (which the
  controller's torque drives), and every new value must be checked (W and M read) before any is
  stored (W and M read and written); the VJP can share the check's pass.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import torch

from neurosmc.codegen import cpu_kernel

Pass = tuple[tuple[int, ...], tuple[int, ...]]  # (arrays read, arrays written); 0 = W, 1 = M
KERNEL_PASSES: tuple[Pass, ...] = (((0,), ()), ((0,), ()), ((0, 1), ()), ((0, 1), (0, 1)))
EXACT_PASSES: tuple[Pass, ...] = (((0,), ()), ((0, 1), ()), ((0, 1), (0, 1)))
ACCUMULATORS = 12  # independent chains: latency x FMA units on current cores, within 16 registers
CHAINS = 8  # the traffic kernel's independent multiply-add chains (a chain's latency never limits it)

_PEAK = f"""
using V = at::vec::Vectorized<double>;
extern "C" void kernel(double* out, const double* mc, int64_t iterations, int64_t threads) {{
    #pragma omp parallel num_threads(threads)
    {{
        const V mv(mc[0]), cv(mc[1]);
        V a[{ACCUMULATORS}];
        for (int j = 0; j < {ACCUMULATORS}; ++j) a[j] = V(static_cast<double>(j));
        for (int64_t i = 0; i < iterations; ++i) {{
{chr(10).join(f"            a[{j}] = at::vec::fmadd(a[{j}], mv, cv);" for j in range(ACCUMULATORS))}
        }}
        V* mine = reinterpret_cast<V*>(out) + omp_get_thread_num() * {ACCUMULATORS};
        for (int j = 0; j < {ACCUMULATORS}; ++j) a[j].store(mine + j);
    }}
}}
"""


def _peak_kernel():
    return cpu_kernel.build(_PEAK, ["double*", "const double*", "int64_t", "int64_t"])[0]


def peak_values(iterations: int, threads: int, m: float = 1.0, c: float = 1.0) -> torch.Tensor:
    """(threads, ACCUMULATORS, width) what the peak kernel's chains hold after ``iterations``
    multiply-adds a ← a m + c from a = j (j the chain)."""
    width = cpu_kernel.vector_width("double")
    out = torch.zeros(threads * ACCUMULATORS * width, dtype=torch.float64)
    _peak_kernel()(out, torch.tensor([m, c], dtype=torch.float64), iterations, threads)
    return out.reshape(threads, ACCUMULATORS, width)


def measured_peak(threads: int, seconds: float = 0.3, repeats: int = 5) -> float:
    """Flops/s of independent multiply-adds on ``threads`` threads (2 flops each), the best of
    ``repeats`` runs of about ``seconds``."""
    kernel, width = _peak_kernel(), cpu_kernel.vector_width("double")
    out = torch.zeros(threads * ACCUMULATORS * width, dtype=torch.float64)
    mc = torch.tensor([1.0, 1e-300], dtype=torch.float64)
    iterations = 1 << 16
    while True:  # grow the run until it lasts a tenth of the wanted time, then scale it
        start = time.perf_counter()
        kernel(out, mc, iterations, threads)
        elapsed = time.perf_counter() - start
        if elapsed > seconds / 10:
            break
        iterations *= 4
    iterations = max(1, int(iterations * seconds / elapsed))
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        kernel(out, mc, iterations, threads)
        best = max(best, threads * iterations * ACCUMULATORS * width * 2 / (time.perf_counter() - start))
    return best


def _traffic_source(passes: Sequence[Pass], elements: int) -> str:
    """The traffic kernel's C++: ``elements`` a multiple of :data:`CHAINS`."""
    body = []
    for reads, writes in passes:
        body.append("            {")
        body.append(f"            V acc[{CHAINS}] = {{}};")
        body.append(f"            for (int64_t i = 0; i < {elements}; i += {CHAINS}) {{")
        body.append(f"                for (int u = 0; u < {CHAINS}; ++u) {{")
        body.append(f"                    const V x = {' + '.join(f'A{r}[i + u]' for r in reads)};")
        body.append("                    acc[u] = at::vec::fmadd(x, s, acc[u]);")
        body.extend(f"                    A{w}[i + u] = x;" for w in writes)
        body.append("                }")
        body.append("            }")
        body.append(f"            for (int u = 0; u < {CHAINS}; ++u) sink = sink + acc[u];")
        body.append("            }")
    lines = "\n".join(body)
    return f"""
using V = at::vec::Vectorized<double>;
extern "C" void kernel(double* arrays, double* out, int64_t groups, int64_t samples, int64_t threads) {{
    #pragma omp parallel for num_threads(threads) schedule(static)
    for (int64_t g = 0; g < groups; ++g) {{
        V* A0 = reinterpret_cast<V*>(arrays) + g * 2 * {elements};  // the group's W, then its M
        V* A1 = A0 + {elements};
        (void)A1;
        const V zero(0.0), s(1e-300);
        V sink = zero;
        for (int64_t k = 0; k < samples; ++k) {{
{lines}
        }}
        sink.store(out + g * V::size());
    }}
}}
"""


def traffic_kernel(passes: Sequence[Pass], elements: int):
    """The traffic kernel for arrays of ``elements`` vectors (a multiple of :data:`CHAINS`):
    ``kernel(arrays, out, groups,
    samples, threads)``, arrays (groups, 2, elements, width) float64, out (groups, width)."""
    return cpu_kernel.build(_traffic_source(passes, elements), ["double*", "double*", "int64_t", "int64_t",
                                                                "int64_t"])[0]


def traffic_floor(passes: Sequence[Pass], weights: int, batch: int, threads: int, seconds: float = 0.5,
                  repeats: int = 3) -> float:
    """Samples/s (seeds x samples / s) of the traffic kernel over ``weights`` learned values a
    seed, at ``batch`` seeds: the median of ``repeats`` runs of about ``seconds``."""
    width = cpu_kernel.vector_width("double")
    groups = -(-batch // width)
    elements = -(-weights // CHAINS) * CHAINS  # whole chains: at most 7 elements more
    kernel = traffic_kernel(passes, elements)
    arrays = torch.full((groups * 2 * elements * width,), 1e-3, dtype=torch.float64)
    out = torch.zeros(groups * width, dtype=torch.float64)
    start = time.perf_counter()
    kernel(arrays, out, groups, 4, threads)
    # at most 900 samples: the values stay normal numbers (×2 a sample at most, from 1e-3)
    samples = min(900, max(4, int(4 * seconds / max(time.perf_counter() - start, 1e-6))))
    rates = []
    for _ in range(repeats):
        arrays.fill_(1e-3)
        start = time.perf_counter()
        kernel(arrays, out, groups, samples, threads)
        rates.append(groups * width * samples / (time.perf_counter() - start))
    return sorted(rates)[len(rates) // 2]
