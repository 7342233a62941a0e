"""The batched closed loop: B seeds stepped as one tensor program.

At every control sample k (t = k dt):
  1. errors e = q_d − q, ė = q̇_d − q̇ (eq. 2);
  2. the network (if any) maps its input to q_n;
  3. the controller computes τ (eq. 17 or 20), held over the sample (zero-order hold);
  4. the learning rule updates the network once (eqs. 22–26), never inside integrator stages;
  5. observers see the sample;
  6. the plant is integrated over dt in ``substeps`` steps;
  7. seeds whose state is not finite or too fast are marked diverged and frozen.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Callable, Sequence
from typing import Protocol

import torch
from torch import nn

from neurosmc.control import ControlOutput, SlidingModeController
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.simulation import fused_loop
from neurosmc.simulation.compiled_plant import CompiledPlantIntegrator
from neurosmc.simulation.integrators import INTEGRATORS
from neurosmc.simulation.plant import Plant
from neurosmc.simulation.settings import SimulationSettings
from neurosmc.trajectories import JointReference


@dataclasses.dataclass(frozen=True)
class Sample:
    """What observers see at control sample k (tensors (B, n) unless noted).

    time: t_k in seconds; q, qd: state; q_d, qd_d: desired; e, ed: errors; control: the
    controller's output (τ, v, switching term, s); q_n: network output or None;
    position: (B, 3) end effector; position_d: (3,) desired end effector or None;
    active: (B,) bool, False for diverged seeds; update_norm, weight_norm: (B,) norms of Δw and
    of the weights after this sample's update, or None without learning.
    """

    index: int
    time: float
    q: torch.Tensor
    qd: torch.Tensor
    q_d: torch.Tensor
    qd_d: torch.Tensor
    e: torch.Tensor
    ed: torch.Tensor
    control: ControlOutput
    q_n: torch.Tensor | None
    position: torch.Tensor
    position_d: torch.Tensor | None
    active: torch.Tensor
    update_norm: torch.Tensor | None
    weight_norm: torch.Tensor | None = None


class Observer(Protocol):
    """Sees every control sample; must not modify the tensors it is given."""

    def start(self, num_samples: int, batch: int, n_joints: int) -> None: ...
    def on_sample(self, sample: Sample) -> None: ...


@dataclasses.dataclass
class SimulationResult:
    """q, qd: (B, n) final state; diverged: (B,) bool; diverged_at: (B,) sample index or -1;
    num_samples: control samples run; wall_time_s: seconds spent in the loop; setup_time_s:
    seconds spent before it preparing the plant (tracing it, or compiling it on the fast path);
    plant_path: how the plant ran, ``eager``, ``traced``, or on the fast path ``fused`` (the whole
    loop as one generated kernel) or ``compiled`` (the plant alone, for components the fused loop
    does not know)."""

    q: torch.Tensor
    qd: torch.Tensor
    diverged: torch.Tensor
    diverged_at: torch.Tensor
    num_samples: int
    wall_time_s: float
    setup_time_s: float = 0.0
    plant_path: str = "eager"


def _initial_state(value: torch.Tensor, batch: int, n: int, dtype, device) -> torch.Tensor:
    value = torch.as_tensor(value, dtype=dtype, device=device)
    if value.shape == (n,):
        value = value.expand(batch, n)
    if value.shape != (batch, n):
        raise ValueError(f"initial state must have shape ({n},) or ({batch}, {n}), got {tuple(value.shape)}")
    return value.clone()


def _plant_integrator(plant: Plant, settings: SimulationSettings, q: torch.Tensor, qd: torch.Tensor):
    """(q, qd, tau) -> (q, qd) after one control period with tau held: ``substeps`` steps of the
    integrator. Traced into a TorchScript graph when ``settings.trace_plant`` (shapes fixed for the
    run; the plant's parameters become constants of the graph)."""
    if settings.fast:
        return CompiledPlantIntegrator(plant, settings, q.shape[0]), "compiled"
    step = INTEGRATORS[settings.integrator]
    h, substeps = settings.plant_dt, settings.substeps

    def integrate(q, qd, tau):
        def accel(qq, qqd):
            return plant.acceleration(qq, qqd, tau)

        for _ in range(substeps):
            q, qd = step(accel, q, qd, h)
        return q, qd

    if not settings.trace_plant or not hasattr(torch.jit, "trace"):
        return integrate, "eager"
    plant.acceleration(q, qd, torch.zeros_like(q))  # fill the model's cached constants outside the trace
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the tracer's deprecation notice
        return torch.jit.trace(integrate, (q, qd, torch.zeros_like(q)), check_trace=False), "traced"


def simulate(
    plant: Plant,
    reference: JointReference,
    controller: SlidingModeController,
    settings: SimulationSettings,
    q0: torch.Tensor,
    qd0: torch.Tensor | None = None,
    batch: int | None = None,
    network: nn.Module | None = None,
    learning: MomentumFeedbackLearning | None = None,
    observers: Sequence[Observer] = (),
    progress: Callable[[int, int], None] | None = None,
) -> SimulationResult:
    """Run the closed loop for ``settings.num_samples`` control samples.

    Args:
        plant: robot dynamics and friction.
        reference: desired trajectory with at least ``settings.num_samples`` samples.
        controller: SMC or neuro-SMC; neuro-SMC needs ``network``.
        settings: timing.
        q0, qd0: initial state, (n,) shared or (B, n) per seed; qd0 defaults to zero.
        batch: B; defaults to the network's seed count, or q0's leading size, or 1.
        network: the compensator (parameters with leading dimension B), for neuro-SMC.
        learning: the online rule; None keeps the network fixed.
        observers: see every sample (metrics, recorders, loggers).
        progress: called as progress(k, num_samples) about a hundred times over the run.
    """
    robot = plant.robot
    n, dtype, device = robot.n_joints, robot.dtype, robot.device
    if controller.uses_network and network is None:
        raise ValueError(f"{type(controller).__name__} needs a network")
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
    use_network = network is not None and controller.uses_network
    if learning is not None and use_network:
        learning.reset(network)

    limit = settings.divergence_velocity
    active = torch.ones(batch, dtype=torch.bool, device=device)
    diverged_at = torch.full((batch,), -1, dtype=torch.long, device=device)
    for obs in observers:
        obs.start(num_samples, batch, n)
    report_every = max(1, num_samples // 100)

    setup = time.perf_counter()
    if settings.fast and settings.fuse:
        used_network, used_learning = (network, learning) if use_network else (None, None)
        reason = fused_loop.unsupported(plant, controller, used_network, used_learning)
        if reason is None:
            loop = fused_loop.FusedClosedLoop(plant, reference, controller, settings, q, qd, used_network,
                                              used_learning)
            return _run_fused(loop, reference, settings, observers, progress, report_every, setup)
        warnings.warn(f"sim.fast: {reason}; the plant alone is compiled, the rest runs eagerly", stacklevel=2)
    with torch.inference_mode():
        integrate, plant_path = _plant_integrator(plant, settings, q, qd)
    start = time.perf_counter()
    # The plant and controller run in inference mode (cheaper per op); only the network's forward
    # pass and its update leave it, on plain copies of their inputs.
    with torch.inference_mode():
        for k in range(num_samples):
            q_d, qd_d = reference.q[k], reference.qd[k]
            e, ed = q_d - q, qd_d - qd
            q_n = update_norm = weight_norm = None
            if use_network:
                u = controller.network_input(q_d.expand(batch, n), qd_d.expand(batch, n),
                                             reference.qdd[k].expand(batch, n), e, ed)
                with torch.inference_mode(False), torch.enable_grad():
                    q_n_graph = network(u.clone())
                    q_n = q_n_graph.detach()
                out = controller(e, ed, q_n)
                if learning is not None:
                    kc, _ = controller.gains(n, dtype, device)
                    with torch.inference_mode(False):
                        learning.step(network, q_n_graph, (kc * out.feedback).clone(), active.clone())
                    update_norm, weight_norm = learning.last_update_norm, learning.last_weight_norm
            else:
                out = controller(e, ed)
            tau = out.tau
            if observers:
                sample = Sample(
                    index=k, time=k * settings.dt, q=q, qd=qd, q_d=q_d, qd_d=qd_d, e=e, ed=ed, control=out,
                    q_n=q_n, position=plant.end_effector_position(q),
                    position_d=None if reference.position is None else reference.position[k],
                    active=active, update_norm=update_norm, weight_norm=weight_norm,
                )
                for obs in observers:
                    obs.on_sample(sample)

            q_next, qd_next = integrate(q, qd, tau)
            healthy = (
                torch.isfinite(q_next).all(-1) & torch.isfinite(qd_next).all(-1) & (qd_next.abs() <= limit).all(-1)
            )
            newly = active & ~healthy
            if bool(newly.any()):
                diverged_at[newly] = k
                active = active & healthy
            keep = active[:, None]
            q = torch.where(keep, q_next, q)
            qd = torch.where(keep, qd_next, qd)
            if progress is not None and (k % report_every == 0 or k == num_samples - 1):
                progress(k + 1, num_samples)
    wall = time.perf_counter() - start
    # clones outside inference mode: ordinary tensors for the caller
    return SimulationResult(q=q.clone(), qd=qd.clone(), diverged=~active.clone(), diverged_at=diverged_at.clone(),
                            num_samples=num_samples, wall_time_s=wall, setup_time_s=start - setup,
                            plant_path=plant_path)


def _run_fused(loop: fused_loop.FusedClosedLoop, reference: JointReference, settings: SimulationSettings,
               observers: Sequence[Observer], progress, report_every: int, setup: float) -> SimulationResult:
    """The loop of :func:`simulate` on the fused kernel: one call per sample when observers
    watch (each sees what the kernel recorded), else one call per progress report, or one call
    for the whole run without a progress callback."""
    num_samples = settings.num_samples
    start = time.perf_counter()
    try:
        _fused_samples(loop, reference, settings, observers, progress, num_samples, report_every)
    finally:  # the weights learned so far reach the network even if an observer raises
        loop.write_back()
    wall = time.perf_counter() - start
    active = loop.active
    return SimulationResult(q=loop.q, qd=loop.qd, diverged=~active, diverged_at=loop.diverged_at,
                            num_samples=num_samples, wall_time_s=wall, setup_time_s=start - setup,
                            plant_path="fused")


def _fused_samples(loop, reference, settings, observers, progress, num_samples: int, report_every: int):
    """Advance the kernel over the run, building each observed sample from what it recorded."""
    k = 0
    with torch.inference_mode():
        while k < num_samples:
            if observers:
                out = loop.run(k, 1, record=True)
                control = ControlOutput(tau=out.tau, feedback=out.feedback, switching=out.switching,
                                        surface=out.surface)
                sample = Sample(
                    index=k, time=k * settings.dt, q=out.q, qd=out.qd, q_d=reference.q[k], qd_d=reference.qd[k],
                    e=out.e, ed=out.ed, control=control, q_n=out.q_n, position=out.position,
                    position_d=None if reference.position is None else reference.position[k],
                    active=out.active, update_norm=out.update_norm, weight_norm=out.weight_norm,
                )
                for obs in observers:
                    obs.on_sample(sample)
                count = 1
            elif progress is None:
                count = num_samples
                loop.run(k, count)
            else:  # up to the next sample at which simulate reports progress (1, 1 + every, ..., T)
                count = min(report_every - (k - 1) % report_every if k else 1, num_samples - k)
                loop.run(k, count)
            k += count
            if progress is not None and ((k - 1) % report_every == 0 or k == num_samples):
                progress(k, num_samples)
