"""The kernel's data: every per-seed number it reads or keeps, as rows of (B,) values.

Four tables, each named by the array the generated code reads it by:

- ``S`` (state) and ``P`` (data: parameters, gains, per-seed constants) hold small blocks as rows
  of a (R, padded) tensor; a seed group loads its rows into registers (or L1) at the start of a
  call and stores the state back at its end;
- ``L`` (large state: a network's weights and the rule's memory above the unroll limit) and ``Q``
  (large data) hold each seed group's rows contiguous, (groups, R, W), which the array form's
  loops index in place.

Shapes: a block's values are (B, ...) when per seed; packed tables pad the seeds to a multiple of
the vector width W, the padding repeating the last seed.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from neurosmc.codegen import arrays
from neurosmc.codegen.symbolic import Function


def aligned_empty(shape: tuple[int, ...], dtype: torch.dtype, alignment: int = 64) -> torch.Tensor:
    """An uninitialised tensor whose data starts at a multiple of ``alignment`` bytes (whole
    vectors need their vector's alignment; rows of a multiple of the vector width keep it)."""
    size = torch.empty((), dtype=dtype).element_size()
    flat = torch.empty(math.prod(shape) + alignment // size, dtype=dtype)
    offset = (-flat.data_ptr() % alignment) // size
    return flat[offset: offset + math.prod(shape)].view(shape)


def array_of(values, shape) -> np.ndarray:
    """An object array of ``shape`` holding ``values`` (symbolic values or numbers) in order."""
    out = np.empty(math.prod(shape), dtype=object)
    for i, v in enumerate(values):
        out[i] = v
    return out.reshape(shape)


class Table:
    """Named blocks of rows of (B,) values, packed into one (R, padded) tensor, or with
    ``grouped`` into (groups, R, W): each seed group's rows contiguous, as the array form's loops
    read a large block (``array``: the name the generated code reads it by)."""

    def __init__(self, array: str, grouped: bool = False):
        self.array, self.grouped = array, grouped
        self.rows: list[torch.Tensor] = []
        self.blocks: dict[str, tuple[int, tuple[int, ...]]] = {}  # name -> (first row, per-seed shape)

    def add(self, name: str, values: torch.Tensor, batch: int, per_seed: bool = True) -> int:
        """Rows for ``values``: (B, ...) per seed, or any shape shared by every seed (each entry
        a row of B equal values). Returns the first row."""
        values = values.detach()
        shape = tuple(values.shape[1:]) if per_seed else tuple(values.shape)
        flat = values.reshape(batch, -1) if per_seed else values.reshape(1, -1).expand(batch, -1)
        first = len(self.rows)
        self.blocks[name] = (first, shape)
        self.rows.extend(flat.t().unbind(0))
        return first

    def packed(self, batch: int, padded: int, dtype: torch.dtype, width: int) -> torch.Tensor:
        if not self.rows:
            return aligned_empty((padded // width, 1, width) if self.grouped else (1, padded), dtype).zero_()
        table = torch.stack([r.to(dtype) for r in self.rows])
        if padded > batch:  # the padding repeats the last seed: finite, harmless work
            table = torch.cat([table, table[:, -1:].expand(-1, padded - batch)], 1)
        if not self.grouped:
            return table.contiguous()
        grouped = table.reshape(len(self.rows), padded // width, width).transpose(0, 1)
        out = aligned_empty(tuple(grouped.shape), dtype)  # whole vectors: V loads need their alignment
        out.copy_(grouped)
        return out

    def read(self, table: torch.Tensor, name: str, batch: int) -> torch.Tensor:
        """(B, ...) copy of block ``name`` of the packed ``table``."""
        first, shape = self.blocks[name]
        size = math.prod(shape)
        if self.grouped:
            rows = table[:, first: first + size].transpose(0, 1).reshape(size, -1)[:, :batch]
        else:
            rows = table[first: first + size, :batch]
        return rows.t().reshape(batch, *shape).clone()

    def example(self, name: str) -> torch.Tensor:
        """Block ``name``'s first seed, (1, ...)."""
        first, shape = self.blocks[name]
        return torch.stack([r[:1] for r in self.rows[first: first + math.prod(shape)]], 1).reshape(1, *shape)

    def symbolic(self, f: Function, name: str, shape: tuple[int, ...]) -> np.ndarray | arrays.View:
        """Block ``name`` as ``f`` reads it, in ``shape``: elements ``<array>[row]`` (rows), or a
        view of the group's array (grouped)."""
        first, block_shape = self.blocks[name]
        size = math.prod(block_shape)
        if self.grouped:
            return arrays.View(arrays.Buffer(f, self.array, first, size), shape)
        return array_of([f.argument(self.array, first + i) for i in range(size)], shape)


class KernelTables:
    """The four tables of a kernel, a block in the small or the large ones by its size against
    the unroll limit.

    Data (tensors the components hold) is added while the code is generated, when the lowering
    first reads a tensor (:meth:`data`); state before (:meth:`add_state`)."""

    def __init__(self, batch: int, unroll_limit: int):
        self.batch, self.unroll_limit = batch, unroll_limit
        self.params, self.state = Table("P"), Table("S")
        self.large_params, self.large_state = Table("Q", grouped=True), Table("L", grouped=True)
        self._data_names: dict[tuple[int, bool], str] = {}  # (id of a data tensor, large) -> its block
        self._kept: list[torch.Tensor] = []  # keeps id() unique while the tables are built

    def large(self, values: torch.Tensor, per_seed: bool) -> bool:
        """Whether a block of these values (B first when per seed) is held as an array."""
        return math.prod(values.shape[1:] if per_seed else values.shape) > self.unroll_limit

    def add_state(self, name: str, values: torch.Tensor, large: bool = False) -> None:
        (self.large_state if large else self.state).add(name, values, self.batch)

    def state_table(self, name: str) -> Table:
        return self.large_state if name in self.large_state.blocks else self.state

    def state_symbolic(self, f: Function, name: str) -> np.ndarray | arrays.View:
        """State block ``name`` as ``f`` reads it: (1, ...) one seed's shape."""
        table = self.state_table(name)
        return table.symbolic(f, name, (1, *table.blocks[name][1]))

    def data(self, f: Function, tensor: torch.Tensor, per_seed: bool, large_ok: bool) -> np.ndarray | arrays.View:
        """A tensor as rows of the data tables, read in ``f``: per seed (B first; the array has
        the one-seed shape) or shared (the same value for every seed); in the large table when it
        passes the unroll limit and ``f`` may read it (``large_ok``: the sample's own function)."""
        large = large_ok and self.large(tensor, per_seed)
        key = (id(tensor), large)
        table = self.large_params if large else self.params
        if key not in self._data_names:
            self._kept.append(tensor)
            values = tensor.to(torch.float64) if tensor.dtype == torch.bool else tensor
            name = f"data{len(self._data_names)}"
            table.add(name, values, self.batch, per_seed)
            self._data_names[key] = name
        shape = (1, *tensor.shape[1:]) if per_seed else tuple(tensor.shape)
        return table.symbolic(f, self._data_names[key], shape)

    def rows(self) -> dict[str, int]:
        """Rows of each table by its array's name (at least 1: an empty table is one row)."""
        return {t.array: max(1, len(t.rows)) for t in (self.state, self.params, self.large_state, self.large_params)}

    def packed(self, padded: int, dtype: torch.dtype, width: int) -> dict[str, torch.Tensor]:
        """Every table packed, by its array's name."""
        return {t.array: t.packed(self.batch, padded, dtype, width)
                for t in (self.state, self.params, self.large_state, self.large_params)}

    def read_state(self, packed: dict[str, torch.Tensor], name: str) -> torch.Tensor:
        """(B, ...) copy of state block ``name`` from the packed tables."""
        table = self.state_table(name)
        return table.read(packed[table.array], name, self.batch)
