"""The batched closed loop: B seeds stepped as one tensor program.

At every control sample k (t = k dt):
  1. errors e = q_d − q, ė = q̇_d − q̇ (eq. 2);
  2. the network (if any) maps its input to q_n;
  3. the controller computes τ (eq. 17 or 20), held over the sample (zero-order hold);
  4. the learning rule updates the network once (eqs. 22–26), never inside integrator stages;
  5. observers see the sample;
  6. the plant is integrated over dt in ``substeps`` steps;
  7. seeds whose state is not finite or too fast are marked diverged and frozen.

Steps 1–4 and 7 are :mod:`neurosmc.simulation.control_sample`, written once. The run executes on
one of three paths (``SimulationSettings.backend``): ``fused``, the whole loop as one generated kernel
(:mod:`neurosmc.simulation.fused_loop`); ``compiled``, the plant alone compiled by torch.compile;
``eager``, op by op in torch.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import time
import warnings
from collections.abc import Callable, Sequence

import torch
from torch import nn

from neurosmc.codegen import cpu_kernel, torch_api
from neurosmc.codegen.capture import branches_message, data_dependent_site
from neurosmc.simulation import component_state, fused_loop, mutation, stability
from neurosmc.simulation import observers as obs
from neurosmc.simulation.compiled_plant import CompiledPlantIntegrator
from neurosmc.simulation.control_sample import advance, control_sample, learned_state, network_input, prefixed
from neurosmc.simulation.fused_loop.plant_period import PlantPeriodKernel
from neurosmc.simulation.integrators import INTEGRATORS, INTEGRATORS_WITH_STATE, integrate, integrate_with_state
from neurosmc.simulation.observers import Observer, Sample
from neurosmc.simulation.plant import Plant
from neurosmc.simulation.settings import SimulationSettings
from neurosmc.trajectories import JointReference

__all__ = ["FastPathError", "FastPathFallback", "Observer", "Sample", "SimulationResult", "fused_loop_or_reason",
           "simulate"]


class FastPathError(ValueError):
    """``backend="fused"`` and the fused kernel cannot be built for these components (one line: why)."""


class FastPathFallback(UserWarning):
    """``backend="auto"`` runs the eager loop because the fused kernel cannot be built (the message says why)."""


@dataclasses.dataclass
class SimulationResult:
    """q, qd: (B, n) final state; diverged: (B,) bool; diverged_at: (B,) sample index or -1;
    num_samples: control samples run; wall_time_s: seconds spent in the loop; setup_time_s:
    seconds spent before it (capturing, generating and compiling the fused kernel, or the
    plant's); path: how the loop ran, ``fused``, ``compiled`` or ``eager``;
    plant_path: how the plant ran (``fused``, ``compiled``, and on the eager loop ``kernel`` or
    ``eager``: op by op); threads: CPU threads used; fallback: why the fused kernel did not run (None when
    it did or was not asked for); kernel: the fused kernel ``built`` for this run or ``cached``
    (None on the other paths); interrupted: the run stopped early at ``stop``'s request, after
    ``num_samples`` samples; state: the components' per-seed state at the end, (B, ...) each,
    keyed ``<kind>.<name>`` ({} without; :mod:`neurosmc.simulation.component_state`): what a
    next run's components resume from (``simulate(initial_state=)``; the learning rule's memory,
    the seeds' divergence and the sample count are not part of it)."""

    q: torch.Tensor
    qd: torch.Tensor
    diverged: torch.Tensor
    diverged_at: torch.Tensor
    num_samples: int
    wall_time_s: float
    setup_time_s: float = 0.0
    plant_path: str = "eager"
    path: str = "eager"
    threads: int = 1
    fallback: str | None = None
    kernel: str | None = None
    interrupted: bool = False
    state: dict[str, torch.Tensor] = dataclasses.field(default_factory=dict)


def _initial_state(value: torch.Tensor, batch: int, n: int, dtype, device) -> torch.Tensor:
    value = torch.as_tensor(value, dtype=dtype, device=device)
    if value.shape == (n,):
        value = value.expand(batch, n)
    if value.shape != (batch, n):
        raise ValueError(f"initial state must have shape ({n},) or ({batch}, {n}), got {tuple(value.shape)}")
    return value.clone()


def _plant_integrator(plant: Plant, settings: SimulationSettings, q: torch.Tensor, qd: torch.Tensor,
                      continuous: dict[str, torch.Tensor]):
    """(q, qd, tau) -> (q, qd) after one control period with tau held: ``substeps`` steps of the
    integrator; with the plant's ``continuous`` state (a friction model's, name -> (B, ...)),
    (q, qd, tau, y) -> (q, qd, y), y integrated with the arm. On the CPU with
    ``settings.plant_kernel``, one generated kernel of the period
    (:class:`~neurosmc.simulation.fused_loop.plant_period.PlantPeriodKernel`) where the plant
    can be generated, else op by op. Returns (the function, how it runs: kernel, compiled, eager)."""
    if settings.backend == "compiled":
        if continuous:
            raise ValueError(compiled_plant_refusal(plant))
        return CompiledPlantIntegrator(plant, settings, q.shape[0]), "compiled"
    if settings.plant_kernel and plant.robot.device.type == "cpu":
        try:
            return PlantPeriodKernel(plant, settings, q.shape[0], continuous), "kernel"
        except (fused_loop.NotFusable, cpu_kernel.KernelBuildError):
            pass  # op by op: the same numbers, slower
    if continuous:
        with_state = INTEGRATORS_WITH_STATE[settings.integrator]

        def period_with_state(q, qd, tau, y):
            return integrate_with_state(with_state, lambda qq, qqd, yy: plant.rates(qq, qqd, tau, yy), q, qd, y,
                                        settings.plant_dt, settings.substeps)

        return period_with_state, "eager"
    step = INTEGRATORS[settings.integrator]

    def period(q, qd, tau):
        return integrate(step, lambda qq, qqd: plant.acceleration(qq, qqd, tau), q, qd, settings.plant_dt,
                         settings.substeps)

    return period, "eager"


def deferring(stop):
    """The context the loop runs in: ``stop.deferring()`` when ``stop`` has it (an entry script's
    signal handler then keeps a signal for the loop's next sample boundary, while outside the loop
    it stops the run at once), else nothing."""
    return stop.deferring() if hasattr(stop, "deferring") else contextlib.nullcontext()


def compiled_plant_refusal(plant: Plant) -> str:
    """Why the compiled plant alone (``sim.backend=compiled``) cannot run a plant with continuous state."""
    if plant.motor is not None or plant.load is not None:
        what = "the motor lag's" if plant.motor is not None else "an external torque's"
        return (f"sim.backend=compiled compiles the plant alone, which does not carry {what} state: "
                "sim.backend=eager runs it")
    return (f"sim.backend=compiled compiles the plant alone, which does not carry {type(plant.friction).__name__}'s "
            "state: sim.backend=fused fuses it, sim.backend=eager runs it")


def eager_threads(batch: int) -> int:
    """Threads for the eager loop: one below 4096 seeds (tiny tensor operations are slower on two
    threads than on one when the other core is busy), the available cores from there."""
    return 1 if batch < 4096 else cpu_kernel.available_cores()


def simulate(
    plant: Plant,
    reference: JointReference,
    controller,
    settings: SimulationSettings,
    q0: torch.Tensor,
    qd0: torch.Tensor | None = None,
    batch: int | None = None,
    network: nn.Module | None = None,
    learning=None,
    observers: Sequence = (),
    progress: Callable[[int, int], None] | None = None,
    stop: Callable[[], bool] | None = None,
    initial_state: dict[str, torch.Tensor] | None = None,
) -> SimulationResult:
    """Run the closed loop for ``settings.num_samples`` control samples.

    Args:
        plant: robot dynamics and friction.
        reference: desired trajectory with at least ``settings.num_samples`` samples.
        controller: SMC or neuro-SMC (any controller of the protocol in :mod:`neurosmc.control`).
        settings: timing and the execution path.
        q0, qd0: initial state, (n,) shared or (B, n) per seed; qd0 defaults to zero.
        batch: B; defaults to the network's seed count, or q0's leading size, or 1.
        network: the compensator (parameters and buffers with leading dimension B).
        learning: the online rule; None keeps the network fixed.
        observers: see the samples (metrics, recorders, loggers; see :mod:`neurosmc.simulation.observers`).
        progress: called as progress(k, num_samples) as samples complete: on the eager loop about a
            hundred times over the run, on the fused kernel after each of its calls (the first
            after one sample, then about every quarter of a second).
        stop: asked at every sample boundary the loop can stop at (every sample on the eager loop,
            between the fused kernel's calls, which then last about a quarter of a second): True
            ends the run there, every observer and the network holding the samples done. When it
            also has ``deferring()``, the loop runs inside that context (:func:`deferring`).
        initial_state: the components' state to start from (a previous run's ``result.state``: its
            components resume where they were), else what each declares
            (:mod:`neurosmc.simulation.component_state`). The rest starts afresh: the samples count
            from 0 (give the reference from where the last run ended,
            ``JointReference.starting_at``), every seed is active, the rule's memory is zero.

    The network's parameters and the rule's memory after the run are written back into them.
    A component that changes its own attributes when called is refused before the first sample
    (:class:`~neurosmc.simulation.mutation.ComponentMutation`, a ``ValueError``).
    """
    robot = plant.robot
    n, dtype, device = robot.n_joints, robot.dtype, robot.device
    if learning is not None and network is None:
        raise ValueError("a learning rule needs a network")
    if batch is None:
        if network is not None:
            batch = next(network.parameters()).shape[0]
        elif torch.as_tensor(q0).dim() == 2:
            batch = torch.as_tensor(q0).shape[0]
        else:
            batch = 1
    num_samples = settings.num_samples
    if reference.num_samples < num_samples:
        raise ValueError(f"the reference has {reference.num_samples} samples, the run needs {num_samples}")
    reference = reference.to(dtype=dtype, device=device)
    q = _initial_state(q0, batch, n, dtype, device)
    qd = _initial_state(torch.zeros(n) if qd0 is None else qd0, batch, n, dtype, device)
    if plant.start is not None:  # each seed's own start off q0 (the plant's perturbation)
        offset, velocity = (_initial_state(x, batch, n, dtype, device) for x in plant.start)
        q, qd = q + offset, qd + velocity
    if not controller.uses_network:
        network = learning = None
    learning = learning_seeing_network(learning_seeing_plant(learning, plant), network)
    if component_state.declares_state(network):
        raise ValueError(f"{component_state.component_name(network)} (the network) declares a state "
                         f"(initial_state), which the loop carries for {', '.join(component_state.KINDS)} "
                         f"({component_state.PROTOCOL})")
    state = starting_state(controller, batch, n, dtype, device, initial_state, plant)
    for observer in observers:
        observer.start(num_samples, batch, n)

    setup = time.perf_counter()
    fallback = None
    if settings.backend in ("auto", "fused"):
        loop, fallback = fused_loop_or_reason(plant, reference, controller, settings, q, qd, network, learning,
                                              observers, state)
        if loop is not None:
            return _run_fused(loop, settings, progress, setup, stop)
        if settings.backend == "fused":
            raise FastPathError(f"sim.backend=fused: {fallback} (sim.backend=auto runs the eager loop instead)")
        warnings.warn(f"sim.backend=auto: {fallback}; running the eager loop", FastPathFallback, stacklevel=2)
    return _run_eager(plant, reference, controller, settings, q, qd, network, learning, observers, progress,
                      setup, fallback, stop, state)


APPLIED_WITHOUT_LIMIT = ("learning.torque=applied learns from the torque the actuator's limit lets through, and the "
                         "actuator has no limit: set actuator.effort, or learning.torque=commanded")


def learning_seeing_plant(learning, plant):
    """The rule as the run's actuator makes it: a rule learning from the applied torque
    (``torque=applied``) given the actuator's torque limit; any other rule as it is."""
    if learning is None or getattr(learning, "torque", "commanded") != "applied" or learning.effort is not None:
        return learning
    if plant.actuator is None or not plant.actuator.saturated:
        raise ValueError(APPLIED_WITHOUT_LIMIT)
    return learning.seeing_limit(plant.actuator.effort)


def learning_seeing_network(learning, network):
    """The rule bound to the run's network where it tunes the output layer apart
    (``seeing_network``: learning=lewis); any other rule as it is."""
    if learning is None or not hasattr(learning, "seeing_network") or learning.output is not None:
        return learning
    output = getattr(network, "output_layer", None)
    if output is None:
        raise ValueError(f"{type(learning).__name__} tunes the network's output layer apart, and "
                         f"{type(network).__name__} does not say which it is (a stacked network's output_layer)")
    return learning.seeing_network(output())


def starting_state(controller, batch: int, n: int, dtype, device, given: dict[str, torch.Tensor] | None = None,
                   plant: Plant | None = None) -> dict[str, torch.Tensor]:
    """The components' state a run starts from (the controller's, and the plant's sensor's,
    friction model's, actuator's and motor lag's): what each declares, or ``given`` (a previous
    run's final state) in its place, checked against the declaration: the same names and shapes."""
    parts = {"controller": controller}
    if plant is not None:
        parts.update(sensor=plant.sensor, friction=plant.friction, actuator=plant.actuator, motor=plant.motor,
                     disturbance=plant.disturbance, load=plant.load)
    declared = {key: value for kind, component in parts.items()
                for key, value in component_state.declared_state(kind, component, batch, n, dtype, device).items()}
    if given is None:
        return declared
    shapes = {k: tuple(v.shape) for k, v in given.items()}
    if shapes != {k: tuple(v.shape) for k, v in declared.items()}:
        raise ValueError(f"the state to resume from ({shapes or 'none'}) is not the state the components declare "
                         f"({component_state.describe(declared)}, B = {batch})")
    return {k: v.detach().to(dtype=dtype, device=device).clone() for k, v in given.items()}


def fused_loop_or_reason(plant: Plant, reference: JointReference, controller, settings: SimulationSettings,
                         q: torch.Tensor, qd: torch.Tensor, network=None, learning=None, observers: Sequence = (),
                         state: dict[str, torch.Tensor] | None = None
                         ) -> tuple[fused_loop.FusedClosedLoop | None, str | None]:
    """The fused kernel for these components (built, or loaded from the cache), or None and the
    one-line reason it cannot be: this torch, this plant, an operation of a component, a kernel that
    does not build, or any other failure while it is generated. q, qd: (B, n); the observers
    already started; state: the components' starting state (what they declare by default).
    ``ValueError`` for shapes the eager loop refuses too, and for a component that changes its own
    attributes when called (:class:`~neurosmc.simulation.mutation.ComponentMutation`)."""
    reason = torch_api.missing() or fused_loop.unsupported(plant)
    if reason is not None:
        return None, reason
    try:
        if state is None:
            state = starting_state(controller, q.shape[0], q.shape[1], q.dtype, q.device, plant=plant)
        return fused_loop.FusedClosedLoop(plant, reference, controller, settings, q, qd, network, learning,
                                          observers, unroll_limit=settings.unroll_limit, state=state), None
    except (fused_loop.NotFusable, torch_api.KernelBuildError) as exc:
        return None, str(exc)
    except ValueError:  # shapes the eager loop refuses too: the user's error, not the kernel's
        raise
    except Exception as exc:  # the generation itself failed: the eager loop still runs the same code
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        return None, (f"the fused kernel could not be generated for these components ({type(exc).__name__}"
                      f"{': ' + first if first else ''})")


def _run_fused(loop: fused_loop.FusedClosedLoop, settings: SimulationSettings, progress,
               setup: float, stop=None) -> SimulationResult:
    threads = settings.num_threads or loop.threads()
    start = time.perf_counter()
    try:
        with deferring(stop):
            done = loop.run(progress, threads, stop)
    finally:  # the weights learned so far reach the network even if an observer raises
        loop.write_back()
    wall = time.perf_counter() - start
    active = loop.active
    return SimulationResult(q=loop.q, qd=loop.qd, diverged=~active, diverged_at=loop.diverged_at,
                            num_samples=done, wall_time_s=wall, setup_time_s=start - setup,
                            plant_path="fused", path="fused", threads=threads, kernel=loop.kernel,
                            interrupted=done < settings.num_samples, state=loop.component_state())


class _Threads:
    """torch's thread count set for the duration of the eager loop, then restored."""

    def __init__(self, threads: int):
        self.threads = threads

    def __enter__(self):
        self.before = torch.get_num_threads()
        if self.threads != self.before:
            torch.set_num_threads(self.threads)
        return self

    def __exit__(self, *exc):
        if torch.get_num_threads() != self.before:
            torch.set_num_threads(self.before)


def _run_eager(plant, reference, controller, settings, q, qd, network, learning, observers, progress,
               setup, fallback, stop=None, held=None) -> SimulationResult:
    batch, n = q.shape
    threads = settings.num_threads or eager_threads(batch)
    report_every = max(1, settings.num_samples // 100)  # about a hundred progress reports
    accumulators = [o for o in observers if obs.kind(o) == "accumulator"]
    taps = [(o, o.tap()) for o in observers if obs.kind(o) == "tap"]
    watchers = [o for o in observers if obs.kind(o) == "sample"]
    sums = [o.initial_state(batch, n, dtype=torch.float64, device=q.device) for o in accumulators]
    params = {} if network is None else {k: p.detach().clone() for k, p in network.named_parameters()}
    memory = {} if learning is None else learning.initial_memory(params)
    active = torch.ones(batch, dtype=torch.bool, device=q.device)
    diverged_at = torch.full((batch,), -1, dtype=torch.long, device=q.device)
    gains = stability.controller_gains(controller, n, q.dtype, q.device)
    held = dict(held or {})
    with torch.no_grad(), _Threads(threads):
        refuse_mutation(plant, reference, controller, network, learning, q, qd, params, memory, active, held)
        continuous = component_state.continuous(held)  # integrated with the arm
        integrate, plant_path = _plant_integrator(plant, settings, q, qd, continuous)
        done = 0
        switch, changed = plant.change_sample(settings.dt), plant.changed()
        if switch is not None:  # the arm changes at sample `switch` (a payload step)
            integrate_changed = _plant_integrator(changed, settings, q, qd, continuous)[0]
        start = time.perf_counter()
        try:
            with deferring(stop):
                for k in range(settings.num_samples):
                    after = switch is not None and k >= switch
                    now = changed if after else plant
                    q_d, qd_d = reference.q[k], reference.qd[k]
                    q_seen, qd_seen, sensed = plant.measured(q, qd, k, held)  # the sensor's noise, if any
                    out = control_sample(controller, network, learning, q_seen, qd_seen, q_d, qd_d, reference.qdd[k],
                                         params, memory, active, held)
                    tau, saturated, driven = plant.actuated(out.control.tau, held)  # delay, rate limit, saturation
                    white = None if plant.disturbance is None or plant.disturbance.white is None else \
                        plant.disturbance.white.sample(k).to(tau)
                    external, disturbed = (None, {}) if plant.disturbance is None else plant.external_torque(
                        torch.tensor(float(k), dtype=tau.dtype), tau, held, white)
                    # the external torque, held over the period with the arm after the motors (observers see
                    # the state the sample started with, as the fused kernel shows it)
                    loaded = held if external is None else {**held, "load.torque": external}
                    if observers:
                        norms = (None, None) if learning is None else learning.norms(out.params, out.memory)
                        sample = Sample(
                            index=k, time=k * settings.dt, q=q, qd=qd, q_d=q_d, qd_d=qd_d, e=out.e, ed=out.ed,
                            control=out.control, q_n=out.q_n, position=plant.end_effector_position(q),
                            position_d=None if reference.position is None else reference.position[k],
                            active=active, update_norm=norms[0], weight_norm=norms[1], qdd_d=reference.qdd[k],
                            state=held, saturated=saturated, external=external,
                            applied=None if plant.actuator is None else held.get("motor.torque", tau),
                            stability=None if gains is None else functools.partial(
                                _stability, now, q, qd, reference.qdd[k], out, gains, loaded, tau),
                        )
                        for i, observer in enumerate(accumulators):
                            sums[i] = observer.accumulate(sums[i], sample)
                        for observer, tap in taps:
                            if k % tap.every == 0:
                                observer.on_records(obs.records_from_sample(sample, tap, settings.dt))
                        for observer in watchers:
                            observer.on_sample(sample)
                    period = integrate_changed if after else integrate
                    if continuous:
                        q_next, qd_next, integrated = period(q, qd, tau, {k: loaded[k] for k in continuous})
                    else:
                        (q_next, qd_next), integrated = period(q, qd, tau), {}
                    q, qd, active, diverged_at, learned, held = advance(
                        q, qd, q_next, qd_next, active, diverged_at, k, settings.divergence_velocity,
                        learned_state(params, memory), learned_state(out.params, out.memory), held,
                        {**sensed, **out.state, **driven, **disturbed, **integrated})
                    params, memory = prefixed(learned, "param."), prefixed(learned, "memory.")
                    done = k + 1
                    if progress is not None and (k % report_every == 0 or k == settings.num_samples - 1):
                        progress(k + 1, settings.num_samples)
                    if stop is not None and done < settings.num_samples and stop():
                        break
        finally:  # what was learned and accumulated so far reaches its owners even if an observer raises
            for observer, state in zip(accumulators, sums, strict=True):
                observer.finish(state)
            if network is not None:
                for name, p in network.named_parameters():
                    p.copy_(params[name])
                if learning is not None:
                    learning.restore(network, memory)
    wall = time.perf_counter() - start
    return SimulationResult(q=q.clone(), qd=qd.clone(), diverged=~active, diverged_at=diverged_at,
                            num_samples=done, wall_time_s=wall, setup_time_s=start - setup,
                            plant_path=plant_path, path="compiled" if plant_path == "compiled" else "eager",
                            threads=threads, fallback=fallback, interrupted=done < settings.num_samples,
                            state={k: v.clone() for k, v in held.items()})


def refuse_mutation(plant: Plant, reference: JointReference, controller, network, learning, q, qd, params, memory,
                    active, state) -> None:
    """The first sample's components run twice on the same inputs (the controller, the network and
    its rule; the sensor; the friction): a component whose attributes the second call changes is
    refused (:func:`neurosmc.simulation.mutation.refuse_mutation`). Nothing of the run is changed."""
    def sample():
        q_seen, qd_seen, _ = plant.measured(q, qd, 0, state)
        out = control_sample(controller, network, learning, q_seen, qd_seen, reference.q[0], reference.qd[0],
                             reference.qdd[0], params, memory, active, state)
        plant.net_torque_and_rates(q, qd, out.control.tau, state)
        return out

    components = {"controller": controller, "network": network, "learning": learning, "sensor": plant.sensor,
                  "friction": plant.friction}
    try:
        out = mutation.refuse_mutation(sample, components)
    except RuntimeError as exc:
        site = data_dependent_site(exc)
        if site is None:
            raise
        names = " / ".join(component_state.component_name(c) for c in (controller, network) if c is not None)
        raise ValueError(branches_message(names, site)) from None
    if out.q_n is not None:
        u = network_input(controller, reference.q[0].expand_as(q), reference.qd[0].expand_as(q),
                          reference.qdd[0].expand_as(q), out.e, out.ed, state)
        fused_loop.refuse_non_finite(network, out.q_n, u, "at the first sample")


def _stability(plant, q, qd, qdd_d, out, gains, state=None, tau=None) -> dict[str, torch.Tensor]:
    """A sample's stability quantities (:mod:`neurosmc.simulation.stability`), q̈ the plant's
    acceleration at the sample under the torque it integrates (``tau``: the actuator's, by default
    the controller's; with its friction's and motor's state, if any)."""
    c = out.control
    qdd = plant.rates(q, qd, c.tau if tau is None else tau, state)[0]
    return stability.stability_quantities(plant.robot.model, q, qd, qdd, qdd_d, out.ed, c.surface, c.switching,
                                          *gains)
