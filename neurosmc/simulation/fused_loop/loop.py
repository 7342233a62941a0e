"""The public face: :class:`FusedClosedLoop` runs the stages in order and holds the result."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import torch
from torch import nn

from neurosmc.codegen import arrays, cpu_kernel
from neurosmc.simulation import observers as obs
from neurosmc.simulation import stability
from neurosmc.simulation.fused_loop.checks import CTYPES, NotFusable, check_network, check_sample_per_seed, unsupported
from neurosmc.simulation.fused_loop.codegen import KernelCode
from neurosmc.simulation.fused_loop.components import capture_components
from neurosmc.simulation.fused_loop.runtime import KernelRun, plan_tap
from neurosmc.simulation.fused_loop.source import FLAGS, argument_types, kernel_source
from neurosmc.simulation.fused_loop.spec import LoopSpec
from neurosmc.simulation.fused_loop.tables import KernelTables
from neurosmc.simulation.plant import Plant
from neurosmc.simulation.settings import SimulationSettings
from neurosmc.trajectories import JointReference


def first_network_input(controller, reference: JointReference, q: torch.Tensor, qd: torch.Tensor,
                        state: dict) -> torch.Tensor:
    """(B, I): the network's input at the first sample (the errors at q, q̇ exact; the controller's
    starting state where it has one)."""
    from neurosmc.control import tracking_errors
    from neurosmc.simulation.control_sample import network_input

    q_d, qd_d, qdd_d = (x[0].to(q.dtype).expand_as(q) for x in (reference.q, reference.qd, reference.qdd))
    return network_input(controller, q_d, qd_d, qdd_d, *tracking_errors(q_d, qd_d, q, qd), state)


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
        state: the components' per-seed state to start from, (B, ...) each, keyed
            ``<kind>.<name>`` (:mod:`neurosmc.simulation.component_state`): state blocks of the
            kernel, like the weights.

    Raises :class:`NotFusable` (naming the component, and the operation when one is to blame) when
    some code cannot be captured or lowered, :class:`~neurosmc.codegen.cpu_kernel.KernelBuildError`
    when the kernel does not build, ``ValueError`` for shapes the eager loop refuses too.
    ``build_time_s``: seconds spent capturing, generating and compiling (a fraction of a second
    when the kernel is in the on-disk cache); ``kernel``: ``built`` or ``cached``; ``source``: the
    generated C++.
    """

    def __init__(self, plant: Plant, reference: JointReference, controller, settings: SimulationSettings,
                 q: torch.Tensor, qd: torch.Tensor, network: nn.Module | None = None, learning=None,
                 observers: Sequence = (), constants_as_data: bool = True, unroll_limit: int | None = None,
                 state: dict[str, torch.Tensor] | None = None):
        start = time.perf_counter()
        reason = unsupported(plant)  # 1. checks
        if reason is not None:
            raise NotFusable(reason)
        batch, n = q.shape
        dtype = plant.robot.dtype
        check_network(network, controller, learning, batch, n, dtype,
                      None if network is None else first_network_input(controller, reference, q, qd, state or {}))
        ctype = CTYPES[dtype]
        spec = LoopSpec(plant=plant, reference=reference, controller=controller, network=network, learning=learning,
                        settings=settings, accumulators=tuple(o for o in observers if obs.kind(o) == "accumulator"),
                        batch=batch, n=n, dtype=dtype, ctype=ctype, width=cpu_kernel.vector_width(ctype),
                        stability_gains=stability.controller_gains(controller, n, dtype, "cpu"),
                        switch=plant.change_sample(settings.dt),
                        unroll_limit=arrays.UNROLL_LIMIT if unroll_limit is None else int(unroll_limit),
                        constants_as_data=constants_as_data,
                        state_shapes=tuple((k, tuple(v.shape[1:])) for k, v in (state or {}).items()))
        self.spec, self.network, self.learning = spec, network, learning
        if spec.noisy:
            plant.noise_block(0, 1)  # its routine built (or loaded) now, in the set-up time
        taps = [plan_tap(spec, o, o.tap() if obs.kind(o) == "tap" else obs.every_field())
                for o in observers if obs.kind(o) != "accumulator"]
        taps = [p for p in taps if p.groups]  # a tap of no seed records nothing
        params = {} if network is None else {k: p.detach().clone() for k, p in network.named_parameters()}
        memory = {} if learning is None else learning.initial_memory(params)
        self.tables = KernelTables(batch, spec.unroll_limit)
        self._initial_state(q, qd, params, memory, state or {})
        components = capture_components(spec, self.tables, params, memory, taps, state)  # 2. capture
        # what a one-seed capture hides: a component that reads other seeds' values
        check_sample_per_seed(controller, network, learning, reference, q, qd, state or {})
        for t, columns in components.derived.items():
            taps[t].derived = columns
        self.accumulator_dtypes = components.accumulator_dtypes
        code = KernelCode(spec, components, self.tables, taps)  # 3. code generation
        helpers = code.helpers()
        body = code.sample()
        self.source = kernel_source(spec, self.tables, taps, helpers, body)  # 4. the C++ source
        built: list[bool] = []
        kernel, _ = cpu_kernel.build(self.source, argument_types(spec, len(taps)), FLAGS, built)
        self.kernel = "built" if built[0] else "cached"
        packed = self.tables.packed(spec.padded, dtype, spec.width)  # 5. the run
        self._run = KernelRun(spec, kernel, packed, body.scratch, taps)
        self.build_time_s = time.perf_counter() - start

    def _initial_state(self, q: torch.Tensor, qd: torch.Tensor, params: dict, memory: dict, state: dict) -> None:
        tables, ones = self.tables, torch.ones(self.spec.batch, dtype=torch.float64)
        tables.add_state("q", q)
        tables.add_state("qd", qd)
        tables.add_state("active", ones)
        tables.add_state("diverged_at", -ones)
        for name, value in params.items():  # a network's weights: arrays above the unroll limit
            tables.add_state(f"param.{name}", value, tables.large(value, per_seed=True))
        for name, value in memory.items():
            tables.add_state(f"memory.{name}", value, tables.large(value, per_seed=True))
        for name, value in state.items():  # the components' state (<kind>.<name>): kept like the weights
            tables.add_state(name, value, tables.large(value, per_seed=True))

    def run(self, progress: Callable[[int, int], None] | None = None, threads: int | None = None,
            stop: Callable[[], bool] | None = None) -> int:
        """Advance every seed over the run (:meth:`KernelRun.run
        <neurosmc.simulation.fused_loop.runtime.KernelRun.run>`); returns the samples run."""
        return self._run.run(progress, threads, stop)

    def threads(self) -> int:
        """The cores this process may use, but at least 8 vectors of seeds per thread."""
        return self._run.threads()

    # --- results ------------------------------------------------------------------------------------

    def state(self, name: str) -> torch.Tensor:
        """(B, ...) copy of the state block ``name`` (q, qd, active, diverged_at, param.<p>, ...)."""
        return self.tables.read_state(self._run.tables, name)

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

    def component_state(self) -> dict[str, torch.Tensor]:
        """The components' state now, (B, ...) each, keyed ``<kind>.<name>``."""
        return {name: self.state(name).to(self.spec.dtype) for name in self.spec.state}

    def write_back(self) -> None:
        """Put the learned weights into the network, the rule's memory into the rule and the final
        accumulators into their observers."""
        for i, observer in enumerate(self.spec.accumulators):
            observer.finish({key: _restored(self.state(f"acc{i}.{key}"), dtype)
                             for key, dtype in self.accumulator_dtypes[i].items()})
        if self.network is None:
            return
        with torch.no_grad():
            for name, p in self.network.named_parameters():
                p.copy_(self.state(f"param.{name}"))
        if self.learning is not None:
            self.learning.restore(self.network, {name: self.state(f"memory.{name}").to(p.dtype)
                                                 for name, p in self.network.named_parameters()})


def _restored(rows: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """State read back from the table (floating) in the dtype the observer gave it."""
    if dtype == torch.bool:
        return rows > 0.5
    if not dtype.is_floating_point:
        return rows.round().to(dtype)
    return rows.to(dtype)
