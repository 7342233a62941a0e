"""Stage 4: the kernel's C++ source around the generated functions, and its argument types.

``kernel(state, params, large_state, large_params, scratch, reference, [noise], padded, first,
count, threads, [tap buffers ...])`` runs samples first .. first + count − 1 of every seed: an
OpenMP loop over seed groups (one SIMD vector of seeds each), each keeping its small state and data
in registers (``S``, ``P``), its large blocks in place (``L``, ``Q``: the group's rows contiguous),
its thread's scratch array ``T``, for all the call's samples.
"""

from __future__ import annotations

from neurosmc.codegen.symbolic import Function, helpers_source
from neurosmc.simulation.fused_loop.spec import LoopSpec
from neurosmc.simulation.fused_loop.tables import KernelTables

# A tap's record goes to memory past the caches (a streaming store, where the instruction set has
# one): the records of a call are megabytes written once and read after the call, and ordinary
# stores would first read every line they write, and evict the seeds' state.
RECORD_SOURCE = r"""
template <typename T>
static inline void record(const at::vec::Vectorized<T>& x, T* p) {
#if defined(CPU_CAPABILITY_AVX512)
    if constexpr (std::is_same_v<T, double>) _mm512_stream_pd(p, x); else _mm512_stream_ps(p, x);
#elif defined(CPU_CAPABILITY_AVX2)
    if constexpr (std::is_same_v<T, double>) _mm256_stream_pd(p, x); else _mm256_stream_ps(p, x);
#else
    x.store(p);
#endif
}
static inline void record_fence() {  // streaming stores are ordered by a fence, before the call returns
#if defined(CPU_CAPABILITY_AVX512) || defined(CPU_CAPABILITY_AVX2)
    _mm_sfence();
#endif
}
"""

FLAGS = ("-ffp-contract=fast",)  # multiply-adds fused, as the products and the dynamics are written


def argument_types(spec: LoopSpec, taps: int) -> list[str]:
    """The C types of the kernel's arguments, in order."""
    c = spec.ctype
    types = [f"{c}*", f"const {c}*", f"{c}*", f"const {c}*", f"{c}*", f"const {c}*"]
    types += [f"const {c}*"] * spec.noisy + ["int64_t"] * 4
    types += [f"{c}*", "int64_t", "const int64_t*", "int64_t"] * taps
    return types


def _block(lines, indent: int) -> str:
    return "\n".join(" " * indent + line for line in lines)


def helper_functions(helpers: dict[str, Function]) -> str:
    """The plant's helpers (q̈ and what comes with it) as C++ functions of one vector of seeds."""
    return "\n".join(f"""// q̈ = M(q)⁻¹ (τ − f − C(q, q̇) q̇ − G(q)) for one vector of seeds; x = (q, q̇, τ)
__attribute__((noinline)) static void {name}(const V* x, const V* P, V* out) {{
    V T[{max(1, function.scratch)}];  // what the array form keeps (a component's tensors above the unroll limit)
    (void)T;
{_block(function.constant_lines(), 4)}
{_block(function.lines, 4)}
}}
""" for name, function in helpers.items())


def plant_period_source(ctype: str, width: int, rows: dict[str, int], helpers: dict[str, Function],
                        body: Function) -> str:
    """``kernel(state, params, padded, threads)``: one control period of every seed, τ held, the
    plant alone (:mod:`~neurosmc.simulation.fused_loop.plant_period`); an OpenMP loop over seed
    groups, each group's state (q, q̇, τ and the plant's continuous state) in registers."""
    return f"""
using V = at::vec::Vectorized<{ctype}>;
static constexpr int64_t W = V::size();
static_assert(W == {width}, "the vector width changed since the kernel was generated");
{helpers_source(ctype)}
{helper_functions(helpers)}

extern "C" void kernel({ctype}* state, const {ctype}* params, int64_t padded, int64_t threads) {{
{_block(body.constant_lines(), 4)}
    #pragma omp parallel for num_threads(threads) schedule(static)
    for (int64_t b = 0; b < padded; b += W) {{
        V P[{rows["P"]}];
        for (int64_t j = 0; j < {rows["P"]}; ++j) P[j] = V::loadu(params + j * padded + b);
        V S[{rows["S"]}];
        for (int64_t j = 0; j < {rows["S"]}; ++j) S[j] = V::loadu(state + j * padded + b);
        V T[{max(1, body.scratch)}];
        (void)T;
{_block(body.lines, 8)}
        for (int64_t j = 0; j < {rows["S"]}; ++j) S[j].store(state + j * padded + b);
    }}
}}
"""


def kernel_source(spec: LoopSpec, tables: KernelTables, taps: list, helpers: dict[str, Function],
                  body: Function) -> str:
    c, n = spec.ctype, spec.n
    rows = tables.rows()
    stride = 3 * n + (3 if spec.cartesian else 0)
    tap_arguments = "".join(f", {c}* tap{t}, int64_t every{t}, const int64_t* slots{t}, int64_t lanes{t}"
                            for t in range(len(taps)))
    functions = helper_functions(helpers)
    noise_argument = f" const {c}* noise," if spec.noisy else ""
    tap_rows = "\n".join(f"    const int64_t row0_{t} = (first + every{t} - 1) / every{t};" for t in range(len(taps)))
    return f"""
using V = at::vec::Vectorized<{c}>;
static constexpr int64_t W = V::size();
static_assert(W == {spec.width}, "the vector width changed since the kernel was generated");
{helpers_source(c)}
{RECORD_SOURCE}
{functions}

// samples first .. first + count − 1 of every seed; taps record their fields at their cadence
extern "C" void kernel({c}* state, const {c}* params, {c}* large_state, const {c}* large_params, {c}* scratch,
                       const {c}* reference,{noise_argument}
                       int64_t padded, int64_t first, int64_t count, int64_t threads{tap_arguments}) {{
{_block(body.constant_lines(), 4)}
{tap_rows}
    #pragma omp parallel for num_threads(threads) schedule(static)
    for (int64_t b = 0; b < padded; b += W) {{
        V P[{rows["P"]}];
        for (int64_t j = 0; j < {rows["P"]}; ++j) P[j] = V::loadu(params + j * padded + b);
        V S[{rows["S"]}];
        for (int64_t j = 0; j < {rows["S"]}; ++j) S[j] = V::loadu(state + j * padded + b);
        // the large blocks (a network's weights): this group's arrays, used in place; scratch: this thread's.
        // Three arrays of their own (restrict): a store into the weights does not make the compiler read
        // a row's activation or a seed's mask in scratch again for every weight
        V* __restrict__ L = reinterpret_cast<V*>(large_state) + (b / W) * {rows["L"]};
        const V* __restrict__ Q = reinterpret_cast<const V*>(large_params) + (b / W) * {rows["Q"]};
        V* __restrict__ T = reinterpret_cast<V*>(scratch) + omp_get_thread_num() * {max(1, body.scratch)};
        (void)L; (void)Q; (void)T;
        for (int64_t k = first; k < first + count; ++k) {{
            const {c}* r = reference + k * {stride};
{_block(body.lines, 12)}
        }}
        for (int64_t j = 0; j < {rows["S"]}; ++j) S[j].store(state + j * padded + b);
        record_fence();
    }}
}}
"""
