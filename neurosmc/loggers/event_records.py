"""A block of TensorBoard events as the bytes of an event file, in one call (the logger's writing).

Every logged sample is one ``Event`` (wall time, step, a ``Summary`` of every scalar) framed as a
TFRecord: its length, the masked CRC-32C of the length, the event, the masked CRC-32C of the event.
The summaries of a layout differ only in their floats, so one serialized summary serves as a
template with the floats written in at their byte offsets. Through tensorboard's record writer and
protobuf a record costs about 12 µs of Python (as much as the statistics of the sample over a
thousand seeds); this C++ routine, built with the kernel's tool chain, writes a block of them at a
microsecond each (framed byte for byte as tensorboard's record writer frames the same event bytes,
and read back by TensorBoard's loader: tested; a zero step or wall time is written out, where
protobuf would leave the field out, which parses the same). Without a C++ compiler the
record writer does it.

Shapes: values (R, N) float32, the N floats of each of R events; offsets (N,) their byte offsets in
the template; steps (R,).
"""

from __future__ import annotations

import functools
import struct

import numpy as np
import torch

from neurosmc.codegen import cpu_kernel

_SOURCE = r"""
#include <cstring>
#if defined(__SSE4_2__)
#include <nmmintrin.h>
#endif

// CRC-32C (Castagnoli), as TFRecords checksum their parts: the SSE4.2 instruction, else a table
static uint32_t crc32c(const uint8_t* p, int64_t n) {
    uint32_t c = 0xFFFFFFFFu;
#if defined(__SSE4_2__)
    for (; n >= 8; p += 8, n -= 8) {
        uint64_t word;
        std::memcpy(&word, p, 8);
        c = static_cast<uint32_t>(_mm_crc32_u64(c, word));
    }
    for (; n > 0; ++p, --n) c = _mm_crc32_u8(c, *p);
#else
    static const struct Table {
        uint32_t entry[256];
        Table() {
            for (uint32_t i = 0; i < 256; ++i) {
                uint32_t x = i;
                for (int k = 0; k < 8; ++k) x = (x >> 1) ^ (0x82F63B78u & (0u - (x & 1u)));
                entry[i] = x;
            }
        }
    } table;
    for (; n > 0; ++p, --n) c = table.entry[(c ^ *p) & 0xFFu] ^ (c >> 8);
#endif
    return c ^ 0xFFFFFFFFu;
}

static inline uint32_t masked(uint32_t x) { return ((x >> 15) | (x << 17)) + 0xA282EAD8u; }

static inline int64_t varint(uint64_t value, uint8_t* out) {
    int64_t n = 0;
    while (value >= 0x80) { out[n++] = static_cast<uint8_t>(value | 0x80); value >>= 7; }
    out[n++] = static_cast<uint8_t>(value);
    return n;
}

// R TFRecords into out, each the Event {wall_time = 1: double, step = 2: varint, summary = 5: the
// template with row r of values at offsets}; size[0] = the bytes written. out holds at least
// R * (L + 48) bytes.
extern "C" void kernel(const float* values, const int64_t* offsets, const uint8_t* summary, const int64_t* steps,
                       const double* wall_time, uint8_t* out, int64_t* size, int64_t R, int64_t N, int64_t L) {
    uint8_t* at = out;
    for (int64_t r = 0; r < R; ++r) {
        uint8_t* event = at + 12;  // after the length (8 bytes) and its checksum (4)
        int64_t e = 0;
        event[e++] = 0x09;
        std::memcpy(event + e, wall_time, 8);
        e += 8;
        event[e++] = 0x10;
        e += varint(static_cast<uint64_t>(steps[r]), event + e);
        event[e++] = 0x2a;
        e += varint(static_cast<uint64_t>(L), event + e);
        std::memcpy(event + e, summary, L);
        for (int64_t i = 0; i < N; ++i) std::memcpy(event + e + offsets[i], values + r * N + i, 4);
        e += L;
        const uint64_t length = static_cast<uint64_t>(e);
        std::memcpy(at, &length, 8);  // little-endian, as the format wants (x86, ARM)
        const uint32_t length_crc = masked(crc32c(at, 8)), event_crc = masked(crc32c(event, e));
        std::memcpy(at + 8, &length_crc, 4);
        std::memcpy(event + e, &event_crc, 4);
        at = event + e + 4;
    }
    size[0] = at - out;
}
"""

_TYPES = ["const float*", "const int64_t*", "const uint8_t*", "const int64_t*", "const double*", "uint8_t*",
          "int64_t*", "int64_t", "int64_t", "int64_t"]


@functools.cache
def _kernel():
    if struct.pack("=I", 1) != struct.pack("<I", 1):  # the C++ writes the machine's byte order
        return None
    try:
        kernel, _ = cpu_kernel.build(_SOURCE, _TYPES)
    except cpu_kernel.KernelBuildError:
        return None
    return kernel


def available() -> bool:
    """Whether the C++ routine built (else :func:`event_records` returns None)."""
    return _kernel() is not None


def event_records(values: np.ndarray, offsets: np.ndarray, summary: np.ndarray, steps: np.ndarray,
                  wall_time: float) -> bytes | None:
    """The TFRecords of R events (bytes to append to an event file), or None without the C++ routine.

    values: (R, N) float32; offsets: (N,) byte offsets of the floats in ``summary`` (a serialized
    Summary, (L,) uint8); steps: (R,) int; wall_time: the events' wall time in seconds."""
    kernel = _kernel()
    if kernel is None:
        return None
    rows, count = values.shape
    length = summary.shape[0]
    out = torch.empty(rows * (length + 48), dtype=torch.uint8)
    size = torch.zeros(1, dtype=torch.int64)
    kernel(torch.from_numpy(np.ascontiguousarray(values, dtype=np.float32)),
           torch.from_numpy(np.ascontiguousarray(offsets, dtype=np.int64)),
           torch.from_numpy(np.ascontiguousarray(summary, dtype=np.uint8)),
           torch.from_numpy(np.ascontiguousarray(steps, dtype=np.int64)),
           torch.tensor([wall_time], dtype=torch.float64), out, size, rows, count, length)
    return out[: int(size.item())].numpy().tobytes()
