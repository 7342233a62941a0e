"""The fused closed loop: every control sample of every seed in one generated C++ loop.

For the paper's components (SMC or neuro-SMC of :mod:`neurosmc.control`, the RBF-like network,
the momentum rule, joint friction and the entry-by-entry dynamics of :mod:`neurosmc.robot.unrolled`)
the whole control sample (errors, network forward pass, controller, learning update, RK4 over the
substeps, divergence check) is recorded once by running the library's own code on symbolic values
(:mod:`neurosmc.codegen.symbolic`): the dynamics are the same ``unrolled`` functions, the
integrator the same ``rk4_step``. The record becomes one C++ kernel over SIMD vectors of seeds:
a seed group's state, weights and constants stay in registers (or L1) for as many samples as a
call asks for, and a call costs about a microsecond, so neither the batch size nor the per-op
overhead of torch sets the pace.

The kernel keeps its own batch-last copy of the state (rows of ``padded`` seeds, a multiple of the
vector width; the padding repeats the last seed) and writes the network's weights and the learning
rule's memory back when the run ends.

Shapes: q, qd: (B, n) at the public methods; rows: (R, padded) inside.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math

import torch
from torch import nn

from neurosmc.codegen import cpu_kernel
from neurosmc.codegen.symbolic import Function, Lanes, helpers_source
from neurosmc.control import NeuroSlidingModeController, SlidingModeController
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.networks import RBFLikeNetwork
from neurosmc.robot import JointFriction, unrolled
from neurosmc.simulation.integrators import INTEGRATORS
from neurosmc.simulation.plant import Plant
from neurosmc.simulation.settings import SimulationSettings
from neurosmc.trajectories import JointReference

_CTYPES = {torch.float64: "double", torch.float32: "float"}


def unsupported(plant: Plant, controller, network: nn.Module | None, learning) -> str | None:
    """Why these components cannot run fused (None when they can). ``network`` and ``learning``
    are those the controller actually uses (None for plain SMC)."""
    robot = plant.robot
    if type(plant) is not Plant:
        return f"the fused loop runs Plant's own dynamics, not those of {type(plant).__name__}"
    if robot.device.type != "cpu":
        return f"the fused loop runs on the CPU (the device is {robot.device})"
    if robot.dtype not in _CTYPES:
        return f"the fused loop runs in float64 or float32 (the robot is {robot.dtype})"
    if type(controller) not in (SlidingModeController, NeuroSlidingModeController):
        return ("the fused loop knows SlidingModeController and NeuroSlidingModeController, "
                f"not {type(controller).__name__}")
    if network is not None and type(network) is not RBFLikeNetwork:
        return f"the fused loop knows RBFLikeNetwork, not {type(network).__name__}"
    if learning is not None and type(learning) is not MomentumFeedbackLearning:
        return f"the fused loop knows MomentumFeedbackLearning, not {type(learning).__name__}"
    if plant.friction is not None and type(plant.friction) is not JointFriction:
        return f"the fused loop knows JointFriction, not {type(plant.friction).__name__}"
    return None


@functools.cache
def vector_width(ctype: str) -> int:
    """Seeds per SIMD vector of the generated code on this machine (8 doubles with AVX-512)."""
    source = (f"extern \"C\" void kernel(int64_t* out) {{ out[0] = at::vec::Vectorized<{ctype}>::size(); }}\n")
    kernel, _ = cpu_kernel.build(source, ["int64_t*"])
    out = torch.zeros(1, dtype=torch.int64)
    kernel(out)
    return int(out.item())


class _Rows:
    """Named rows of (B,) values, packed into one (R, padded) tensor."""

    def __init__(self):
        self.rows: list[torch.Tensor] = []
        self.index: dict[str, int] = {}

    def add(self, name: str, values: list[torch.Tensor]) -> int:
        """Rows for ``values`` (each (B,)) under ``name``; returns the first row's index."""
        self.index[name] = len(self.rows)
        self.rows.extend(values)
        return self.index[name]

    def reserve(self, name: str, count: int) -> int:
        """``count`` rows under ``name`` that the kernel fills (outputs); the first row's index."""
        return self.add(name, [None] * count)

    def packed(self, batch: int, padded: int, dtype) -> torch.Tensor:
        if not self.rows:
            return torch.zeros(1, padded, dtype=dtype)
        table = torch.stack([r.to(dtype).reshape(batch) for r in self.rows])
        if padded > batch:  # the padding repeats the last seed: finite, harmless work
            table = torch.cat([table, table[:, -1:].expand(-1, padded - batch)], 1)
        return table.contiguous()


def _check_shapes(controller, network, learning, batch: int, n: int) -> None:
    """One-line errors where the eager loop would raise (or the kernel silently misread)."""
    if network is not None:
        seeds, _, outputs = network.weight.shape
        if seeds != batch:
            raise ValueError(f"the network has {seeds} seeds, the run {batch}")
        inputs, expected = network.input_weight.shape[-1], controller.input_size(n)
        if inputs != expected:
            raise ValueError(f"the network takes {inputs} inputs, the controller gives {expected} "
                             f"(network_inputs={controller.network_inputs!r})")
        if outputs != n:
            raise ValueError(f"the network has {outputs} outputs for {n} joints")
    rate = getattr(learning, "learning_rate", None)
    if isinstance(rate, torch.Tensor) and tuple(rate.shape) != (batch,):
        raise ValueError(f"{rate.shape[0] if rate.dim() else 1} learning rates for {batch} seeds")


def _rows_of(t: torch.Tensor, batch: int) -> list[torch.Tensor]:
    """(B, ...) -> its trailing entries as rows of (B,), row-major."""
    return list(t.detach().reshape(batch, -1).t().unbind(0))


@dataclasses.dataclass
class FusedOutput:
    """One recorded sample, (B, n) unless noted: the state it started from and what the loop
    computed from it (see :class:`neurosmc.simulation.closed_loop.Sample`)."""

    q: torch.Tensor
    qd: torch.Tensor
    e: torch.Tensor
    ed: torch.Tensor
    tau: torch.Tensor
    feedback: torch.Tensor
    switching: torch.Tensor
    surface: torch.Tensor
    position: torch.Tensor  # (B, 3) end effector at q
    active: torch.Tensor  # (B,) bool
    q_n: torch.Tensor | None
    update_norm: torch.Tensor | None  # (B,)
    weight_norm: torch.Tensor | None  # (B,)


class FusedClosedLoop:
    """The closed loop of :func:`neurosmc.simulation.simulate` as one generated kernel.

    Args:
        plant, reference, controller, settings: as for ``simulate``.
        q, qd: (B, n) initial state.
        network: the compensator the controller uses (RBFLikeNetwork), or None.
        learning: its momentum rule, or None for a fixed network.

    ``build_time_s`` is the time spent generating and compiling (a fraction of a second when the
    kernel is in the on-disk cache).
    """

    def __init__(self, plant: Plant, reference: JointReference, controller: SlidingModeController,
                 settings: SimulationSettings, q: torch.Tensor, qd: torch.Tensor,
                 network: RBFLikeNetwork | None = None, learning: MomentumFeedbackLearning | None = None):
        reason = unsupported(plant, controller, network, learning)
        if reason is not None:
            raise ValueError(reason)
        robot = plant.robot
        self.batch, self.n = q.shape
        _check_shapes(controller, network, learning, self.batch, self.n)
        self.dtype = robot.dtype
        self.network, self.learning = network, learning
        self.ctype = _CTYPES[self.dtype]
        width = vector_width(self.ctype)
        self.padded = math.ceil(self.batch / width) * width
        self._params, self._out = _Rows(), _Rows()
        self._state = self._initial_state(q, qd)  # its row index is the generated code's layout
        acceleration = self._acceleration_function(plant)
        body = self._sample_function(plant, controller, settings)
        self._source = self._source_code(acceleration, body, width)
        types = [f"{self.ctype}*", f"const {self.ctype}*", f"const {self.ctype}*", f"{self.ctype}*"] + ["int64_t"] * 5
        self._kernel, self.build_time_s = cpu_kernel.build(self._source, types, ["-ffp-contract=fast"])
        self._params_table = self._params.packed(self.batch, self.padded, self.dtype)
        self._reference = torch.cat([reference.q, reference.qd, reference.qdd], 1).to(self.dtype).contiguous()
        self._state_table = self._state.packed(self.batch, self.padded, self.dtype)

    # --- the generated code ---------------------------------------------------------------------

    def _param(self, f: Function, name: str, values: torch.Tensor | float):
        """A per-seed value as P[row] (a (B,) or broadcastable tensor), a float as a constant."""
        if not isinstance(values, torch.Tensor):
            return float(values)
        if name not in self._params.index:
            self._params.add(name, [torch.broadcast_to(values.detach(), (self.batch,))])
        return f.argument("P", self._params.index[name])

    def _acceleration_function(self, plant: Plant) -> Function:
        """q̈ from x = (q, q̇, τ): the plant's friction (eq. 41) and the unrolled forward dynamics."""
        f, n = Function(self.ctype), self.n
        q, qd, tau = ([f.argument("x", j * n + i) for i in range(n)] for j in range(3))
        if plant.friction is not None:
            friction = plant.friction
            k1 = self._friction_rows(f, "k1", friction.k1)
            k2 = self._friction_rows(f, "k2", friction.k2)
            x = qd if friction.argument == "velocity" else q
            tau = [t - xi.sign() * (a * xi.abs() + b) for t, xi, a, b in zip(tau, x, k1, k2, strict=True)]
        accel = unrolled.forward_dynamics_of(self._model(f, plant), q, qd, tau)
        for i, a in enumerate(accel):
            f.statement(f"out[{i}] = {f.operand(a)};")
        return f

    def _model(self, f: Function, plant: Plant) -> unrolled.UnrolledModel:
        """The arm's unrolled constants for ``f``: per-seed ones (payloads) as P rows, named by their
        place in the model so that every function reads the same rows."""
        constants = unrolled.model_constants(plant.robot.model)
        counter = itertools.count()

        def symbolic(value):
            if isinstance(value, torch.Tensor):
                return self._param(f, f"model{next(counter)}", value)
            if isinstance(value, (list, tuple)):
                return type(value)(symbolic(v) for v in value)
            return value

        return dataclasses.replace(constants, **{
            field.name: symbolic(getattr(constants, field.name)) for field in dataclasses.fields(constants)})

    def _friction_rows(self, f: Function, name: str, value) -> list:
        if not isinstance(value, torch.Tensor):
            return [float(value)] * self.n
        full = torch.broadcast_to(value.detach(), (self.batch, self.n))
        return [self._param(f, f"friction_{name}{i}", full[:, i]) for i in range(self.n)]

    def _sample_function(self, plant: Plant, controller: SlidingModeController,
                         settings: SimulationSettings) -> Function:
        """One control sample of one seed group, reading S (state), P (constants), r (reference)."""
        f, n, network, learning = Function(self.ctype), self.n, self.network, self.learning
        st = self._state.index

        def state(name, count):
            return Lanes(f.argument("S", st[name] + i) for i in range(count))

        q, qd = state("q", n), state("qd", n)
        active = state("active", 1)[0] > 0.5
        q_d, qd_d, qdd_d = (Lanes(f.broadcast(f"r[{j * n + i}]") for i in range(n)) for j in range(3))
        e, ed = q_d - q, qd_d - qd  # eq. (2)
        recorded = {"q": q, "qd": qd, "e": e, "ed": ed,  # and the end effector, for observers only:
                    "position": lambda: unrolled.end_effector_of(self._model(f, plant), list(q))}
        gains = controller.gains(n, self.dtype, "cpu")
        kc, ks = (g.tolist() for g in gains)
        lam = controller.lam
        s = ed + lam * e  # eq. (3), as sliding_surface
        switching = Lanes(k * si.sign() for k, si in zip(ks, s, strict=True))
        feedback = Lanes(k * si for k, si in zip(kc, s, strict=True)) + switching  # v, eq. (22)
        tau = feedback
        new_state = {}
        if network is not None:
            trajectory = controller.network_inputs == "trajectory"  # the order of network_input
            u = list(q_d) + list(qd_d) + list(qdd_d) if trajectory else list(e) + list(ed)
            hidden, outputs = network.weight.shape[1:]
            weight, bias = state("weight", hidden * outputs), state("bias", outputs)
            psi = []
            for h in range(hidden):  # eq. (6), as RBFLikeNetwork.hidden
                row = [self._param(f, f"input_weight{h}_{i}", network.input_weight[:, h, i]) for i in range(len(u))]
                x = unrolled.dot(row, u) + self._param(f, f"input_offset{h}", network.input_offset[:, h])
                psi.append((0.5 * x).tanh())
            q_n = Lanes(unrolled.dot(psi, [weight[h * outputs + k] for h in range(hidden)]) + bias[k]
                        for k in range(outputs))  # eq. (7)
            kc_lam = (gains[0] * lam).tolist()
            tau = feedback + Lanes(c * qn for c, qn in zip(kc_lam, q_n, strict=True))  # eq. (20)
            recorded["q_n"] = q_n
            if learning is not None:
                signal = [k * v for k, v in zip(kc, feedback, strict=True)]  # Kc v
                rate = self._param(f, "learning_rate", learning.learning_rate)
                gradients = [psi[h] * signal[k] for h in range(hidden) for k in range(outputs)] + signal
                params = list(weight) + list(bias)
                previous = list(state("previous_weight", hidden * outputs)) + list(state("previous_bias", outputs))
                deltas, updated = [], []
                for g, p, prev in zip(gradients, params, previous, strict=True):
                    delta = rate * g  # eq. (25)
                    increment = delta + learning.momentum * prev  # eq. (26)
                    delta, increment = f.select(active, delta, 0.0), f.select(active, increment, 0.0)
                    deltas.append(delta)
                    updated.append(p + increment)
                # only a recorded sample needs the norms: computed inside its branch, below
                recorded["update_norm"] = lambda deltas=deltas: [unrolled.dot(deltas, deltas).sqrt()]
                recorded["weight_norm"] = lambda updated=updated: [unrolled.dot(updated, updated).sqrt()]
                new_state["weight"] = updated[: hidden * outputs]
                new_state["bias"] = updated[hidden * outputs:]
                new_state["previous_weight"] = deltas[: hidden * outputs]
                new_state["previous_bias"] = deltas[hidden * outputs:]
        recorded.update(tau=tau, feedback=feedback, switching=switching, surface=s)
        recorded["active"] = [f.select(active, 1.0, 0.0)]

        step = INTEGRATORS[settings.integrator]

        def accel(qq, qqd):
            return Lanes(f.call("acceleration", list(qq) + list(qqd) + list(tau), n, "P"))

        q_next, qd_next = q, qd
        for _ in range(settings.substeps):
            q_next, qd_next = step(accel, q_next, qd_next, settings.plant_dt)
        healthy = None
        for qi, qdi in zip(q_next, qd_next, strict=True):
            ok = qi.is_finite() & qdi.is_finite() & (qdi.abs() <= settings.divergence_velocity)
            healthy = ok if healthy is None else healthy & ok
        still = active & healthy
        diverged_at = state("diverged_at", 1)[0]
        new_state["diverged_at"] = [f.select(active, f.select(healthy, diverged_at, f.broadcast("k")), diverged_at)]
        new_state["active"] = [f.select(still, 1.0, 0.0)]
        new_state["q"] = [f.select(still, a, b) for a, b in zip(q_next, q, strict=True)]
        new_state["qd"] = [f.select(still, a, b) for a, b in zip(qd_next, qd, strict=True)]

        # outputs of a recorded sample, then the state for the next sample
        f.statement("if (record) {")
        f.open_scope()
        for name, values in recorded.items():
            values = values() if callable(values) else values
            first = self._out.reserve(name, len(values))
            for i, v in enumerate(values):
                f.statement(f"    {f.operand(v)}.store(out + {first + i} * padded + b);")
        f.close_scope()
        f.statement("}")
        staged = [(st[name] + i, f.emit(f.operand(v)))
                  for name, values in new_state.items() for i, v in enumerate(values)]
        for row, value in staged:
            f.statement(f"S[{row}] = {value.name};")
        return f

    def _source_code(self, acceleration: Function, body: Function, width: int) -> str:
        c, n = self.ctype, self.n
        n_params, n_state = max(1, len(self._params.rows)), len(self._state.rows)

        def block(lines, indent):
            return "\n".join(" " * indent + line for line in lines)

        return f"""
using V = at::vec::Vectorized<{c}>;
static constexpr int64_t W = V::size();
static_assert(W == {width}, "the vector width changed since the kernel was generated");
{helpers_source(c)}
// q̈ = M(q)⁻¹ (τ − f − C(q, q̇) q̇ − G(q)) for one vector of seeds; x = (q, q̇, τ)
__attribute__((noinline)) static void acceleration(const V* x, const V* P, V* out) {{
{block(acceleration.constant_lines(), 4)}
{block(acceleration.lines, 4)}
}}

// samples first .. first + count − 1 of every seed; a recorded call (count 1) writes its outputs
extern "C" void kernel({c}* state, const {c}* params, const {c}* reference, {c}* out,
                       int64_t padded, int64_t first, int64_t count, int64_t record, int64_t threads) {{
{block(body.constant_lines(), 4)}
    #pragma omp parallel for num_threads(threads) schedule(static)
    for (int64_t b = 0; b < padded; b += W) {{
        V P[{n_params}];
        for (int64_t j = 0; j < {n_params}; ++j) P[j] = V::loadu(params + j * padded + b);
        V S[{n_state}];
        for (int64_t j = 0; j < {n_state}; ++j) S[j] = V::loadu(state + j * padded + b);
        for (int64_t k = first; k < first + count; ++k) {{
            const {c}* r = reference + k * {3 * n};
{block(body.lines, 12)}
        }}
        for (int64_t j = 0; j < {n_state}; ++j) S[j].store(state + j * padded + b);
    }}
}}
"""

    # --- state ------------------------------------------------------------------------------------

    def _initial_state(self, q: torch.Tensor, qd: torch.Tensor) -> _Rows:
        rows, b = _Rows(), self.batch
        ones = torch.ones(b, dtype=self.dtype)
        rows.add("q", _rows_of(q, b))
        rows.add("qd", _rows_of(qd, b))
        rows.add("active", [ones])
        rows.add("diverged_at", [-ones])
        if self.network is not None:
            rows.add("weight", _rows_of(self.network.weight, b))
            rows.add("bias", _rows_of(self.network.bias, b))
            if self.learning is not None:
                rows.add("previous_weight", _rows_of(torch.zeros_like(self.network.weight), b))
                rows.add("previous_bias", _rows_of(torch.zeros_like(self.network.bias), b))
        return rows

    def run(self, first: int, count: int, record: bool = False, threads: int | None = None) -> FusedOutput | None:
        """Advance every seed over samples ``first`` .. ``first + count − 1``; with ``record``
        (count 1) return what that sample computed."""
        if record and count != 1:
            raise ValueError("a recorded call runs one sample")
        if first < 0 or first + count > self._reference.shape[0]:
            raise ValueError(f"samples {first}..{first + count - 1} are outside the reference")
        threads = threads if threads is not None else self.threads()
        out = torch.empty(len(self._out.rows) if record else 1, self.padded, dtype=self.dtype)
        self._kernel(self._state_table, self._params_table, self._reference, out, self.padded, first, count,
                     int(record), threads)
        if not record:
            return None
        o = self._out.index
        table = out[:, : self.batch].t().contiguous()  # (B, R): each output's seeds in rows, as eager's

        def rows(name, size=self.n):
            return table[:, o[name]: o[name] + size]

        learn = "update_norm" in o
        return FusedOutput(
            q=rows("q"), qd=rows("qd"), e=rows("e"), ed=rows("ed"), tau=rows("tau"), feedback=rows("feedback"),
            switching=rows("switching"), surface=rows("surface"), position=rows("position", 3),
            active=rows("active", 1)[:, 0] > 0.5,
            q_n=rows("q_n") if "q_n" in o else None,
            update_norm=rows("update_norm", 1)[:, 0] if learn else None,
            weight_norm=rows("weight_norm", 1)[:, 0] if learn else None,
        )

    def threads(self) -> int:
        """torch's thread count, but at least 8 vectors of seeds per thread."""
        groups = self.padded // vector_width(self.ctype)
        return max(1, min(torch.get_num_threads(), groups // 8))

    # --- results ------------------------------------------------------------------------------------

    def state(self, name: str, count: int) -> torch.Tensor:
        """(B, count) copy of the state rows ``name`` (q, qd, active, diverged_at, weight, ...)."""
        first = self._state.index[name]
        return self._state_table[first: first + count, : self.batch].t().clone()

    @property
    def q(self) -> torch.Tensor:
        return self.state("q", self.n)

    @property
    def qd(self) -> torch.Tensor:
        return self.state("qd", self.n)

    @property
    def active(self) -> torch.Tensor:
        """(B,) bool."""
        return self.state("active", 1)[:, 0] > 0.5

    @property
    def diverged_at(self) -> torch.Tensor:
        """(B,) long: the sample at which a seed diverged, −1 if it did not."""
        return self.state("diverged_at", 1)[:, 0].round().long()

    def write_back(self) -> None:
        """Put the learned weights into the network and Δw(t−1) and the last norms into the rule."""
        if self.network is None:
            return
        weight, bias = self.network.weight, self.network.bias
        with torch.no_grad():
            weight.copy_(self.state("weight", weight[0].numel()).reshape(weight.shape))
            bias.copy_(self.state("bias", bias.shape[1]))
        if self.learning is not None:
            previous = [self.state("previous_weight", weight[0].numel()).reshape(weight.shape),
                        self.state("previous_bias", bias.shape[1])]
            self.learning.restore(self.network, previous)

