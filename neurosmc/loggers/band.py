"""Mean and quantile band over the seeds, for many logged samples at once (the logger's statistics).

The TensorBoard logger shows, per logged sample and quantity, the mean over the seeds and a 5–95%
band. NumPy's ``quantile`` (a multi-pivot partition of every row, after a copy) costs about as much
per seed as ten samples of the fused loop, so the band is computed by a small C++ routine built with
the same tool chain as the kernel. For each quantity it goes through the logged samples in order;
the two order statistics around each quantile come from the values inside a bracket: the one that
held them at the previous logged sample, widened by how far they moved (a quantity changes little
over a few control samples), checked by one vectorised counting pass that also sums the mean;
where the check fails (the first sample, a jump), a bisection over a sorted sample of the row
(counting passes) finds the bracket instead. One pass gathers the few values inside the brackets and
``std::nth_element`` selects among them; the bracket for the next sample is read off the same
values. Interpolated linearly as NumPy's default ``linear`` method (the same numbers to round-off,
tested); quantities shared out over threads. Without a C++ compiler, NumPy does it.

Shapes: table (R, C, S): R logged samples of C quantities over S seeds (the seed stride 1, the
others any: the fused loop's tap buffer is read in place); active (R, S), nonzero for the seeds that
count (all of them where none is).
"""

from __future__ import annotations

import functools

import numpy as np
import torch

from neurosmc.codegen import cpu_kernel

_SOURCE = r"""
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

using V = at::vec::Vectorized<double>;
static constexpr int64_t W = V::size();
static constexpr int64_t FEW = 128;  // values sorted outright; more are narrowed down first
static constexpr int64_t SAMPLE = 64;  // values drawn from a row to bisect over
static constexpr double INF = std::numeric_limits<double>::infinity();

// NumPy's linear interpolation between neighbouring order statistics a <= b at fraction t
static inline double interpolate(double a, double b, double t) {
    const double d = b - a;
    return t >= 0.5 ? b - d * (1.0 - t) : a + d * t;
}

static inline double horizontal_sum(const V& x) {
    double lanes[W];
    x.store(lanes);
    double total = 0.0;
    for (int64_t j = 0; j < W; ++j) total += lanes[j];
    return total;
}

// out = in[0..m) sorted, without a branch on the data (sorting a few random values is otherwise
// bound by mispredicted branches): W values at a time are stored at their ranks, counted against
// every value (the values below, and the equal ones before). in has W writable slots past m.
static void rank_sort(double* in, int64_t m, double* out) {
    const V one(1.0), lanes = V::arange(0.0, 1.0);
    for (int64_t p = m; p < m + W; ++p) in[p] = INF;
    for (int64_t i = 0; i < m; i += W) {
        const V value = V::loadu(in + i), index = lanes + V(static_cast<double>(i));
        V rank(0.0), odd(0.0);  // two sums: an addition's latency, not its throughput, bounds one
        int64_t j = 0;
        for (; j + 2 <= m; j += 2) {
            const V a(in[j]), b(in[j + 1]), ja(static_cast<double>(j)), jb(static_cast<double>(j + 1));
            rank += ((a < value) | ((a == value) & (ja < index))) & one;
            odd += ((b < value) | ((b == value) & (jb < index))) & one;
        }
        if (j < m) {
            const V a(in[j]), ja(static_cast<double>(j));
            rank += ((a < value) | ((a == value) & (ja < index))) & one;
        }
        rank += odd;
        double ranks[W], values[W];
        rank.store(ranks);
        value.store(values);
        for (int64_t l = 0; l < W && i + l < m; ++l) out[static_cast<int64_t>(ranks[l])] = values[l];
    }
}

// the number of values of v[0..n) below t (or at most t, ``upto``): vectorised, four sums
static int64_t count(const double* v, int64_t n, double t, bool upto) {
    const V one(1.0), threshold(t);
    V c0(0.0), c1(0.0), c2(0.0), c3(0.0);
    int64_t i = 0;
    if (upto) {
        for (; i + 4 * W <= n; i += 4 * W) {
            c0 += (V::loadu(v + i) <= threshold) & one;
            c1 += (V::loadu(v + i + W) <= threshold) & one;
            c2 += (V::loadu(v + i + 2 * W) <= threshold) & one;
            c3 += (V::loadu(v + i + 3 * W) <= threshold) & one;
        }
    } else {
        for (; i + 4 * W <= n; i += 4 * W) {
            c0 += (V::loadu(v + i) < threshold) & one;
            c1 += (V::loadu(v + i + W) < threshold) & one;
            c2 += (V::loadu(v + i + 2 * W) < threshold) & one;
            c3 += (V::loadu(v + i + 3 * W) < threshold) & one;
        }
    }
    int64_t total = static_cast<int64_t>(horizontal_sum((c0 + c1) + (c2 + c3)));
    for (; i < n; ++i) total += upto ? v[i] <= t : v[i] < t;
    return total;
}

static int64_t count_below(const double* v, int64_t n, double t) { return count(v, n, t, false); }
static int64_t count_upto(const double* v, int64_t n, double t) { return count(v, n, t, true); }

// The values of v[0..n) inside [left, right] (or strictly inside, ``open``) into out, which may be v
// itself, with W writable slots past what it gets; how many.
static int64_t gather(const double* v, int64_t n, double left, double right, double* out, bool open = false) {
    int64_t count = 0, s = 0;
#if defined(CPU_CAPABILITY_AVX512)
    const __m512d l = _mm512_set1_pd(left), r = _mm512_set1_pd(right);
    for (; s + 8 <= n; s += 8) {  // each vector's values inside, packed and stored at once
        const __m512d value = _mm512_loadu_pd(v + s);
        const __mmask8 in = open ? _mm512_cmp_pd_mask(value, l, _CMP_GT_OQ) & _mm512_cmp_pd_mask(value, r, _CMP_LT_OQ)
                                 : _mm512_cmp_pd_mask(value, l, _CMP_GE_OQ) & _mm512_cmp_pd_mask(value, r, _CMP_LE_OQ);
        _mm512_storeu_pd(out + count, _mm512_maskz_compress_pd(in, value));
        count += __builtin_popcount(in);
    }
#endif
    for (; s < n; ++s) {
        const double value = v[s];
        out[count] = value;
        count += open ? (value > left) & (value < right) : (value >= left) & (value <= right);
    }
    return count;
}

// A bracket [left, right] holding ranks k and k + 1 of v[0..n), and how many values lie below it: a
// bisection over a sorted sample of v, each step one counting pass.
static int64_t bracket(const double* v, int64_t n, int64_t k, double* drawn, double* sample, double* left,
                       double* right) {
    const int64_t m = std::min<int64_t>(SAMPLE, std::max<int64_t>(1, n / 16));
    for (int64_t s = 0; s < m; ++s) drawn[s] = v[(s * n) / m];
    rank_sort(drawn, m, sample);
    int64_t lo = -1, hi = m, below = 0;  // indices into the sample; -1 stands for -inf, m for +inf
    while (hi - lo > 1) {
        const int64_t mid = (lo + hi) / 2, count = count_below(v, n, sample[mid]);
        if (count <= k) { lo = mid; below = count; } else { hi = mid; }
    }
    *left = lo < 0 ? -INF : sample[lo];
    *right = hi >= m ? INF : sample[hi];  // a value of v: at least k + 2 values are <= it
    return below;
}

struct Scratch {
    std::vector<double> compact, narrowed, sorted, drawn, sample;
    explicit Scratch(int64_t S)
        : compact(S), narrowed(S + W), sorted(S + W), drawn(SAMPLE + W), sample(SAMPLE + W) {}
};

// The value of rank r of w[0..m) (many values). First the hint (the value found at the last
// sample: with ties, as a switching term's ±Ks, it is the answer at once); then brackets of a
// sorted sample, the values strictly inside each kept (ties at its ends decide at once), until few
// are left to sort.
static double select(const double* w, int64_t m, int64_t r, double hint, Scratch& scratch) {
    if (!std::isnan(hint) && count_below(w, m, hint) <= r && r < count_upto(w, m, hint)) return hint;
    double* rest = scratch.narrowed.data();
    std::copy(w, w + m, rest);
    for (int step = 0; m > FEW && step < 16; ++step) {
        double left, right;
        bracket(rest, m, r, scratch.drawn.data(), scratch.sample.data(), &left, &right);
        const int64_t upto_left = count_upto(rest, m, left);
        if (r < upto_left) return left;  // (at most r values lie below it)
        const int64_t below_right = count_below(rest, m, right);
        if (r >= below_right) return right;  // (at least r + 2 values are at most it)
        m = gather(rest, m, left, right, rest, true);
        r -= upto_left;
    }
    if (m > FEW) {
        std::nth_element(rest, rest + r, rest + m);
        return rest[r];
    }
    rank_sort(rest, m, scratch.sorted.data());
    return scratch.sorted[r];
}

// The order statistics rank, rank + 1 of w[0..m), the values gathered from the bracket [left, right]
// (lower, upper), and the bracket to try at the next sample (far_lower, far_upper): `spread` ranks
// either side of them (read off the sorted values, or extrapolated past their ends at their spacing);
// hint: the order statistics found at the last sample.
static void order_statistics(double* w, int64_t m, int64_t rank, int64_t spread, double left, double right,
                             const double* hint, Scratch& scratch, double* lower, double* upper, double* far_lower,
                             double* far_upper) {
    if (m > FEW) {  // a wide bracket (the quantile jumped): a narrower one from a sample, if that has few
        double narrow_left, narrow_right;
        const int64_t below = bracket(w, m, rank, scratch.drawn.data(), scratch.sample.data(), &narrow_left,
                                      &narrow_right);
        const int64_t kept = count_upto(w, m, narrow_right) - count_below(w, m, narrow_left);
        if (kept <= FEW) {
            m = gather(w, m, narrow_left, narrow_right, w);
            rank -= below;
        }
    }
    if (m > FEW) {  // ties across the quantile (many values equal to it): select; the bracket halves
        *lower = select(w, m, rank, hint[0], scratch);
        *upper = select(w, m, rank + 1, hint[1], scratch);
        *far_lower = std::isfinite(left) ? *lower - 0.5 * (*lower - left) : *lower;
        *far_upper = std::isfinite(right) ? *upper + 0.5 * (right - *upper) : *upper;
        return;
    }
    double* sorted = scratch.sorted.data();
    rank_sort(w, m, sorted);
    *lower = sorted[rank];
    *upper = sorted[rank + 1];
    const double spacing = (sorted[m - 1] - sorted[0]) / static_cast<double>(std::max<int64_t>(1, m - 1));
    *far_lower = rank >= spread ? sorted[rank - spread] : *lower - spacing * static_cast<double>(spread - rank);
    *far_upper = rank + 1 + spread < m ? sorted[rank + 1 + spread]
                                       : *upper + spacing * static_cast<double>(spread - (m - rank - 2));
}

// For each of C quantities, row after row r < R (logged samples): out[r][0..2][c] = the mean over the
// seeds and the quantiles q[0], q[1] (NumPy's "linear" method), over the active seeds of the row
// (all of them where none is). x(r, c, s) = x[r * rs + c * cs + s]; active(r, s) = a[r * as + s].
// guess (C, 8): per quantity and quantile (left, right, lower, upper): the bracket to try first and
// the order statistics found last (NaN: none yet); updated. A row holding NaN gets NaN, as NumPy.
extern "C" void kernel(const double* x, const double* a, double* out, double* guess, const double* q, int64_t R,
                       int64_t C, int64_t S, int64_t rs, int64_t cs, int64_t as, int64_t masked, int64_t threads) {
    std::vector<int64_t> counted(R, S);  // the active seeds of each row
    if (masked) {
        for (int64_t r = 0; r < R; ++r) {
            const double* row = a + r * as;
            int64_t n = 0;
            for (int64_t i = 0; i < S; ++i) n += row[i] != 0.0;
            counted[r] = n == 0 ? S : n;
        }
    }
    const int64_t spread = std::max<int64_t>(8, S / 128);  // ranks either side the next bracket keeps
    #pragma omp parallel num_threads(threads)
    {
        Scratch scratch(S);
        std::vector<double> values[2] = {std::vector<double>(S + W), std::vector<double>(S + W)};
        #pragma omp for schedule(dynamic, 1)  // quantities differ in cost (ties are cheap)
        for (int64_t c = 0; c < C; ++c) {
            double* g = guess + 8 * c;
            for (int64_t r = 0; r < R; ++r) {
                double* o = out + r * 3 * C + c;
                const double* v = x + r * rs + c * cs;
                const int64_t n = counted[r];
                if (n < S) {  // some seeds diverged: the statistics of the others
                    const double* row = a + r * as;
                    int64_t m = 0;
                    for (int64_t i = 0; i < S; ++i) { scratch.compact[m] = v[i]; m += row[i] != 0.0; }
                    v = scratch.compact.data();
                }
                int64_t k[2], kk[2];
                double t[2];
                for (int j = 0; j < 2; ++j) {
                    const double position = q[j] * static_cast<double>(n - 1);
                    k[j] = std::min<int64_t>(static_cast<int64_t>(position), n - 1);
                    t[j] = position - static_cast<double>(k[j]);
                    kk[j] = std::max<int64_t>(0, std::min<int64_t>(k[j], n - 2));
                }
                // one pass: the sum, NaNs, and how many values lie below / up to each bracket tried
                const V one(1.0), left0(g[0]), right0(g[1]), left1(g[4]), right1(g[5]);
                V sum(0.0), nan(0.0), below0(0.0), upto0(0.0), below1(0.0), upto1(0.0);
                int64_t i = 0;
                for (; i + W <= n; i += W) {
                    const V value = V::loadu(v + i);
                    sum += value;
                    nan += (value != value) & one;
                    below0 += (value < left0) & one;
                    upto0 += (value <= right0) & one;
                    below1 += (value < left1) & one;
                    upto1 += (value <= right1) & one;
                }
                double total = horizontal_sum(sum);
                int64_t nans = static_cast<int64_t>(horizontal_sum(nan));
                int64_t below[2] = {static_cast<int64_t>(horizontal_sum(below0)),
                                    static_cast<int64_t>(horizontal_sum(below1))};
                int64_t upto[2] = {static_cast<int64_t>(horizontal_sum(upto0)),
                                   static_cast<int64_t>(horizontal_sum(upto1))};
                for (; i < n; ++i) {
                    const double value = v[i];
                    total += value;
                    nans += value != value;
                    below[0] += value < g[0];
                    upto[0] += value <= g[1];
                    below[1] += value < g[4];
                    upto[1] += value <= g[5];
                }
                o[0] = total / static_cast<double>(n);
                if (nans || n < 2) {
                    o[C] = o[2 * C] = nans ? std::numeric_limits<double>::quiet_NaN() : v[0];
                    continue;
                }
                for (int j = 0; j < 2; ++j) {
                    double left = g[4 * j], right = g[4 * j + 1];
                    if (!(below[j] <= kk[j] && upto[j] >= kk[j] + 2) && right > left) {
                        // the bracket tried misses (the quantile moved further): three times as wide on that side
                        const double width = right - left;
                        if (below[j] > kk[j]) left -= 2.0 * width; else right += 2.0 * width;
                        below[j] = count_below(v, n, left);
                        upto[j] = count_upto(v, n, right);
                    }
                    if (!(below[j] <= kk[j] && upto[j] >= kk[j] + 2)) {  // still: bisect
                        below[j] = bracket(v, n, kk[j], scratch.drawn.data(), scratch.sample.data(), &left, &right);
                    }
                    double lower = left, upper = left, far_lower = left, far_upper = left;
                    if (left != right) {  // (else both are that value: ties, a switching term's ±Ks)
                        double* w = values[j].data();
                        const int64_t m = gather(v, n, left, right, w);
                        order_statistics(w, m, kk[j] - below[j], spread, left, right, g + 4 * j + 2, scratch, &lower,
                                         &upper, &far_lower, &far_upper);
                    }
                    o[(1 + j) * C] = k[j] >= n - 1 ? upper : interpolate(lower, upper, t[j]);
                    // the next bracket: `spread` ranks either side, widened by how far they moved
                    const double moved_lower = std::isnan(g[4 * j + 2]) ? 0.0 : std::abs(lower - g[4 * j + 2]);
                    const double moved_upper = std::isnan(g[4 * j + 3]) ? 0.0 : std::abs(upper - g[4 * j + 3]);
                    g[4 * j] = far_lower - moved_lower;
                    g[4 * j + 1] = far_upper + moved_upper;
                    g[4 * j + 2] = lower;
                    g[4 * j + 3] = upper;
                }
            }
        }
    }
}
"""

_TYPES = ["const double*", "const double*", "double*", "double*", "const double*"] + ["int64_t"] * 8


@functools.cache
def _kernel():
    try:
        # torch's flags turn loop vectorisation off (its kernels vectorise by hand); rank_sort wants it
        kernel, _ = cpu_kernel.build(_SOURCE, _TYPES, ["-ftree-loop-vectorize"])
    except cpu_kernel.KernelBuildError:
        return None
    return kernel


class SeedBand:
    """The mean and the ``low``–``high`` quantile band over the seeds of ``quantities`` logged
    quantities, one logged sample after another (it keeps, per quantity, where the quantiles were:
    the next samples' are found from there).

    Args:
        quantities: C, the quantities of every table it is given.
        low, high: the quantiles (NumPy's ``linear`` method).
    """

    def __init__(self, quantities: int, low: float = 0.05, high: float = 0.95):
        self.quantities = int(quantities)
        self._q = torch.tensor([low, high], dtype=torch.float64)
        self._guess = torch.full((self.quantities, 8), float("nan"), dtype=torch.float64)

    def __call__(self, table: torch.Tensor, active: torch.Tensor | None = None, threads: int = 1) -> np.ndarray:
        """table: (R, C, S) float64 with the seeds contiguous, active: (R, S) or None -> (R, 3, C):
        the mean, the low and the high quantile of each quantity over the (active) seeds."""
        rows, quantities, seeds = table.shape
        if quantities != self.quantities:
            raise ValueError(f"a band over {self.quantities} quantities was given {quantities}")
        if table.dtype != torch.float64 or table.stride(2) != 1 or table.device.type != "cpu":
            table = table.detach().to("cpu", torch.float64).contiguous()
        if active is not None and tuple(active.shape) != (rows, seeds):
            raise ValueError(f"active must be ({rows}, {seeds}) for a ({rows}, {quantities}, {seeds}) table, "
                             f"got {tuple(active.shape)}")
        if active is not None and (active.dtype != torch.float64 or active.stride(1) != 1):
            active = active.detach().to("cpu", torch.float64).contiguous()
        kernel = _kernel()
        if kernel is None or seeds == 0 or rows == 0:
            return _numpy_band(table, active, self._q.tolist())
        out = torch.empty(rows, 3, quantities, dtype=torch.float64)
        mask = active if active is not None else table  # not read unless masked
        kernel(table, mask, out, self._guess, self._q, rows, quantities, seeds, table.stride(0), table.stride(1),
               mask.stride(0), int(active is not None), int(max(1, min(threads, quantities))))
        return out.numpy()


def _numpy_band(table: torch.Tensor, active: torch.Tensor | None, q: list[float]) -> np.ndarray:
    values = table.detach().to("cpu", torch.float64).numpy()
    out = np.empty((values.shape[0], 3, values.shape[1]))
    for r in range(values.shape[0]):
        picked = values[r]
        if active is not None:
            good = active[r].numpy() != 0
            if good.any():
                picked = picked[:, good]
        out[r, 0] = picked.mean(1)
        out[r, 1:] = np.quantile(picked, q, axis=1)
    return out


def mean_and_band(values: torch.Tensor, low: float = 0.05, high: float = 0.95, threads: int = 1) -> np.ndarray:
    """values: (M, S) -> (M, 3): the mean over S and the ``low`` and ``high`` quantiles (linear
    interpolation, as ``numpy.quantile``), each row on its own."""
    values = values.detach().to("cpu", torch.float64).contiguous()
    return SeedBand(values.shape[0], low, high)(values[None], None, threads)[0].T
