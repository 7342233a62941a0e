"""Seeded sensor noise: what the controller measures is q + n_q, q̇ + n_q̇, the plant moves on the
true state.

The noise of seed s at sample k on channel j (q of each joint, then q̇ of each joint) is a function
of (s, k, j) alone, a counter-based generator: a 64-bit hash of the counter (SplitMix64's
finaliser of the seed's key plus the counter times the golden ratio; the key itself the finaliser
of the seed) gives two 32-bit uniform numbers, and Box–Muller turns them into a standard normal.
So any block of samples is computed directly, in any order and for any cut of the run into calls
(the eager loop asks for one sample at a time, the fused kernel for a block per call), and seed b
of a B-seed run sees what a one-seed run with that seed sees. Nothing is stored beyond the block asked for.

Shapes: ``block(first, count)`` -> (count, 2n, B); ``sample(k)`` -> (B, 2n).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import torch

from neurosmc.codegen import cpu_kernel
from neurosmc.codegen.cpu_kernel import available_cores

_STREAM = 3_000_017  # offset of the noise stream's keys from the network's and the perturbations' seeds
_GOLDEN = -7046029254386353131  # 0x9E3779B97F4A7C15 as a signed 64-bit integer
_M1 = -4658895280553007687  # 0xBF58476D1CE4E5B9
_M2 = -7723592293110705685  # 0x94D049BB133111EB


def _shifted(x: torch.Tensor, bits: int) -> torch.Tensor:
    """Logical right shift of int64 (torch's >> is arithmetic)."""
    return (x >> bits) & ((1 << (64 - bits)) - 1)


def _mix(x: torch.Tensor) -> torch.Tensor:
    """SplitMix64's finaliser on int64 tensors (multiplications wrap, as in its definition)."""
    x = x ^ _shifted(x, 30)
    x = x * _M1
    x = x ^ _shifted(x, 27)
    x = x * _M2
    return x ^ _shifted(x, 31)


def _uniforms(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """A hash's high and low 32 bits as two float64 in (0, 1)."""
    return ((_shifted(x, 32).to(torch.float64) + 0.5) * 2.0**-32,
            ((x & 0xFFFFFFFF).to(torch.float64) + 0.5) * 2.0**-32)


_SOURCE = r"""
static inline uint64_t mix(uint64_t x) {  // SplitMix64's finaliser
    x ^= x >> 30; x *= 0xBF58476D1CE4E5B9ULL; x ^= x >> 27; x *= 0x94D049BB133111EBULL; return x ^ (x >> 31);
}
static inline double exact(uint64_t h) {  // h < 2^32 as a double, in operations a vector unit has
    return static_cast<double>(static_cast<int32_t>(static_cast<uint32_t>(h) ^ 0x80000000U)) + 2147483648.0;
}
// seed b's number of sample first + r on channel j, times scale[j * stride + b], at
// out[((b / width * count + r) * out_channels + offset + j) * width + b % width] for b < padded; keys and
// scale hold `stride` lanes (a multiple of the vector's, past the batch repeating its last seed):
// width = padded = the batch is the (count, channels, B) layout
extern "C" void kernel(const int64_t* keys, const double* scale, double* out, int64_t first, int64_t count,
                       int64_t channels, int64_t stride, int64_t threads, int64_t padded, int64_t width,
                       int64_t out_channels, int64_t offset) {
    const uint64_t golden = 0x9E3779B97F4A7C15ULL;
    using V = at::vec::Vectorized<double>;
    constexpr int64_t L = V::size();
    #pragma omp parallel for num_threads(threads) schedule(static)
    for (int64_t r = 0; r < count; ++r) {
        for (int64_t j = 0; j < channels; ++j) {
            const uint64_t step = static_cast<uint64_t>((first + r) * channels + j) * golden;
            for (int64_t g = 0; g < padded; g += width) {  // a group of lanes: contiguous in out
                double* o = out + ((g / width * count + r) * out_channels + offset + j) * width;
                for (int64_t i0 = 0; i0 < width; i0 += L) {  // L hashes, then Box–Muller on the vector
                    alignas(64) double u1[L], u2[L];
                    const int64_t* key = keys + g + i0;
                    #pragma omp simd
                    for (int64_t i = 0; i < L; ++i) {
                        const uint64_t x = mix(static_cast<uint64_t>(key[i]) + step);
                        u1[i] = (exact(x >> 32) + 0.5) * 0x1p-32;
                        u2[i] = (exact(x & 0xFFFFFFFFULL) + 0.5) * 0x1p-32;
                    }
                    const V normal = (V(-2.0) * V::loadu(u1).log()).sqrt() * (V(2.0 * M_PI) * V::loadu(u2)).cos();
                    (normal * V::loadu(scale + j * stride + g + i0)).store(o + i0, std::min<int64_t>(L, width - i0));
                }
            }
        }
    }
}
"""
_TYPES = ["const int64_t*", "const double*", "double*", *["int64_t"] * 9]
_LANES = 8  # the most doubles a vector holds (AVX-512): the keys' and scales' lanes round up to it


@functools.cache
def _kernel():
    """The C++ routine of :meth:`SensorNoise.block`, or None where it does not build."""
    try:
        kernel, _ = cpu_kernel.build(_SOURCE, _TYPES)
    except cpu_kernel.KernelBuildError:
        return None
    return kernel


class SensorNoise:
    """Gaussian measurement noise, per seed and sample.

    Args:
        seeds: the run's seeds (batch order).
        n_joints: n.
        q_std: standard deviation on each joint angle (rad), non-negative: a number, or one per
            seed ((B,): a grid's cells).
        qd_std: standard deviation on each joint velocity (rad/s), likewise.
    """

    def __init__(self, seeds: Sequence[int], n_joints: int, q_std=0.0, qd_std=0.0):
        from neurosmc.simulation.perturbations import per_seed_amount

        seeds = list(seeds)
        q, qd = (per_seed_amount(name, value, len(seeds))
                 for name, value in (("sensor_noise_q", q_std), ("sensor_noise_qd", qd_std)))
        self.n = int(n_joints)
        self.keys = _mix(torch.tensor([int(s) + _STREAM for s in seeds], dtype=torch.int64) * _GOLDEN)  # (B,)
        if not seeds:
            raise ValueError("sensor noise needs at least one seed")
        self.channels = 2 * self.n  # q's n channels, then q̇'s
        shared = bool((q == q[0]).all() and (qd == qd[0]).all())
        self.q_std, self.qd_std = (float(q[0]), float(qd[0])) if shared else (q, qd)
        # the standard deviation of each channel: (2n,) for every seed, else (2n, B) per seed
        per_channel = torch.stack([q, qd]).repeat_interleave(self.n, 0)  # (2n, B)
        self.scale = per_channel[:, 0].contiguous() if shared else per_channel

    @property
    def batch(self) -> int:
        return int(self.keys.shape[0])

    def block(self, first: int, count: int) -> torch.Tensor:
        """The noise of samples first .. first + count − 1: (count, 2n, B) float64 (by a small C++
        routine when one builds, else by :meth:`block_in_torch`: the same arithmetic, equal to the
        last bit of log and cos, tested)."""
        out = torch.empty(1, count, self.channels, self.batch, dtype=torch.float64)
        return self.fill(out, first, count)[0]

    def fill(self, out: torch.Tensor, first: int, count: int, offset: int = 0) -> torch.Tensor:
        """:meth:`block`'s numbers written into ``out``, (G, count, C, W) float64 contiguous, lanes
        grouped as a kernel of W lanes reads them (seed b at [b // W, r, offset + j, b % W]; G W ≥ B,
        the lanes past the batch repeating the last seed), channels from ``offset``; returns ``out``."""
        groups, _, out_channels, width = out.shape
        padded = groups * width
        if padded < self.batch or out.shape[1] != count or offset + self.channels > out_channels \
                or out.dtype != torch.float64 or not out.is_contiguous():
            raise ValueError(f"a noise block of shape {tuple(out.shape)} does not hold {self.batch} seeds' "
                             f"{self.channels} channels from channel {offset}")
        kernel = _kernel()
        if kernel is None:
            block = self.block_in_torch(first, count)  # (count, C, B), padded with the last seed, grouped
            block = torch.cat([block, block[..., -1:].expand(-1, -1, padded - self.batch)], -1)
            out[:, :, offset:offset + self.channels] = block.reshape(count, self.channels, groups, width) \
                .permute(2, 0, 1, 3)
            return out
        threads = max(1, min(available_cores(), count // 16))  # rows of samples split over the cores
        stride = -(-padded // _LANES) * _LANES
        lane = torch.arange(stride).clamp_max(self.batch - 1)  # the lanes past the batch: its last seed
        scale = (self.scale[:, None] if self.scale.dim() == 1 else self.scale).expand(-1, self.batch)
        kernel(self.keys[lane].contiguous(), scale[:, lane].contiguous(), out, int(first), int(count), self.channels,
               stride, threads, padded, width, out_channels, int(offset))
        return out

    def block_in_torch(self, first: int, count: int) -> torch.Tensor:
        """:meth:`block` in torch operations."""
        channels = self.channels
        counter = (torch.arange(first, first + count, dtype=torch.int64)[:, None] * channels
                   + torch.arange(channels, dtype=torch.int64)[None, :])  # (count, 2n)
        u1, u2 = _uniforms(_mix(self.keys[None, None, :] + counter[..., None] * _GOLDEN))  # (count, 2n, B)
        normal = torch.sqrt(-2.0 * torch.log(u1)) * torch.cos(2.0 * math.pi * u2)  # Box–Muller
        return normal * (self.scale[None, :, None] if self.scale.dim() == 1 else self.scale[None])

    def sample(self, k: int) -> torch.Tensor:
        """The noise of sample k: (B, channels) (q's n channels, then q̇'s)."""
        return self.block(k, 1)[0].t()

    def measured(self, q: torch.Tensor, qd: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
        """What the controller sees at sample k: q + n_q, q̇ + n_q̇. q, qd: (B, n)."""
        return self.corrupted(q, qd, self.sample(k).to(q))

    def corrupted(self, q: torch.Tensor, qd: torch.Tensor, noise: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The measurement model, given a sample's noise (B, 2n) (q's n channels, then q̇'s): q + n_q,
        q̇ + n_q̇. The fused kernel captures this, its noise read from :meth:`block`."""
        return q + noise[:, : self.n], qd + noise[:, self.n:]

    def __repr__(self) -> str:
        shown = [v if isinstance(v, float) else "per seed" for v in (self.q_std, self.qd_std)]
        return f"SensorNoise(q_std={shown[0]}, qd_std={shown[1]}, seeds={self.batch})"


class WhiteNoise(SensorNoise):
    """Standard normal numbers per seed, sample and channel from the same counter-based generator
    as the sensor's, in a stream of their own (``stream``: an offset of the seeds' keys); ``block``
    and ``sample`` as :class:`SensorNoise`'s with ``channels`` channels."""

    def __init__(self, seeds: Sequence[int], channels: int, stream: int):
        seeds = list(seeds)
        if not seeds:
            raise ValueError("noise needs at least one seed")
        self.n, self.channels = int(channels), int(channels)
        self.keys = _mix(torch.tensor([int(s) + stream for s in seeds], dtype=torch.int64) * _GOLDEN)  # (B,)
        self.q_std = self.qd_std = 1.0
        self.scale = torch.ones(self.channels, dtype=torch.float64)

    def __repr__(self) -> str:
        return f"WhiteNoise(channels={self.channels}, seeds={self.batch})"
