"""A grid of configurations in one batch: every cell of the grid on the same seeds, B = cells × seeds.

A grid maps parameters of the controller, the learning rule, the plant's perturbations or its
actuator (``controller.Ks``, ``learning.momentum``, ``perturbation.mass_scale_std``,
``actuator.effort``) to the values each
takes; its cells are their Cartesian product, first key slowest. Instead of a process, a kernel
build and a start-up per cell (a Hydra multirun), the cells run as one simulation: the components
hold the swept numbers per seed (a gain of shape (B, 1) or (B, n), a learning rate or momentum of
shape (B,), a perturbation's amount of shape (B,), from which each seed draws its plant), which the
fused kernel reads as per-seed data, and seed b of every cell sees the same reference, initial
network and random draws (the seed values are repeated per cell; its plant differs between cells
only by a swept amount). What changes structure (the controller's type, the network's architecture, a
hidden width) is not a number per seed: that stays a multirun, which a grid composes with.

Batch layout: cell c holds the seeds at ``c * num_seeds .. (c + 1) * num_seeds - 1``.

A grid too large for one job is cut into shards (:meth:`Grid.shard`: contiguous blocks of cells,
one job each); a cell's numbers do not depend on the cells beside it in the batch (each seed's
simulation is its own), so the shards' cells are the whole grid's, cell for cell, and the sweep's
summary merges them by their cell number in the whole grid.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Mapping, Sequence

import torch

from neurosmc.experiment import Slice, run_slices
from neurosmc.metrics import TrackingMetrics
from neurosmc.simulation import SimulationSettings

# the components a grid can reach, and how each holds a number per seed: the controllers' gains
# and λ and the actuator's and sensor's amounts as (B, 1) (a list of n numbers as (B, n)), the
# learning rules' numbers and the plant's perturbation amounts as (B,)
PER_SEED_DIMS = {"controller": 2, "learning": 1, "perturbation": 1, "actuator": 2, "sensor": 2, "disturbance": 2}
# what a grid cannot put per seed: the time of the payload step (the kernel changes the arm at one sample)
NOT_PER_SEED = {"perturbation.payload_step_time": "the payload step's time is one sample for the whole batch",
                **{f"disturbance.{key}": f"the disturbance's {key} is one for the whole batch"
                   for key in ("step_time", "impulse_time", "sine_frequency", "sine_random_phase", "noise_bandwidth")}}


@dataclasses.dataclass(frozen=True)
class Grid:
    """``keys`` (``group.parameter``) and ``cells``: one value per key each (a number, or for a
    controller gain a list of one per joint); a shard's ``first`` is the number of its first cell in
    the whole grid (``shard``: its index and the shard count; 0 and 1 for a whole grid)."""

    keys: tuple[str, ...]
    cells: tuple[tuple, ...]
    first: int = 0
    shard_of: tuple[int, int] = (0, 1)

    @staticmethod
    def of(spec: Mapping[str, Sequence]) -> Grid:
        """The grid of ``{key: [values]}``; a clear ``ValueError`` for a key outside
        :data:`PER_SEED_DIMS`'s groups or a value that is not a number (or list of numbers)."""
        keys, axes = [], []
        for key, values in spec.items():
            group, _, parameter = str(key).partition(".")
            if group not in PER_SEED_DIMS or not parameter or "." in parameter:
                raise ValueError(f"grid key {key!r}: a grid sweeps numbers a component holds per seed, "
                                 f"{', '.join(f'{g}.<parameter>' for g in PER_SEED_DIMS)}; sweep anything else "
                                 "(a controller type, a network size) with --multirun")
            if key in NOT_PER_SEED:
                raise ValueError(f"grid key {key!r}: {NOT_PER_SEED[key]}; sweep it with --multirun")
            if isinstance(values, str | bytes) or not isinstance(values, Sequence) or len(values) == 0:
                raise ValueError(f"grid key {key!r} needs a non-empty list of values, got {values!r}")
            for value in values:
                _check_number(key, value, allow_list=group in ("controller", "actuator", "sensor", "disturbance"))
                if group == "perturbation" and value < 0:
                    raise ValueError(f"grid key {key!r}: a perturbation's amount is non-negative, got {value!r}")
            keys.append(str(key))
            axes.append(tuple(values))
        if not keys:
            raise ValueError("the grid is empty: give it at least one key and its values")
        return Grid(tuple(keys), tuple(itertools.product(*axes)))

    def __len__(self) -> int:
        return len(self.cells)

    def shard(self, index: int, count: int) -> Grid:
        """Shard ``index`` of ``count``: a contiguous block of cells, the blocks as even as they can be
        (the first ``len % count`` one cell longer); a clear ``ValueError`` for a count outside
        1 .. len(self) or an index outside 0 .. count - 1."""
        if self.shard_of != (0, 1):
            raise ValueError("this grid is a shard already")
        if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= len(self):
            raise ValueError(f"grid_shards={count!r}: the grid's {len(self)} cells are cut into 1 to {len(self)} "
                             "shards")
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < count:
            raise ValueError(f"grid_shard={index!r}: the shard this job runs, 0 to {count - 1} "
                             f"(--multirun grid_shard='range({count})')")
        size, extra = divmod(len(self), count)
        start = index * size + min(index, extra)
        stop = start + size + (index < extra)
        return Grid(self.keys, self.cells[start:stop], first=start, shard_of=(index, count))

    def label(self, cell: int) -> dict[str, object]:
        """Cell ``cell``'s values by key (``cell``: its place in this grid or shard)."""
        return dict(zip(self.keys, self.cells[cell], strict=True))

    def cell_of_seeds(self, num_seeds: int) -> list[int]:
        """The cell of each seed of the batch, numbered as in the whole grid: (B,) as a list."""
        return [self.first + c for c in range(len(self)) for _ in range(num_seeds)]

    def arguments(self, group: str, num_seeds: int, n_joints: int) -> dict[str, torch.Tensor]:
        """The constructor arguments of ``group``'s component that the grid sets, each a float64
        tensor of one value per seed of the batch ((B, 1) or (B, n) for the controller, (B,) for the
        learning rule)."""
        out = {}
        for i, key in enumerate(self.keys):
            if not key.startswith(group + "."):
                continue
            rows = []
            for cell in self.cells:
                value = torch.as_tensor(cell[i], dtype=torch.float64).reshape(-1)
                if PER_SEED_DIMS[group] == 1:
                    value = value.reshape(())
                elif value.numel() not in (1, n_joints):
                    raise ValueError(f"grid key {key!r}: {value.numel()} values in one cell, the arm has "
                                     f"{n_joints} joints")
                rows.append(value)
            width = max(r.numel() for r in rows)
            stacked = torch.stack([r.expand(width) if r.dim() else r for r in rows])  # (cells, ...)
            out[key.partition(".")[2]] = stacked.repeat_interleave(num_seeds, 0)
        return out

    def parameters(self, group: str) -> list[str]:
        """The parameters of ``group`` the grid sweeps."""
        return [key.partition(".")[2] for key in self.keys if key.startswith(group + ".")]


def _check_number(key: str, value, allow_list: bool) -> None:
    items = value if allow_list and isinstance(value, Sequence) and not isinstance(value, str | bytes) else [value]
    for item in items:
        if isinstance(item, bool) or not isinstance(item, int | float) or not math.isfinite(item):
            raise ValueError(f"grid key {key!r}: every value must be a finite number"
                             f"{' (or one per joint)' if allow_list else ''}, got {value!r}")


@dataclasses.dataclass(frozen=True)
class GridOutput:
    """One metrics document per cell (as :func:`~neurosmc.experiment.run_configuration` writes one
    run's), the recording of the first seed of the first cell, and the joint run's result."""

    cells: list[dict]
    recording: dict
    result: object


def run_grid(
    plant_for: Callable[[Sequence[int]], object],
    reference,
    controller,
    settings: SimulationSettings,
    q0,
    seeds: Sequence[int],
    grid: Grid,
    network_factory=None,
    learning=None,
    record_every: int = 1,
    observers: Sequence = (),
    progress: Callable[[int, int], None] | None = None,
    metrics: TrackingMetrics | None = None,
    stop: Callable[[], bool] | None = None,
) -> GridOutput:
    """Every cell of ``grid`` over ``seeds`` in one batched simulation of len(grid) × len(seeds).

    ``controller`` and ``learning`` hold the grid's numbers per seed already (built from
    :meth:`Grid.arguments`); ``plant_for(seed_values)`` builds the plant of a list of seed values (it
    gets every cell's seeds, so seed b sees the same plant in each). Each cell's metrics are those
    of its seeds alone (the wall time is the joint run's)."""
    seeds = tuple(seeds)
    slices = [Slice(f"cell{c}", seeds, record=(0,) if c == 0 else (), values=grid.label(c)) for c in range(len(grid))]
    outputs, result = run_slices(plant_for, reference, controller, settings, q0, slices, network_factory, learning,
                                 record_every, observers, progress, metrics, stop)
    return GridOutput([out.metrics for out in outputs], outputs[0].recording, result)
