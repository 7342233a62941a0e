"""The fused closed loop: every control sample of every seed in one generated C++ loop.

Nothing here re-derives an equation. The kernel is composed from the same code the eager loop
runs, captured for one seed (:mod:`neurosmc.codegen.capture`) and lowered onto SIMD lanes
(:mod:`neurosmc.codegen.lowering`):

- steps 1–4 of a sample, :func:`~neurosmc.simulation.control_sample.control_sample`: the errors,
  the network's forward pass and its VJP as torch autograd computes it, the controller, the
  learning rule's update (and its norms, only where an observer records them);
- the plant's friction (its module's own torch code) and the entry-by-entry dynamics of
  :mod:`neurosmc.robot.unrolled` (run directly on symbolic values), integrated by the same
  ``rk4_step``; the end effector from the same unrolled kinematics;
- step 7, :func:`~neurosmc.simulation.control_sample.advance` (divergence);
- the accumulating observers' ``accumulate`` (the metrics), whose state lives in the kernel;
- the tap observers' records, written at their cadence into buffers handed over in blocks.

A seed group (one SIMD vector of seeds) keeps its state, weights and constants in registers or
L1 for as many samples as a call runs; a call runs the whole run, or about a quarter of a second
between progress reports, and costs about a microsecond. Tensors the components hold are run-time data (rows of
the kernel's parameter table): the per-seed ones (a network's buffers, per-seed friction or
learning rates, payloads) and the shared ones (gains, λ, the learning rate), so a sweep over them
builds one kernel. Python numbers in the code are compiled in.

Shapes: q, qd: (B, n) at the public methods; tables: (R, padded) inside, padded a multiple of the
vector width (the padding repeats the last seed).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import time
from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import nn

from neurosmc.codegen import arrays, cpu_kernel
from neurosmc.codegen.capture import Captured, capture, one_seed
from neurosmc.codegen.lowering import Lowering, UnsupportedOperation, as_array, as_number, unknown_operations
from neurosmc.codegen.symbolic import Function, Lanes, helpers_source
from neurosmc.robot import unrolled
from neurosmc.simulation import observers as obs
from neurosmc.simulation import stability
from neurosmc.simulation.control_sample import advance, control_sample, network_forward, prefixed
from neurosmc.simulation.integrators import INTEGRATORS, integrate
from neurosmc.simulation.plant import Plant
from neurosmc.simulation.settings import SimulationSettings
from neurosmc.trajectories import JointReference

CTYPES = {torch.float64: "double", torch.float32: "float"}
RECORD_BYTES = 64 << 20  # the tap buffers of one call, at most (a call then runs fewer samples)
REPORT_SECONDS = 0.25  # with a progress callback: about how long a call runs between reports


# A tap's record goes to memory past the caches (a streaming store, where the instruction set has
# one): the records of a call are megabytes written once and read after the call, and ordinary
# stores would first read every line they write, and evict the seeds' state.
_RECORD_SOURCE = r"""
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


class NotFusable(Exception):
    """These components cannot run in the fused kernel; the message says which part and why."""


def unsupported(plant: Plant) -> str | None:
    """Why the fused loop cannot run this plant on this machine at all (None when it may: whether
    the components' code lowers is known only when it is captured)."""
    robot = plant.robot
    if robot.device.type != "cpu":
        return (f"the fused kernel runs on the CPU (the device is {robot.device}; sim.fuse=false compiles the "
                "plant alone there)")
    if robot.dtype not in CTYPES:
        return f"the fused kernel runs in float64 or float32 (the robot is {robot.dtype})"
    for method in ("acceleration", "end_effector_position"):
        if getattr(type(plant), method) is not getattr(Plant, method):
            return (f"{type(plant).__name__} overrides Plant.{method}, and the fused kernel runs Plant's own "
                    "dynamics")
    return None


@functools.cache
def vector_width(ctype: str) -> int:
    """Seeds per SIMD vector of the generated code on this machine (8 doubles with AVX-512)."""
    source = f'extern "C" void kernel(int64_t* out) {{ out[0] = at::vec::Vectorized<{ctype}>::size(); }}\n'
    kernel, _ = cpu_kernel.build(source, ["int64_t*"])
    out = torch.zeros(1, dtype=torch.int64)
    kernel(out)
    return int(out.item())


class _Table:
    """Named blocks of rows of (B,) values, packed into one (R, padded) tensor, or with
    ``grouped`` into (groups, R, W): each seed group's rows contiguous, as the array form's loops
    read a large block (``array``: the name the generated code reads it by)."""

    def __init__(self, array: str, grouped: bool = False):
        self.array, self.grouped = array, grouped
        self.rows: list[torch.Tensor | None] = []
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

    def packed(self, batch: int, padded: int, dtype, width: int) -> torch.Tensor:
        if not self.rows:
            return _aligned_empty((padded // width, 1, width) if self.grouped else (1, padded), dtype).zero_()
        table = torch.stack([r.to(dtype) for r in self.rows])
        if padded > batch:  # the padding repeats the last seed: finite, harmless work
            table = torch.cat([table, table[:, -1:].expand(-1, padded - batch)], 1)
        if not self.grouped:
            return table.contiguous()
        grouped = table.reshape(len(self.rows), padded // width, width).transpose(0, 1)
        out = _aligned_empty(tuple(grouped.shape), dtype)  # whole vectors: V loads need their alignment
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

    def symbolic(self, f: Function, name: str, shape: tuple[int, ...]) -> np.ndarray | arrays.View:
        """Block ``name`` as ``f`` reads it, in ``shape``: elements ``<array>[row]`` (rows), or a
        view of the group's array (grouped)."""
        first, block_shape = self.blocks[name]
        size = math.prod(block_shape)
        if self.grouped:
            return arrays.View(arrays.Buffer(f, self.array, first, size), shape)
        return _array([f.argument(self.array, first + i) for i in range(size)], shape)


class _Values:
    """Values of the generated sample by name, made on first use: in the scope they are first
    used in (a recorded sample's branch), and forgotten when it closes."""

    def __init__(self, f: Function):
        self.f, self.makers, self.made = f, {}, {}

    def define(self, names: tuple[str, ...], maker: Callable[[], dict[str, np.ndarray]]) -> None:
        """``maker()`` gives every one of ``names`` at once (made when the first is asked for)."""
        for name in names:
            self.makers[name] = (names, maker)

    def set(self, name: str, value) -> None:
        self.makers[name] = None
        self.made[name] = as_array(value)

    def __contains__(self, name: str) -> bool:
        return name in self.makers

    def get(self, name: str) -> np.ndarray:
        if name not in self.made:
            names, maker = self.makers[name]
            made = maker()
            for key in names:
                self.made[key] = as_array(made[key])
        return self.made[name]

    @contextlib.contextmanager
    def scope(self):
        saved = dict(self.made)
        self.f.open_scope()
        try:
            yield
        finally:
            self.f.close_scope()
            self.made = saved


def _aligned_empty(shape: tuple[int, ...], dtype: torch.dtype, alignment: int = 64) -> torch.Tensor:
    """An uninitialised tensor whose data starts at a multiple of ``alignment`` bytes (streaming
    stores of whole vectors need their vector's alignment; rows of a multiple of the vector width
    keep it)."""
    size = torch.empty((), dtype=dtype).element_size()
    flat = torch.empty(math.prod(shape) + alignment // size, dtype=dtype)
    offset = (-flat.data_ptr() % alignment) // size
    return flat[offset: offset + math.prod(shape)].view(shape)


def _lanes(array: np.ndarray) -> Lanes:
    return Lanes(array.reshape(-1).tolist())


def _array(values, shape) -> np.ndarray:
    out = np.empty(math.prod(shape), dtype=object)
    for i, v in enumerate(values):
        out[i] = v
    return out.reshape(shape)


@dataclasses.dataclass
class _TapPlan:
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


class FusedClosedLoop:
    """The closed loop of :func:`neurosmc.simulation.simulate` as one generated kernel.

    Args:
        plant, reference, controller, settings: as for ``simulate``.
        q, qd: (B, n) initial state.
        network: the compensator the controller uses, or None.
        learning: its rule, or None for a fixed network.
        observers: the run's observers (already started).
        constants_as_data: tensor constants of the components' code (gains, ...) as run-time data
            (default); False compiles them in, one kernel per value (for measuring what data costs).
        unroll_limit: the components' tensors of more elements than this per seed (a network's
            weights, say) are held as arrays and computed in loops; smaller ones element by
            element (default :data:`~neurosmc.codegen.arrays.UNROLL_LIMIT`).

    Raises :class:`NotFusable` (naming the component, and the operation when one is to blame) when
    some code cannot be captured or lowered, :class:`~neurosmc.codegen.cpu_kernel.KernelBuildError`
    when the kernel does not build, ``ValueError`` for shapes the eager loop refuses too.
    ``build_time_s``: seconds spent capturing, generating and compiling (a fraction of a second
    when the kernel is in the on-disk cache); ``kernel``: ``built`` or ``cached``; ``source``: the
    generated C++.
    """

    def __init__(self, plant: Plant, reference: JointReference, controller, settings: SimulationSettings,
                 q: torch.Tensor, qd: torch.Tensor, network: nn.Module | None = None, learning=None,
                 observers: Sequence = (), constants_as_data: bool = True, unroll_limit: int | None = None):
        start = time.perf_counter()
        reason = unsupported(plant)
        if reason is not None:
            raise NotFusable(reason)
        self.plant, self.controller, self.settings = plant, controller, settings
        self.network, self.learning = network, learning
        self.batch, self.n = q.shape
        self.dtype = plant.robot.dtype
        self.ctype = CTYPES[self.dtype]
        self.width = vector_width(self.ctype)
        self.padded = math.ceil(self.batch / self.width) * self.width
        self.num_samples = settings.num_samples
        self.reference = reference
        self.constants_as_data = constants_as_data
        self.unroll_limit = arrays.UNROLL_LIMIT if unroll_limit is None else int(unroll_limit)
        self._check_shapes()
        self._stability_gains = stability.controller_gains(controller, self.n, self.dtype, "cpu")
        self._noisy = plant.sensor is not None  # the kernel then reads a block of the sensor's noise per call
        if self._noisy:
            plant.sensor.block(0, 1)  # its routine built (or loaded) now, in the set-up time
        self.params = {} if network is None else {k: p.detach().clone() for k, p in network.named_parameters()}
        self.memory = {} if learning is None else learning.initial_memory(self.params)
        self.accumulators = [o for o in observers if obs.kind(o) == "accumulator"]
        plans = [self._plan(o, o.tap() if obs.kind(o) == "tap" else obs.every_field())
                 for o in observers if obs.kind(o) != "accumulator"]
        self._plans = [p for p in plans if p.groups]  # a tap of no seed records nothing
        # small blocks as rows (registers of the seed group), large ones grouped (arrays, loops)
        self._params, self._state = _Table("P"), _Table("S")
        self._large_params, self._large_state = _Table("Q", grouped=True), _Table("L", grouped=True)
        self._body: Function | None = None  # the sample's function, the one that reads large blocks
        self._initial_state(q, qd)
        self._row_of: dict[int, int] = {}  # id of a data tensor -> its first P row
        self._data_keep: list[torch.Tensor] = []
        self._acc_dtypes: list[dict[str, torch.dtype]] = []  # each accumulator's state: key -> dtype
        self._captures = self._capture_components()
        unknown = [f"{self._names[name]} uses {', '.join(ops)}" for name, captured in self._captures.items()
                   if (ops := unknown_operations(captured.graph))]
        if unknown:  # every operation of every component the kernel lacks, in one line
            raise NotFusable("; ".join(unknown) + ", which the fused kernel does not support")
        # the plant's q̈ (and with the metrics the end effector): one helper per arm, the changed
        # arm's (a payload step) from its sample on
        self._switch = plant.change_sample(settings.dt)
        arms = {"": plant.robot.model} if self._switch is None else {"": plant.robot.model,
                                                                     "_changed": plant.change.robot.model}
        # the metrics' stability monitors, every sample: M(q) and C(q, q̇) s from the first stage's
        # kinematics and mass matrix (a helper that returns them with q̈ and the end effector)
        self._monitors_every_sample = self._stability_gains is not None and any(
            _derives_stability(self._captures[f"acc{i}"]) for i in range(len(self.accumulators)))
        helpers = {}
        for suffix, model in arms.items():
            helpers[f"acceleration{suffix}"] = self._acceleration_function(model=model)
            if self._monitors_every_sample:
                helpers[f"acceleration_dynamics{suffix}"] = self._acceleration_function(
                    end_effector=True, model=model, dynamics=True)
            elif self.accumulators:
                helpers[f"acceleration_ee{suffix}"] = self._acceleration_function(end_effector=True, model=model)
        body = self._sample_function()
        self.source = self._source_code(helpers, body)
        types = [f"{self.ctype}*", f"const {self.ctype}*", f"{self.ctype}*", f"const {self.ctype}*", f"{self.ctype}*",
                 f"const {self.ctype}*"]
        types += [f"const {self.ctype}*"] * self._noisy + ["int64_t"] * 4
        types += [f"{self.ctype}*", "int64_t", "const int64_t*", "int64_t"] * len(self._plans)
        built: list[bool] = []
        self._kernel, _ = cpu_kernel.build(self.source, types, ["-ffp-contract=fast"], built)
        self.kernel = "built" if built[0] else "cached"
        packed = functools.partial(_Table.packed, batch=self.batch, padded=self.padded, dtype=self.dtype,
                                   width=self.width)
        self._params_table, self._state_table = packed(self._params), packed(self._state)
        self._large_params_table, self._large_state_table = packed(self._large_params), packed(self._large_state)
        self._scratch = _aligned_empty((available_cores(), max(1, body.scratch), self.width), self.dtype)
        parts = [reference.q, reference.qd, reference.qdd] + ([reference.position] if self._cartesian else [])
        self._reference = torch.cat(parts, 1).to(self.dtype).contiguous()
        self.build_time_s = time.perf_counter() - start

    # --- checks and plans -------------------------------------------------------------------------

    def _check_shapes(self) -> None:
        """One-line errors where the eager loop would raise (or the kernel silently misread)."""
        network, batch, n = self.network, self.batch, self.n
        if network is None:
            return
        for name, t in [*network.named_parameters(), *network.named_buffers()]:
            if t.dim() == 0 or t.shape[0] != batch:
                raise ValueError(f"the network's {name} has shape {tuple(t.shape)}: every parameter and buffer "
                                 f"needs the seed dimension ({batch}) first")
        u = torch.zeros(batch, self.controller.input_size(n), dtype=self.dtype)
        try:
            out = network_forward(network, dict(network.named_parameters()), u)
        except RuntimeError as exc:
            raise ValueError(f"the network does not take the controller's {u.shape[1]} inputs "
                             f"({str(exc).splitlines()[0]})") from None
        if tuple(out.shape) != (batch, n):
            raise ValueError(f"the network gives outputs of shape {tuple(out.shape)}, the loop needs ({batch}, {n})")
        rate = getattr(self.learning, "learning_rate", None)
        if isinstance(rate, torch.Tensor) and rate.dim() == 1 and rate.shape[0] != batch:
            raise ValueError(f"{rate.shape[0]} learning rates for {batch} seeds")
        if batch >= 2:
            self._check_seed_independence()

    def _check_seed_independence(self) -> None:
        """The network protocol: seed b's output depends on seed b's tensors only (the kernel
        computes each seed alone). Checked on two seeds against each alone."""
        network = self.network

        def varied(t):  # distinct values per seed, so that zero weights cannot hide a mixing
            if not t.dtype.is_floating_point:
                return t.detach()
            pattern = torch.linspace(0.5, 1.5, t[:2].numel(), dtype=t.dtype).reshape(t[:2].shape)
            return t.detach()[:2] + 0.1 * pattern

        tensors = {k: varied(t) for k, t in [*network.named_parameters(), *network.named_buffers()]}
        inputs = self.controller.input_size(self.n)
        u = torch.linspace(-1.0, 1.0, 2 * inputs, dtype=self.dtype).reshape(2, inputs)

        def forward(part):
            return torch.func.functional_call(network, {k: t[part] for k, t in tensors.items()}, (u[part],))

        together, alone = forward(slice(0, 2)), torch.cat([forward(slice(0, 1)), forward(slice(1, 2))])
        tolerance = 1000 * torch.finfo(self.dtype).eps  # a batched product may sum in another order
        if not torch.allclose(together, alone, rtol=tolerance, atol=tolerance):
            raise NotFusable(f"{type(network).__name__} mixes seeds (seed 0's output changes with seed 1's "
                             "tensors), and the fused kernel computes every seed alone")

    def _fields(self) -> dict[str, obs.Field]:
        """The record fields this run has (:data:`~neurosmc.simulation.observers.FIELDS`)."""
        has = {None: True, "network": self.network is not None,
               "learning": self.network is not None and self.learning is not None,
               "stability": self._stability_gains is not None}
        return {name: field for name, field in obs.FIELDS.items() if has[field.needs]}

    def _plan(self, observer, tap: obs.Tap) -> _TapPlan:
        sizes = {name: field.per_seed(self.n) for name, field in self._fields().items()}
        fields = [(f, sizes[f]) for f in tap.fields if f in sizes]
        seeds = range(self.batch) if tap.seeds is None else tap.seeds
        bad = [s for s in seeds if not 0 <= s < self.batch]
        if bad:
            raise ValueError(f"an observer taps seeds {bad} of a {self.batch}-seed run")
        groups = sorted({s // self.width for s in seeds})
        slots = torch.full((self.padded // self.width,), -1, dtype=torch.long)
        slots[groups] = torch.arange(len(groups))
        return _TapPlan(observer, tap, fields, groups, slots)

    # --- capture -------------------------------------------------------------------------------

    @property
    def _cartesian(self) -> bool:
        return self.reference.position is not None

    def _modules(self, **candidates) -> dict[str, object]:
        """The components a captured function uses, by the prefix their per-seed tensors are named with."""
        return {k: c for k, c in candidates.items() if c is not None}

    def _capture_components(self) -> dict[str, Captured]:
        """Every component's code captured for one seed, by the name the generated code uses."""
        n, dtype = self.n, self.dtype
        row = torch.zeros(1, n, dtype=dtype)
        active = torch.ones(1, dtype=torch.bool)
        state = {f"param.{k}": one_seed(v) for k, v in self.params.items()}
        state.update({f"memory.{k}": one_seed(v) for k, v in self.memory.items()})
        controller, network, learning = self.controller, self.network, self.learning
        parts = [getattr(c, "architecture", type(c).__name__) for c in (controller, network, learning) if c is not None]
        self._names = {"control": " / ".join(parts), "advance": "the divergence check",
                       "net_torque": type(self.plant.friction or self.plant).__name__}
        captures = {}

        def control(q, qd, q_d, qd_d, qdd_d, active, **tensors):  # steps 1-4, control_sample's own code
            out = control_sample(controller, network, learning, q, qd, q_d, qd_d, qdd_d,
                                 prefixed(tensors, "param."), prefixed(tensors, "memory."), active)
            c = out.control
            return {"e": out.e, "ed": out.ed, "tau": c.tau, "feedback": c.feedback, "switching": c.switching,
                    "surface": c.surface, "q_n": out.q_n, **{f"param.{k}": v for k, v in out.params.items()},
                    **{f"memory.{k}": v for k, v in out.memory.items()}}

        reference = {"q_d": self.reference.q[0].to(dtype), "qd_d": self.reference.qd[0].to(dtype),
                     "qdd_d": self.reference.qdd[0].to(dtype)}
        captures["control"] = self._capture(
            "control", control, {"q": self._state_example("q"), "qd": self._state_example("qd"), **reference,
                                 "active": active, **state},
            self._modules(network=network, learning=learning, controller=controller))
        if learning is not None:
            self._names["norms"] = type(learning).__name__

            def norms(**tensors):
                update, weight = learning.norms(prefixed(tensors, "param."), prefixed(tensors, "memory."))
                return {"update_norm": update, "weight_norm": weight}

            captures["norms"] = self._capture("norms", norms, state, self._modules(learning=learning))
        plant = self.plant
        if self._noisy:  # what the controller measures: the sensor's own measurement model
            self._names["measured"] = type(plant.sensor).__name__

            def measured(q, qd, noise):
                q_seen, qd_seen = plant.sensor.corrupted(q, qd, noise)
                return {"q": q_seen, "qd": qd_seen}

            captures["measured"] = self._capture("measured", measured, {
                "q": row, "qd": row, "noise": torch.zeros(1, 2 * n, dtype=dtype)}, self._modules(sensor=plant.sensor))
        captures["net_torque"] = self._capture(  # τ − f(q, q̇), the plant's own code
            "net_torque", lambda q, qd, tau: {"tau": plant.net_torque(q, qd, tau)}, {"q": row, "qd": row, "tau": row},
            self._modules(friction=plant.friction))
        limit = self.settings.divergence_velocity

        def step(q, qd, q_next, qd_next, active, diverged_at, k, **tensors):  # step 7, advance's own code
            q, qd, active, diverged_at, kept = advance(q, qd, q_next, qd_next, active, diverged_at, k, limit,
                                                       prefixed(tensors, "old."), prefixed(tensors, "new."))
            return {"q": q, "qd": qd, "active": active, "diverged_at": diverged_at, **kept}

        captures["advance"] = self._capture(
            "advance", step, {"q": row, "qd": row, "q_next": row, "qd_next": row, "active": active,
                              "diverged_at": torch.full((1,), -1, dtype=torch.long), "k": torch.tensor(0),
                              **{f"old.{k}": v for k, v in state.items()}, **{f"new.{k}": v for k, v in state.items()}},
            {})
        fields = {name: torch.zeros(1, dtype=torch.bool) if field.boolean else torch.zeros(
                      1, *([] if field.size == 0 else [field.per_seed(n)]), dtype=dtype)
                  for name, field in self._fields().items()}  # one seed's example of each record field
        fields.update(q_d=reference["q_d"], qd_d=reference["qd_d"], qdd_d=reference["qdd_d"])
        if self._cartesian:
            fields["position_d"] = torch.zeros(3, dtype=dtype)
        for i, observer in enumerate(self.accumulators):
            initial = observer.initial_state(self.batch, n, dtype=torch.float64, device="cpu")
            self._names[f"acc{i}"] = type(observer).__name__

            def accumulate(observer=observer, index=None, time=None, **values):
                sample = obs.sample_from(index, time, values)
                return {f"acc.{k}": v for k, v in observer.accumulate(prefixed(values, "acc."), sample).items()}

            example = {f"acc.{k}": one_seed(v) for k, v in initial.items()}
            captures[f"acc{i}"] = self._capture(f"acc{i}", accumulate,
                                                {**example, **fields, "index": torch.tensor(0),
                                                 "time": torch.tensor(0.0)}, self._modules(observer=observer))
            for key, value in initial.items():  # each accumulator's state: a block of rows per key
                self._state_block(f"acc{i}.{key}", value)
            self._acc_dtypes.append({k: v.dtype for k, v in initial.items()})
        for t, plan in enumerate(self._plans):  # the taps' derived quantities, at their cadence
            if plan.tap.derive is not None:
                captures[f"tap{t}"] = self._capture_derive(t, plan, fields)
        return captures

    def _capture_derive(self, t: int, plan: _TapPlan, fields: dict) -> Captured:
        self._names[f"tap{t}"] = f"{type(plan.observer).__name__}'s derive"
        derive = plan.tap.derive

        def derived(index=None, time=None, **values):
            out = obs.derive_columns(derive, obs.sample_from(index, time, values))
            return {f"derived.{k}": v for k, v in out.items()}

        example = {**fields, "index": torch.tensor(0), "time": torch.tensor(0.0)}
        try:
            sizes = derived(**example)
        except Exception as exc:
            raise NotFusable(f"{self._names[f'tap{t}']}: {str(exc).splitlines()[0]}") from exc
        plan.derived = [(k.removeprefix("derived."), v.shape[1]) for k, v in sizes.items()]
        return self._capture(f"tap{t}", derived, example, self._modules(observer=plan.observer))

    def _large(self, values: torch.Tensor, per_seed: bool) -> bool:
        """Whether a block of these values (B first when per seed) is held as an array."""
        return math.prod(values.shape[1:] if per_seed else values.shape) > self.unroll_limit

    def _state_block(self, name: str, values: torch.Tensor, large: bool = False) -> None:
        (self._large_state if large else self._state).add(name, values, self.batch)

    def _state_table_of(self, name: str) -> _Table:
        return self._large_state if name in self._large_state.blocks else self._state

    def _state_example(self, name: str) -> torch.Tensor:
        table = self._state_table_of(name)
        first, shape = table.blocks[name]
        return torch.stack([r[:1] for r in table.rows[first: first + math.prod(shape)]], 1).reshape(
            1, *shape).to(self.dtype)

    def _capture(self, name: str, function, arguments, components: dict[str, object]) -> Captured:
        modules = {k: c for k, c in components.items() if isinstance(c, nn.Module)}
        try:
            return capture(function, arguments, modules, self._names[name], components, self.batch)
        except Exception as exc:  # a capture error or an error in the component's own code
            raise NotFusable(str(exc).splitlines()[0]) from exc

    # --- the generated code --------------------------------------------------------------------

    def _data(self, f: Function, tensor: torch.Tensor, per_seed: bool) -> np.ndarray:
        """A tensor as rows of the parameter table, read as P[row] in ``f``: per seed (B first; the
        array has the one-seed shape) or shared (the same value for every seed)."""
        large = f is self._body and self._large(tensor, per_seed)  # the helpers read rows only
        key = (id(tensor), large)
        table = self._large_params if large else self._params
        if key not in self._row_of:
            self._data_keep.append(tensor)  # keeps id() unique while the table is built
            values = tensor.to(torch.float64) if tensor.dtype == torch.bool else tensor
            name = f"data{len(self._row_of)}"
            table.add(name, values, self.batch, per_seed)
            self._row_of[key] = name
        shape = (1, *tensor.shape[1:]) if per_seed else tuple(tensor.shape)
        return table.symbolic(f, self._row_of[key], shape)

    def _lower(self, f: Function, name: str, resolve: Callable[[str], object]) -> dict[str, np.ndarray]:
        """The statements of the captured component ``name`` in ``f``, its inputs from ``resolve``."""
        captured = self._captures[name]
        lowering = Lowering(self._names[name], constant=(lambda t: self._data(f, t, per_seed=False))
                            if self.constants_as_data else None, unroll_limit=self.unroll_limit)
        inputs = [(lambda key=key: self._data(f, captured.per_seed[key], per_seed=True) if key in captured.per_seed
                   else resolve(key)) for key in captured.inputs]
        try:
            outputs = lowering.run(captured.graph, inputs)
        except NotFusable:
            raise
        except Exception as exc:  # UnsupportedOperation names the operation; anything else is unexpected
            message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            if not isinstance(exc, UnsupportedOperation):
                message = f"{self._names[name]} could not be lowered ({type(exc).__name__}: {message})"
            raise NotFusable(message) from exc
        return dict(zip(captured.outputs, outputs, strict=True))

    def _acceleration_function(self, end_effector: bool = False, model=None, dynamics: bool = False) -> Function:
        """q̈ from x = (q, q̇, τ): the plant's net torque (its own code: τ minus friction) and the
        unrolled forward dynamics of ``model`` (the plant's arm by default); with ``end_effector``
        the end effector at q too (out[n..n+2]), from the same kinematics. With ``dynamics``, x
        also holds the sliding surface s (x[3n..4n-1]) and out also M(q)'s lower triangle, row by
        row, and C(q, q̇) s (see :meth:`_first_stage_dynamics`)."""
        f, n = Function(self.ctype), self.n
        q, qd, tau = ([f.argument("x", j * n + i) for i in range(n)] for j in range(3))
        given = {"q": _array(q, (1, n)), "qd": _array(qd, (1, n)), "tau": _array(tau, (1, n))}
        tau = self._lower(f, "net_torque", given.__getitem__)
        net = list(tau["tau"].reshape(-1))
        if dynamics:
            s = [f.argument("x", 3 * n + i) for i in range(n)]
            accel, position, mass, coriolis_s = unrolled.forward_dynamics_mass_and_coriolis_of(
                self._model(f, model), q, qd, net, s)
            outputs = [*accel, *position, *(mass[i][j] for i in range(n) for j in range(i + 1)), *coriolis_s]
        else:
            accel, position = unrolled.forward_dynamics_and_end_effector_of(self._model(f, model), q, qd, net)
            outputs = [*accel, *position] if end_effector else accel
        for i, a in enumerate(outputs):
            f.statement(f"out[{i}] = {f.operand(a)};")
        return f

    def _first_stage_dynamics(self, out: list) -> tuple[list, list]:
        """(M(q) as n × n, C(q, q̇) s) from the outputs of the ``dynamics`` helper."""
        n = self.n
        lower = iter(out[n + 3: n + 3 + n * (n + 1) // 2])
        mass = [[None] * n for _ in range(n)]
        for i in range(n):
            for j in range(i + 1):
                mass[i][j] = mass[j][i] = next(lower)
        return mass, list(out[n + 3 + n * (n + 1) // 2:])

    def _helper(self, name: str) -> str:
        """The call target of helper ``name`` at sample k: the changed arm's from its sample on."""
        return name if self._switch is None else f"(k >= {self._switch} ? {name}_changed : {name})"

    def _model_now(self, f: Function) -> unrolled.UnrolledModel:
        """The constants of the arm in effect at sample k: with a change, each that differs a
        select of the changed arm's from its sample on."""
        before = self._model(f)
        if self._switch is None:
            return before
        after = self._model(f, self.plant.change.robot.model)
        changed = f.broadcast("k") >= float(self._switch)

        def pick(a, b):
            if isinstance(a, list | tuple):
                return type(a)(pick(x, y) for x, y in zip(a, b, strict=True))
            if isinstance(a, float) and isinstance(b, float) and a == b:
                return a
            return f.select(changed, b, a)

        return dataclasses.replace(before, **{
            field.name: pick(getattr(before, field.name), getattr(after, field.name))
            for field in dataclasses.fields(before) if field.name not in ("n", "ee_body")})

    def _model(self, f: Function, model=None) -> unrolled.UnrolledModel:
        """An arm's unrolled constants for ``f`` (the plant's arm by default): per-seed ones
        (payloads) as P rows."""
        constants = unrolled.model_constants(self.plant.robot.model if model is None else model)

        def symbolic(value):
            if isinstance(value, torch.Tensor):  # (B,): one number per seed
                return self._data(f, value, per_seed=True).reshape(-1)[0]
            if isinstance(value, list | tuple):
                return type(value)(symbolic(v) for v in value)
            return value

        return dataclasses.replace(constants, **{
            field.name: symbolic(getattr(constants, field.name)) for field in dataclasses.fields(constants)})

    def _state_array(self, f: Function, name: str) -> np.ndarray | arrays.View:
        table = self._state_table_of(name)
        return table.symbolic(f, name, (1, *table.blocks[name][1]))

    def _sample_function(self) -> Function:
        """One control sample of one seed group, reading S (state), P (data), r (the reference)."""
        f, n = Function(self.ctype), self.n
        self._body = f
        values = _Values(f)
        self._dynamics = None  # (M(q), C(q, q̇) s) once the integration's first stage has given them
        state = {name: self._state_array(f, name) for name in [*self._state.blocks, *self._large_state.blocks]}
        active = _array([state["active"].reshape(-1)[0] > 0.5], (1,))
        reference = {name: _array([f.broadcast(f"r[{j * n + i}]") for i in range(n)], (n,))
                     for j, name in enumerate(("q_d", "qd_d", "qdd_d"))}
        if self._cartesian:
            reference["position_d"] = _array([f.broadcast(f"r[{3 * n + i}]") for i in range(3)], (3,))
        k = as_array(f.broadcast("k"))
        dt = self.settings.dt
        given = {"q": state["q"], "qd": state["qd"], "active": active, **reference, "k": k,
                 "index": k, "time": as_array(f.broadcast(f"k * {dt!r}"))}
        given.update({key: value for key, value in state.items() if key.startswith(_LEARNED)})

        def resolve(key):
            if key in given:
                return given[key]
            return values.get(key)

        seen = {}  # what the controller measures: the sensor's model of the state and this sample's noise
        if self._noisy:
            noise = [f.emit(f"V::loadu(noise + ((k - first) * {2 * n} + {i}) * padded + b)") for i in range(2 * n)]
            given_noise = {"q": state["q"], "qd": state["qd"], "noise": _array(noise, (1, 2 * n))}
            seen = self._lower(f, "measured", given_noise.__getitem__)
        out = self._lower(f, "control", lambda key: seen[key] if key in seen else resolve(key))  # steps 1-4
        for key in ("e", "ed", "tau", "feedback", "switching", "surface", "q_n"):
            if key in out:
                values.set(key, out[key])
        for key in ("q", "qd", "active", "qdd_d"):
            values.set(key, given[key])
        # the plant's q̈ at the sample: from the integration's first stage after it, a call of its own before
        values.define(("qdd",), lambda: {"qdd": _array(f.call(self._helper("acceleration"), [
            *_lanes(state["q"]), *_lanes(state["qd"]), *_lanes(values.get("tau"))], n, "P"), (1, n))})
        if self._stability_gains is not None:
            values.define(stability.STABILITY_FIELDS, lambda: self._stability(f, values))
        values.define(("position",), lambda: {"position": _array(
            unrolled.end_effector_of(self._model(f), _lanes(state["q"])), (1, 3))})
        new_state = {key: value for key, value in out.items() if key.startswith(_LEARNED)}  # after the update
        if self.learning is not None:
            values.define(("update_norm", "weight_norm"), lambda: self._lower(
                f, "norms", new_state.__getitem__))
        # records at each tap's cadence, before the plant's step: what they store is then not kept
        # alive (in registers, or spilled) through the integration at every sample; a tap that
        # derives the stability quantities comes after the metrics, which compute them every sample
        late = {t for t, plan in enumerate(self._plans) if self._stability_gains is not None and self.accumulators
                and plan.tap.derive is not None and _derives_stability(self._captures[f"tap{t}"])}
        for t, plan in enumerate(self._plans):
            if t not in late:
                self._tap_code(f, values, resolve, t, plan)
        # the plant over the control period (its first stage also gives the end effector for the metrics)
        q_next, qd_next = self._integration(f, values, state)
        for i in range(len(self.accumulators)):  # the metrics, every sample
            mine = {f"acc.{key}": state[f"acc{i}.{key}"] for key in self._acc_dtypes[i]}
            result = self._lower(f, f"acc{i}", lambda key, mine=mine: mine[key] if key in mine else resolve(key))
            new_state.update({f"acc{i}.{key}": result[f"acc.{key}"] for key in self._acc_dtypes[i]})
        for t in sorted(late):  # their stability quantities are the metrics' own values
            self._tap_code(f, values, resolve, t, self._plans[t])
        moved = {"q_next": _array(q_next, (1, n)), "qd_next": _array(qd_next, (1, n)),
                 "diverged_at": state["diverged_at"].reshape(1),
                 **{f"old.{key}": given[key] for key in given if key.startswith(_LEARNED)},
                 **{f"new.{key}": value for key, value in new_state.items() if key.startswith(_LEARNED)}}
        after = self._lower(f, "advance", lambda key: moved[key] if key in moved else given[key])  # step 7
        new_state.update(after)  # the state, and the learned weights kept where a seed diverged
        staged, large = [], []  # every new value first, then the stores (a new value may read an old row)
        for name, value in new_state.items():
            if name in self._large_state.blocks:
                first, shape = self._large_state.blocks[name]
                large.append((arrays.Buffer(f, "L", first, math.prod(shape)), value))
                continue
            if isinstance(value, arrays.View):
                value = arrays.to_objects(value)
            first, _ = self._state.blocks[name]
            staged.extend((first + i, f.emit(f.operand(as_number(v)))) for i, v in enumerate(value.reshape(-1)))
        arrays.store_arrays(f, large)
        for row, value in staged:
            f.statement(f"S[{row}] = {value.name};")
        return f

    def _integration(self, f: Function, values: _Values, state: dict) -> tuple[Lanes, Lanes]:
        """The library's integrator over the control period on the lanes, τ held. When the metrics
        want the end effector every sample, the first stage's call (at the sample's state) gives it
        too, from the kinematics it computes anyway."""
        n, tau = self.n, _lanes(values.get("tau"))
        q, qd = _lanes(state["q"]), _lanes(state["qd"])
        first = [True]  # whether the next call is the first, at (q, qd): its q̈ is the sample's

        def accel(qq, qqd):
            arguments = list(qq) + list(qqd) + list(tau)
            if first[0] and all(a is b for a, b in zip([*qq, *qqd], [*q, *qd], strict=True)):
                first[0] = False
                if self._monitors_every_sample:  # M(q) and C(q, q̇) s for the monitors, from this stage
                    size = n + 3 + n * (n + 1) // 2 + n
                    out = f.call(self._helper("acceleration_dynamics"), arguments + list(
                        _lanes(values.get("surface"))), size, "P")
                    values.set("position", _array(out[n:n + 3], (1, 3)))
                    self._dynamics = self._first_stage_dynamics(out)
                elif self.accumulators:
                    out = f.call(self._helper("acceleration_ee"), arguments, n + 3, "P")
                    values.set("position", _array(out[n:], (1, 3)))
                else:
                    out = f.call(self._helper("acceleration"), arguments, n, "P")
                values.set("qdd", _array(out[:n], (1, n)))
                return Lanes(out[:n])
            return Lanes(f.call(self._helper("acceleration"), arguments, n, "P"))

        step = INTEGRATORS[self.settings.integrator]
        return integrate(step, accel, q, qd, self.settings.plant_dt, self.settings.substeps)

    def _stability(self, f: Function, values: _Values) -> dict[str, np.ndarray]:
        """The sample's stability quantities, :func:`~neurosmc.simulation.stability.stability_terms`
        on the lanes with the plant's unrolled constants (per-seed ones as data)."""
        lam, k_m = (self._data(f, t, per_seed=False) for t in self._stability_gains)
        rows = {name: _lanes(values.get(name)) for name in ("q", "qd", "qdd", "ed", "surface", "switching")}
        out = stability.stability_terms(self._model_now(f), rows["q"], rows["qd"], rows["qdd"],
                                        list(values.get("qdd_d").reshape(-1)), rows["ed"], rows["surface"],
                                        rows["switching"], list(lam.reshape(-1)), k_m.reshape(-1)[0],
                                        dynamics=self._dynamics)  # the first stage's, once it has run
        return {"lyapunov": _array([out["lyapunov"]], (1,)), "sliding": _array([out["sliding"]], (1,)),
                "margin": _array([out["margin"]], (1,)), "uncovered": _array(out["uncovered"], (1, self.n))}

    def _tap_code(self, f: Function, values: _Values, resolve: Callable, t: int, plan: _TapPlan) -> None:
        # a rare branch: laid out of the loop's way, the registers allocated for the samples not recorded
        f.statement(f"if (__builtin_expect(k % every{t} == 0, 0)) {{ const int64_t slot{t} = slots{t}[b / W]; "
                    f"if (slot{t} >= 0) {{")
        f.statement(f"    {self.ctype}* o{t} = tap{t} + (k / every{t} - row0_{t}) * {plan.rows} * lanes{t} "
                    f"+ slot{t} * W;")
        with values.scope():
            row = 0
            if plan.derived:
                out = self._lower(f, f"tap{t}", resolve)
                for name, _ in plan.derived:
                    for element in out[f"derived.{name}"].reshape(-1):
                        f.statement(f"    record({f.operand(as_number(element))}, o{t} + {row} * lanes{t});")
                        row += 1
            for name, size in plan.fields:
                value = values.get(name).reshape(-1)
                for i in range(size):
                    element = value[i]
                    if obs.FIELDS[name].boolean:
                        element = f.select(element, 1.0, 0.0)
                    f.statement(f"    record({f.operand(element)}, o{t} + {row} * lanes{t});")
                    row += 1
        f.statement("} }")

    def _source_code(self, helpers: dict[str, Function], body: Function) -> str:
        c, n = self.ctype, self.n
        n_params, n_state = max(1, len(self._params.rows)), len(self._state.rows)
        stride = 3 * n + (3 if self._cartesian else 0)

        def block(lines, indent):
            return "\n".join(" " * indent + line for line in lines)

        tap_arguments = "".join(f", {c}* tap{t}, int64_t every{t}, const int64_t* slots{t}, int64_t lanes{t}"
                                for t in range(len(self._plans)))
        functions = "\n".join(f"""// q̈ = M(q)⁻¹ (τ − f − C(q, q̇) q̇ − G(q)) for one vector of seeds; x = (q, q̇, τ)
__attribute__((noinline)) static void {name}(const V* x, const V* P, V* out) {{
    V T[{max(1, function.scratch)}];  // what the array form keeps (a component's tensors above the unroll limit)
    (void)T;
{block(function.constant_lines(), 4)}
{block(function.lines, 4)}
}}
""" for name, function in helpers.items())
        noise_argument = f" const {c}* noise," if self._noisy else ""
        tap_rows = "\n".join(f"    const int64_t row0_{t} = (first + every{t} - 1) / every{t};"
                             for t in range(len(self._plans)))
        n_large_params, n_large_state = max(1, len(self._large_params.rows)), max(1, len(self._large_state.rows))
        return f"""
using V = at::vec::Vectorized<{c}>;
static constexpr int64_t W = V::size();
static_assert(W == {self.width}, "the vector width changed since the kernel was generated");
{helpers_source(c)}
{_RECORD_SOURCE}
{functions}

// samples first .. first + count − 1 of every seed; taps record their fields at their cadence
extern "C" void kernel({c}* state, const {c}* params, {c}* large_state, const {c}* large_params, {c}* scratch,
                       const {c}* reference,{noise_argument}
                       int64_t padded, int64_t first, int64_t count, int64_t threads{tap_arguments}) {{
{block(body.constant_lines(), 4)}
{tap_rows}
    #pragma omp parallel for num_threads(threads) schedule(static)
    for (int64_t b = 0; b < padded; b += W) {{
        V P[{n_params}];
        for (int64_t j = 0; j < {n_params}; ++j) P[j] = V::loadu(params + j * padded + b);
        V S[{n_state}];
        for (int64_t j = 0; j < {n_state}; ++j) S[j] = V::loadu(state + j * padded + b);
        // the large blocks (a network's weights): this group's arrays, used in place; scratch: this thread's
        V* L = reinterpret_cast<V*>(large_state) + (b / W) * {n_large_state};
        const V* Q = reinterpret_cast<const V*>(large_params) + (b / W) * {n_large_params};
        V* T = reinterpret_cast<V*>(scratch) + omp_get_thread_num() * {max(1, body.scratch)};
        (void)L; (void)Q; (void)T;
        for (int64_t k = first; k < first + count; ++k) {{
            const {c}* r = reference + k * {stride};
{block(body.lines, 12)}
        }}
        for (int64_t j = 0; j < {n_state}; ++j) S[j].store(state + j * padded + b);
        record_fence();
    }}
}}
"""

    # --- state ------------------------------------------------------------------------------------

    def _initial_state(self, q: torch.Tensor, qd: torch.Tensor) -> None:
        b, table = self.batch, self._state
        ones = torch.ones(b, dtype=torch.float64)
        table.add("q", q, b)
        table.add("qd", qd, b)
        table.add("active", ones, b)
        table.add("diverged_at", -ones, b)
        for name, value in self.params.items():  # a network's weights: arrays above the unroll limit
            self._state_block(f"param.{name}", value, self._large(value, per_seed=True))
        for name, value in self.memory.items():
            self._state_block(f"memory.{name}", value, self._large(value, per_seed=True))

    def _most_samples_per_call(self) -> int | None:
        """The samples one call may run before the taps' buffers pass :data:`RECORD_BYTES` (and
        the sensor's noise block, as much again)."""
        per_sample = sum(p.rows * len(p.groups) * self.width / p.tap.every for p in self._plans)
        most = None if not per_sample else max(1, int(RECORD_BYTES / (per_sample * self._state_table.element_size())))
        if self._noisy:
            noise = max(1, int(RECORD_BYTES / (2 * self.n * self.padded * self._state_table.element_size())))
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
        threads = threads if threads is not None else self.threads()
        total, most = self.num_samples, self._most_samples_per_call()
        longest = min(total, most or total)
        # one buffer per tap for the whole run, as many rows as the longest call records: reused, so
        # that no call pays for fresh pages (records are views of it, valid during the hand-over)
        buffers = [_aligned_empty((-(-longest // plan.tap.every) + 1, plan.rows, len(plan.groups) * self.width),
                                  self.dtype) for plan in self._plans]
        paced = progress is not None or stop is not None
        first, count = 0, 1 if paced else total
        while first < total:
            count = min(count, total - first, longest)
            arguments = [self._state_table, self._params_table, self._large_state_table, self._large_params_table,
                         self._scratch, self._reference]
            if self._noisy:
                arguments.append(self._noise_block(first, count))
            arguments += [self.padded, first, count, threads]
            for plan, buffer in zip(self._plans, buffers, strict=True):
                arguments += [buffer, plan.tap.every, plan.slots, len(plan.groups) * self.width]
            start = time.perf_counter()
            self._kernel(*arguments)
            elapsed = time.perf_counter() - start
            for plan, buffer in zip(self._plans, buffers, strict=True):
                self._hand_over(plan, buffer, first, count)
            first += count
            if progress is not None:
                progress(first, total)
            if paced:
                count = max(1, min(4 * count, int(count * REPORT_SECONDS / max(elapsed, 1e-9))))
            if stop is not None and first < total and stop():
                break
        return first

    def _noise_block(self, first: int, count: int) -> torch.Tensor:
        """The sensor's noise of samples first .. first + count − 1: (count, 2n, padded), the
        padding repeating the last seed."""
        block = self.plant.sensor.block(first, count).to(self.dtype)
        if self.padded > self.batch:
            block = torch.cat([block, block[..., -1:].expand(-1, -1, self.padded - self.batch)], -1)
        return block.contiguous()

    def _hand_over(self, plan: _TapPlan, buffer: torch.Tensor, first: int, count: int) -> None:
        every = plan.tap.every
        start = -(-first // every) * every  # the first multiple of every from first on
        if start >= first + count:
            return
        index = torch.arange(start, first + count, every)
        if plan.tap.seeds is None:  # every seed: the buffer's lanes are the seeds (and the padding)
            table = buffer[: index.numel(), :, : self.batch]  # (R, fields, S)
        else:
            position = {g: i for i, g in enumerate(plan.groups)}
            columns = torch.tensor([position[s // self.width] * self.width + s % self.width for s in plan.tap.seeds])
            table = buffer[: index.numel()].index_select(2, columns)  # (R, fields, S)
        records = {"index": index, "time": index.to(torch.float64) * self.settings.dt}
        row = sum(size for _, size in plan.derived)
        if plan.derived:
            records["derived"], records["columns"] = table[:, :row], list(plan.derived)  # (R, C, S)
        for name, size in plan.fields:
            value = table[:, row: row + size].transpose(1, 2)  # (R, S, size)
            row += size
            field = obs.FIELDS[name]
            records[name] = value[..., 0] > 0.5 if field.boolean else value[..., 0] if field.size == 0 else value
        shared = {"q_d": self.reference.q, "qd_d": self.reference.qd, "position_d": self.reference.position}
        for name, source in shared.items():
            if name in plan.tap.fields and source is not None:
                records[name] = source.index_select(0, index).to(self.dtype)
        if obs.kind(plan.observer) == "tap":
            plan.observer.on_records(records)  # views of the reused buffer: the observer copies what it keeps
        else:  # Samples of their own, as the eager loop's: an observer may keep them
            for sample in obs.samples_from_records({k: v.clone() for k, v in records.items()}):
                plan.observer.on_sample(sample)

    def threads(self) -> int:
        """The cores this process may use, but at least 8 vectors of seeds per thread."""
        groups = self.padded // self.width
        return max(1, min(available_cores(), groups // 8))

    # --- results ------------------------------------------------------------------------------------

    def state(self, name: str) -> torch.Tensor:
        """(B, ...) copy of the state block ``name`` (q, qd, active, diverged_at, param.<p>, ...)."""
        if name in self._large_state.blocks:
            return self._large_state.read(self._large_state_table, name, self.batch)
        return self._state.read(self._state_table, name, self.batch)

    @property
    def q(self) -> torch.Tensor:
        return self.state("q")

    @property
    def qd(self) -> torch.Tensor:
        return self.state("qd")

    @property
    def active(self) -> torch.Tensor:
        """(B,) bool."""
        return self.state("active") > 0.5

    @property
    def diverged_at(self) -> torch.Tensor:
        """(B,) long: the sample at which a seed diverged, −1 if it did not."""
        return self.state("diverged_at").round().long()

    def write_back(self) -> None:
        """Put the learned weights into the network, the rule's memory into the rule and the final
        accumulators into their observers."""
        for i, observer in enumerate(self.accumulators):
            observer.finish({key: _restored(self.state(f"acc{i}.{key}"), dtype)
                             for key, dtype in self._acc_dtypes[i].items()})
        if self.network is None:
            return
        with torch.no_grad():
            for name, p in self.network.named_parameters():
                p.copy_(self.state(f"param.{name}"))
        if self.learning is not None:
            self.learning.restore(self.network, {name: self.state(f"memory.{name}").to(p.dtype)
                                                 for name, p in self.network.named_parameters()})


def _derives_stability(captured: Captured) -> bool:
    """Whether a tap's captured derive reads a stability quantity (a used input of its graph)."""
    placeholders = [node for node in captured.graph.graph.nodes if node.op == "placeholder"]
    return any(name in stability.STABILITY_FIELDS and node.users
               for name, node in zip(captured.inputs, placeholders, strict=True))


_LEARNED = ("param.", "memory.")  # state blocks of the network's parameters and the rule's memory


def _restored(rows: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """State read back from the table (floating) in the dtype the observer gave it."""
    if dtype == torch.bool:
        return rows > 0.5
    if not dtype.is_floating_point:
        return rows.round().to(dtype)
    return rows.to(dtype)


@functools.cache
def available_cores() -> int:
    """CPUs this process may run on."""
    import os

    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1

