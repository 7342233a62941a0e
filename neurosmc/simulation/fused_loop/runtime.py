"""Stage 5: running the built kernel over the run, and handing the taps their records.

A call runs the whole run, or about :data:`REPORT_SECONDS` between progress reports, and costs
about a microsecond; the taps' buffers are reused across calls (records are views of them during
the hand-over), and a call runs fewer samples where its records would pass :data:`RECORD_BYTES`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import torch

from neurosmc.codegen.cpu_kernel import available_cores
from neurosmc.simulation import observers as obs
from neurosmc.simulation.fused_loop.spec import LoopSpec
from neurosmc.simulation.fused_loop.tables import aligned_empty

RECORD_BYTES = 64 << 20  # the tap buffers of one call, at most (a call then runs fewer samples)
REPORT_SECONDS = 0.25  # with a progress callback: about how long a call runs between reports


@dataclasses.dataclass
class TapPlan:
    observer: object
    tap: obs.Tap
    fields: list[tuple[str, int]]  # per-seed fields recorded, with their sizes per seed
    groups: list[int]  # the seed groups whose lanes are stored
    slots: torch.Tensor  # (groups,) long: where each group's lanes go, or −1
    derived: list[tuple[str, int]] = dataclasses.field(default_factory=list)  # the tap's derive: (name, size)

    @property
    def rows(self) -> int:
        """Rows of one recorded sample: the derived quantities, then the fields."""
        return max(1, sum(size for _, size in self.derived + self.fields))


def plan_tap(spec: LoopSpec, observer, tap: obs.Tap) -> TapPlan:
    """What a tap (or an ``on_sample`` observer, every field of every seed) records, and where."""
    sizes = {name: field.per_seed(spec.n) for name, field in spec.fields().items()}
    fields = [(f, sizes[f]) for f in tap.fields if f in sizes]
    if obs.STATE_FIELD in tap.fields:  # every component's state, a field per block
        fields += [(f"{obs.STATE_FIELD}.{name}", max(1, math.prod(shape))) for name, shape in spec.state_shapes]
    seeds = range(spec.batch) if tap.seeds is None else tap.seeds
    bad = [s for s in seeds if not 0 <= s < spec.batch]
    if bad:
        raise ValueError(f"an observer taps seeds {bad} of a {spec.batch}-seed run")
    groups = sorted({s // spec.width for s in seeds})
    slots = torch.full((spec.padded // spec.width,), -1, dtype=torch.long)
    slots[groups] = torch.arange(len(groups))
    return TapPlan(observer, tap, fields, groups, slots)


class KernelRun:
    """The built kernel with its packed tables (``tables``: by array name), the thread scratch
    of ``scratch`` vectors per thread, and the reference as rows of (q_d, q̇_d, q̈_d[, p_d])."""

    def __init__(self, spec: LoopSpec, kernel: Callable, tables: dict[str, torch.Tensor], scratch: int,
                 taps: list[TapPlan]):
        self.spec, self.kernel, self.tables, self.taps = spec, kernel, tables, taps
        self._scratch_vectors = max(1, scratch)
        self.scratch = self._scratch_for(available_cores())
        reference = spec.reference
        parts = [reference.q, reference.qd, reference.qdd] + ([reference.position] if spec.cartesian else [])
        self.reference = torch.cat(parts, 1).to(spec.dtype).contiguous()

    def _scratch_for(self, threads: int) -> torch.Tensor:
        """Scratch space for ``threads`` threads (each its own ``T``, found by its thread number)."""
        return aligned_empty((threads, self._scratch_vectors, self.spec.width), self.spec.dtype)

    def threads(self) -> int:
        """The cores this process may use, but at least 8 vectors of seeds per thread."""
        groups = self.spec.padded // self.spec.width
        return max(1, min(available_cores(), groups // 8))

    def _most_samples_per_call(self) -> int | None:
        """The samples one call may run before the taps' buffers pass :data:`RECORD_BYTES` (and
        the sensor's noise block, as much again)."""
        spec = self.spec
        size = self.tables["S"].element_size()
        per_sample = sum(p.rows * len(p.groups) * spec.width / p.tap.every for p in self.taps)
        most = None if not per_sample else max(1, int(RECORD_BYTES / (per_sample * size)))
        if spec.noisy:
            channels = sum(count for _, count in spec.noise_channels().values())
            noise = max(1, int(RECORD_BYTES / (channels * spec.padded * size)))
            most = noise if most is None else min(most, noise)
        return most

    def run(self, progress: Callable[[int, int], None] | None = None, threads: int | None = None,
            stop: Callable[[], bool] | None = None) -> int:
        """Advance every seed over the run, handing the taps their records after each call; returns
        the samples run (all of them unless ``stop()`` said True after a call).

        Without ``progress`` and ``stop`` the run is one call (or as few as the taps' buffers allow).
        With either, the first call runs one sample and the next ones are sized to last about
        :data:`REPORT_SECONDS` each, ``progress(k, total)`` and ``stop()`` after each: a call re-reads
        every seed's state and weights, which costs as much as several samples, so calls are not made
        per report of a fixed number of samples. The numbers do not depend on how the run is cut
        (tested)."""
        spec = self.spec
        threads = threads if threads is not None else self.threads()
        if threads > self.scratch.shape[0]:  # more threads than cores asked for (sim.num_threads): each its own T
            self.scratch = self._scratch_for(threads)
        total, most = spec.settings.num_samples, self._most_samples_per_call()
        longest = min(total, most or total)
        # one buffer per tap for the whole run, as many rows as the longest call records: reused, so
        # that no call pays for fresh pages (records are views of it, valid during the hand-over)
        buffers = [aligned_empty((-(-longest // plan.tap.every) + 1, plan.rows, len(plan.groups) * spec.width),
                                 spec.dtype) for plan in self.taps]
        # the noise of the longest call, written again each call (no fresh pages per call)
        noise = aligned_empty((spec.padded * longest * sum(c for _, c in spec.noise_channels().values()),),
                              torch.float64) if spec.noisy else None
        paced = progress is not None or stop is not None
        first, count = 0, 1 if paced else total
        t = self.tables
        while first < total:
            count = min(count, total - first, longest)
            arguments = [t["S"], t["P"], t["L"], t["Q"], self.scratch, self.reference]
            if spec.noisy:
                arguments.append(self._noise_block(first, count, noise))
            arguments += [spec.padded, first, count, threads]
            for plan, buffer in zip(self.taps, buffers, strict=True):
                arguments += [buffer, plan.tap.every, plan.slots, len(plan.groups) * spec.width]
            start = time.perf_counter()
            self.kernel(*arguments)
            elapsed = time.perf_counter() - start
            for plan, buffer in zip(self.taps, buffers, strict=True):
                self._hand_over(plan, buffer, first, count)
            first += count
            if progress is not None:
                progress(first, total)
            if paced:
                count = max(1, min(4 * count, int(count * REPORT_SECONDS / max(elapsed, 1e-9))))
            if stop is not None and first < total and stop():
                break
        return first

    def _noise_block(self, first: int, count: int, buffer: torch.Tensor) -> torch.Tensor:
        """The plant's noise of samples first .. first + count − 1, written into (a view of) ``buffer``
        as the kernel reads it: (G, count, channels, W), a group of W lanes' samples contiguous (so a
        lane group's run reads one stream, not a row of every sample), the padding repeating the last
        seed."""
        spec = self.spec
        groups = spec.padded // spec.width
        channels = sum(count for _, count in spec.noise_channels().values())
        block = buffer[: groups * count * channels * spec.width].view(groups, count, channels, spec.width)
        spec.plant.noise_block(first, count, out=block)
        return block if spec.dtype == torch.float64 else block.to(spec.dtype)

    def _hand_over(self, plan: TapPlan, buffer: torch.Tensor, first: int, count: int) -> None:
        spec = self.spec
        every = plan.tap.every
        start = -(-first // every) * every  # the first multiple of every from first on
        if start >= first + count:
            return
        index = torch.arange(start, first + count, every)
        if plan.tap.seeds is None:  # every seed: the buffer's lanes are the seeds (and the padding)
            table = buffer[: index.numel(), :, : spec.batch]  # (R, fields, S)
        else:
            position = {g: i for i, g in enumerate(plan.groups)}
            columns = torch.tensor([position[s // spec.width] * spec.width + s % spec.width for s in plan.tap.seeds])
            table = buffer[: index.numel()].index_select(2, columns)  # (R, fields, S)
        records = {"index": index, "time": index.to(torch.float64) * spec.settings.dt}
        row = sum(size for _, size in plan.derived)
        if plan.derived:
            records["derived"], records["columns"] = table[:, :row], list(plan.derived)  # (R, C, S)
        for name, size in plan.fields:
            value = table[:, row: row + size].transpose(1, 2)  # (R, S, size)
            row += size
            if name.startswith(f"{obs.STATE_FIELD}."):  # a component's state: its own per-seed shape
                records[name] = value.reshape(*value.shape[:2], *dict(spec.state_shapes)[name.partition(".")[2]])
                continue
            field = obs.FIELDS[name]
            records[name] = value[..., 0] > 0.5 if field.boolean else value[..., 0] if field.size == 0 else value
        shared = {"q_d": spec.reference.q, "qd_d": spec.reference.qd, "position_d": spec.reference.position}
        for name, source in shared.items():
            if name in plan.tap.fields and source is not None:
                records[name] = source.index_select(0, index).to(spec.dtype)
        if obs.kind(plan.observer) == "tap":
            plan.observer.on_records(records)  # views of the reused buffer: the observer copies what it keeps
        else:  # Samples of their own, as the eager loop's: an observer may keep them
            for sample in obs.samples_from_records({k: v.clone() for k, v in records.items()}):
                plan.observer.on_sample(sample)
