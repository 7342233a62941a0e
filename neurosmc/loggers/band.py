"""Mean and quantile band over the seeds, for many rows at once (the logger's statistics).

The TensorBoard logger shows, per logged sample and quantity, the mean over seeds and a 5–95%
band. NumPy's ``quantile`` (a multi-pivot partition of every row, after a copy) costs about as much
per seed as ten samples of the fused loop, so the band is computed by a small C++ routine built with
the same tool chain as the kernel: for each row, the two order statistics around each quantile
(counting passes over the row, branch-free and vectorised, bisect a sorted sample of it down to
the interval holding them; ``std::nth_element`` selects among the few values gathered from that
interval), interpolated linearly as NumPy's default ``linear`` method (the same numbers to
round-off), and the mean; rows shared out over threads. Without a C++ compiler, NumPy does it.

Shapes: values (M, S): M rows (quantities × samples) of S seeds each.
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

// NumPy's linear interpolation between neighbouring order statistics a <= b at fraction t
static inline double interpolate(double a, double b, double t) {
    const double d = b - a;
    return t >= 0.5 ? b - d * (1.0 - t) : a + d * t;
}

// the number of values of row[0..S) below t (vectorisable: no branch)
static inline int64_t count_below(const double* row, int64_t S, double t) {
    int64_t n = 0;
    for (int64_t i = 0; i < S; ++i) n += row[i] < t;
    return n;
}

// The sample interval [left, right] holding ranks k and k + 1 of row[0..S), and the count of values
// below left: a bisection over the sorted sample, each step one counting pass.
static void bracket(const double* row, int64_t S, int64_t k, const double* sample, int64_t m, double* left,
                    double* right, int64_t* below) {
    int64_t lo = -1, hi = m;  // indices into the sample; -1 stands for -inf, m for +inf
    int64_t below_lo = 0;
    while (hi - lo > 1) {
        const int64_t mid = (lo + hi) / 2;
        const int64_t n = count_below(row, S, sample[mid]);
        if (n <= k) { lo = mid; below_lo = n; } else { hi = mid; }
    }
    *left = lo < 0 ? -std::numeric_limits<double>::infinity() : sample[lo];
    *right = hi >= m ? std::numeric_limits<double>::infinity() : sample[hi];
    *below = below_lo;
}

// For each of M rows of S values: out = (mean, quantile q[0], quantile q[1]), the quantiles as
// NumPy's "linear" method interpolates between neighbouring order statistics. The two order
// statistics around each quantile: counting passes (branch-free, vectorised) bisect a sorted sample
// of the row down to the interval holding them; one pass gathers the few values inside both
// intervals; std::nth_element selects among those. A row holding NaN gets NaN, as NumPy.
extern "C" void kernel(const double* x, double* out, const double* q, int64_t M, int64_t S, int64_t threads) {
    const int64_t m = std::min<int64_t>(64, std::max<int64_t>(1, S / 16));  // sample size
    #pragma omp parallel num_threads(threads)
    {
        std::vector<double> sample(m), first(S), second(S);
        #pragma omp for schedule(static)
        for (int64_t r = 0; r < M; ++r) {
            const double* row = x + r * S;
            double total = 0.0;
            int64_t nan = 0;
            for (int64_t i = 0; i < S; ++i) { total += row[i]; nan += row[i] != row[i]; }
            out[3 * r] = total / static_cast<double>(S);
            int64_t k[2];
            double t[2];
            for (int j = 0; j < 2; ++j) {
                const double position = q[j] * static_cast<double>(S - 1);
                k[j] = std::min<int64_t>(static_cast<int64_t>(position), S - 1);
                t[j] = position - static_cast<double>(k[j]);
            }
            if (nan || S < 2) {
                const double value = nan ? std::numeric_limits<double>::quiet_NaN() : row[0];
                out[3 * r + 1] = out[3 * r + 2] = value;
                continue;
            }
            for (int64_t i = 0; i < m; ++i) sample[i] = row[(i * S) / m];
            std::sort(sample.begin(), sample.end());
            double left[2], right[2];
            int64_t below[2];
            for (int j = 0; j < 2; ++j) bracket(row, S, std::min<int64_t>(k[j], S - 2), sample.data(), m, &left[j],
                                                &right[j], &below[j]);
            int64_t n0 = 0, n1 = 0;
            for (int64_t i = 0; i < S; ++i) {  // gather both intervals in one pass, without branches
                const double v = row[i];
                first[n0] = v;
                n0 += (v >= left[0]) & (v <= right[0]);
                second[n1] = v;
                n1 += (v >= left[1]) & (v <= right[1]);
            }
            double* gathered[2] = {first.data(), second.data()};
            const int64_t count[2] = {n0, n1};
            for (int j = 0; j < 2; ++j) {
                const int64_t kk = std::min<int64_t>(k[j], S - 2), rank = kk - below[j];
                double* v = gathered[j];
                std::nth_element(v, v + rank, v + count[j]);
                const double a = v[rank], b = *std::min_element(v + rank + 1, v + count[j]);
                out[3 * r + 1 + j] = k[j] >= S - 1 ? b : interpolate(a, b, t[j]);
            }
        }
    }
}
"""


@functools.cache
def _kernel():
    try:
        # torch's flags turn loop vectorisation off (its kernels vectorise by hand); the counting passes want it
        kernel, _ = cpu_kernel.build(_SOURCE, ["const double*", "double*", "const double*", "int64_t", "int64_t",
                                              "int64_t"], ["-ftree-loop-vectorize"])
    except cpu_kernel.KernelBuildError:
        return None
    return kernel


def mean_and_band(values: torch.Tensor, low: float = 0.05, high: float = 0.95, threads: int = 1) -> np.ndarray:
    """values: (M, S) float64 -> (M, 3): the mean over S and the ``low`` and ``high`` quantiles
    (linear interpolation, as ``numpy.quantile``)."""
    values = values.detach().to("cpu", torch.float64).contiguous()
    rows, seeds = values.shape
    kernel = _kernel()
    if kernel is None or seeds == 0:
        array = values.numpy()
        return np.stack([array.mean(1), *np.quantile(array, (low, high), axis=1)], 1)
    out = torch.empty(rows, 3, dtype=torch.float64)
    kernel(values, out, torch.tensor([low, high], dtype=torch.float64), rows, seeds, int(threads))
    return out.numpy()
