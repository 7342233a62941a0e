"""Runs of one configuration over B seeds, and the paper's SMC-against-neuro-SMC comparison.

Components come in already built (the entry scripts in ``experiments/`` build them from Hydra
configs); nothing here reads global state, the working directory or Hydra's run directory.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence

import torch

from neurosmc.codegen.capture import branches_message, data_dependent_site
from neurosmc.control import NeuroSlidingModeController, SlidingModeController
from neurosmc.metrics import TrackingMetrics
from neurosmc.metrics.band import switching_band
from neurosmc.metrics.statistics import summarize
from neurosmc.metrics.track import track_summary
from neurosmc.networks import learned_parameters
from neurosmc.networks.stacked import stacked, takes
from neurosmc.robot import JointFriction, RigidBodyRobot
from neurosmc.simulation import (
    Observer,
    Plant,
    PlantChange,
    SeedSubset,
    SensorNoise,
    SimulationResult,
    SimulationSettings,
    TrajectoryRecorder,
    draw_perturbations,
    fused_loop_or_reason,
    simulate,
)
from neurosmc.simulation.closed_loop import compiled_plant_refusal, starting_state
from neurosmc.simulation.component_state import continuous, describe
from neurosmc.simulation.perturbations import Amount, is_on, per_seed_amount
from neurosmc.trajectories import CartesianPath, JointReference, joint_reference_from_cartesian

MAX_SEEDS = 1 << 22  # seeds in one batch (4 M): past that, split the run into jobs of a sweep over seed
NetworkFactory = Callable[..., torch.nn.Module]  # (n_inputs=, n_outputs=[, input_range=]) -> one seed's module


def seed_list(seed: int, num_seeds: int) -> list[int]:
    """Seeds seed, seed+1, ..., seed+B-1: seed b of a B-seed run is a one-seed run with seed+b."""
    if not 1 <= num_seeds <= MAX_SEEDS:
        raise ValueError(f"num_seeds must be between 1 and {MAX_SEEDS} (one batch), got {num_seeds}")
    return [int(seed) + b for b in range(num_seeds)]


def build_reference(robot: RigidBodyRobot, path: CartesianPath, settings: SimulationSettings, q0,
                    singular_tolerance: float = 1e-3) -> JointReference:
    """The desired trajectory on the control grid.

    A Cartesian path is mapped by inverse kinematics on the branch of q0; a joint-space one (with a
    ``joint_motion(t, q0)`` method) is taken as is, its end-effector path by forward kinematics.
    Always computed in float64 on the CPU (inverse kinematics to 1e-12 needs it); the simulation
    casts the reference to the run's dtype and device. ``singular_tolerance`` (m/rad): a Cartesian
    path whose position Jacobian's smallest singular value falls below it is refused.
    """
    if robot.dtype != torch.float64 or robot.device.type != "cpu":
        robot = robot.like(torch.float64, "cpu")
    q0 = torch.as_tensor(q0).detach().to(dtype=torch.float64, device="cpu")
    time = settings.control_times()
    if hasattr(path, "joint_motion"):
        q, qd, qdd = path.joint_motion(time, q0)
        return JointReference(time=time, q=q, qd=qd, qdd=qdd, position=robot.end_effector_position(q))
    return joint_reference_from_cartesian(robot, path, time, q0, singular_tolerance=singular_tolerance)


def build_plant(
    robot: RigidBodyRobot,
    friction: JointFriction | None,
    seeds: Sequence[int],
    friction_scale_std: Amount = 0.0,
    payload_mass_max: Amount = 0.0,
    mass_scale_std: Amount = 0.0,
    friction_coefficient_std: Amount = 0.0,
    payload_step_mass_max: Amount = 0.0,
    payload_step_time: float = 5.0,
    sensor_noise_q: Amount = 0.0,
    sensor_noise_qd: Amount = 0.0,
    link_mass_scale_std: Amount = 0.0,
    start_offset_std: Amount = 0.0,
    start_velocity_std: Amount = 0.0,
    actuator=None,
    encoder=None,
    disturbance=None,
) -> Plant:
    """The plant, with per-seed friction scale, per-joint friction coefficients, link mass scale (one
    for every link, and each link's own), payload and a payload step (an extra payload from
    ``payload_step_time`` seconds on) and a starting state off q0 (an offset of the angles, a
    starting velocity) when those are switched on (:func:`~neurosmc.simulation.draw_perturbations`),
    and seeded sensor noise of those standard deviations on the measured q and q̇
    (:class:`~neurosmc.simulation.SensorNoise`).
    Every amount but the step's time is a number or one per seed ((B,), a grid's cells).
    ``actuator``: its drives (:class:`~neurosmc.simulation.actuators.Actuator`), None for ideal ones;
    ``encoder``: the sensor (:class:`~neurosmc.simulation.encoder.Encoder`, with the noise of these
    amounts), None for the noise alone; ``disturbance``: external joint torques
    (:class:`~neurosmc.simulation.disturbances.Disturbance`), None for none."""
    sensor = encoder
    for name, value in (("sensor_noise_q", sensor_noise_q), ("sensor_noise_qd", sensor_noise_qd)):
        per_seed_amount(name, value, len(seeds))  # a negative, NaN or wrongly sized one refused in one line
    if encoder is None and (is_on(sensor_noise_q) or is_on(sensor_noise_qd)):
        sensor = SensorNoise(seeds, robot.n_joints, sensor_noise_q, sensor_noise_qd)
    perturb = draw_perturbations(seeds, friction_scale_std, payload_mass_max, mass_scale_std,
                                 friction_coefficient_std, payload_step_mass_max, robot.n_joints, link_mass_scale_std,
                                 start_offset_std, start_velocity_std)
    change, start = None, None
    if perturb is not None:
        if is_on(link_mass_scale_std):  # each link its own, on the common scale
            common = perturb.mass_scale[:, None] if is_on(mass_scale_std) else 1.0
            robot = robot.with_mass_scale(common * perturb.link_scale)
        elif is_on(mass_scale_std):
            robot = robot.with_mass_scale(perturb.mass_scale)
        if is_on(payload_mass_max):
            robot = robot.with_payload(perturb.payload_mass)
        like = {"dtype": robot.dtype, "device": robot.device}
        if friction is not None and (is_on(friction_scale_std) or is_on(friction_coefficient_std)):
            common = perturb.friction_scale.to(**like)  # (B, 1)
            if is_on(friction_coefficient_std):  # and each joint's coefficients their own, (B, n)
                friction = friction.scaled(common * perturb.viscous_scale.to(**like),
                                           common * perturb.coulomb_scale.to(**like))
            else:
                friction = friction.scaled(common)
        if is_on(payload_step_mass_max):  # on top of the seed's payload (payloads compose)
            change = PlantChange(float(payload_step_time), robot.with_payload(perturb.payload_step))
        if is_on(start_offset_std) or is_on(start_velocity_std):
            start = (perturb.start_offset.to(**like), perturb.start_velocity.to(**like))
    return Plant(robot, friction, change, sensor, actuator, disturbance, start)


@dataclasses.dataclass
class RunOutput:
    """metrics: JSON-ready document (see :func:`metrics_document`); recording: recorder data of
    the recorded seeds; result: the simulation's final state and divergence."""

    metrics: dict
    recording: dict[str, torch.Tensor]
    result: SimulationResult


def execution(result: SimulationResult) -> dict:
    """How a run executed: the path (``fused``, ``compiled`` or ``eager``), the loop's threads and
    the seconds spent building the fused kernel (capturing, generating and compiling it, or
    loading it from the cache), or tracing or compiling the plant; ``kernel``: whether the fused
    kernel was ``built`` for this run or ``cached``; ``fallback`` says why ``backend="auto"`` ran the
    eager loop."""
    out = {"path": result.path, "threads": result.threads, "build_s": round(result.setup_time_s, 4)}
    if result.kernel is not None:
        out["kernel"] = result.kernel  # built for this run, or loaded from the cache
    if result.fallback is not None:
        out["fallback"] = result.fallback
    return out


def metrics_document(summary: dict, diverged: torch.Tensor, result: SimulationResult,
                     diverged_at: torch.Tensor | None = None, track: dict | None = None) -> dict:
    """The run's metrics; ``track``: :func:`~neurosmc.metrics.track.track_summary` of its seeds;
    a run stopped early is marked ``"interrupted": true`` with the samples it ran (its metrics are
    those samples')."""
    out = {"num_seeds": int(diverged.numel()), "diverged": int(diverged.sum()), **summary,
           "wall_time_s": result.wall_time_s, "execution": execution(result)}
    if track is not None:
        out["track"] = track
    if bool(diverged.any()) and diverged_at is not None:  # the sample each caught seed diverged at
        out["diverged_at"] = [int(k) if bad else None for k, bad in
                              zip(diverged_at.tolist(), diverged.tolist(), strict=True)]
    nulls = null_reasons(summary, bool(diverged.any()))
    if nulls:
        out["nulls"] = nulls
    if result.interrupted:
        out.update(interrupted=True, samples_done=result.num_samples)
    return out


_NULL_BY_DESIGN = {
    "sliding_condition_fraction": "a seed whose sliding surface never left metrics.sliding_band has no fraction",
}


def null_reasons(summary: dict, diverged: bool) -> dict[str, str]:
    """Why a metric holds nulls (metrics never hold NaN or inf): {metric: reason}."""
    out = {}
    for name, stat in summary.items():
        if not isinstance(stat, dict) or "per_seed" not in stat:
            continue
        values = stat["per_seed"]
        flat = [v for row in values for v in (row if isinstance(row, list) else [row])]
        if None not in flat and stat.get("mean") is not None:
            continue
        reasons = []
        if diverged:
            reasons.append("seeds that diverged are left out (diverged_at)")
        if name in _NULL_BY_DESIGN:
            reasons.append(_NULL_BY_DESIGN[name])
        out[name] = "; ".join(reasons) or "not a finite number"
    return out


def seeds_track(metrics: TrackingMetrics, result: SimulationResult, dt: float,
                seeds: slice = slice(None)) -> dict:
    """Which of ``seeds`` (a slice of the batch) diverged or went off track, and from when."""
    per_seed = metrics.per_seed()
    on_track = per_seed["on_track"][seeds] if "on_track" in per_seed else None
    diverged_time = result.diverged_at[seeds].cpu().to(torch.float64) * dt
    return track_summary(result.diverged[seeds], diverged_time, on_track, metrics.left_track_time()[seeds])


def network_input_range(controller, reference: JointReference) -> torch.Tensor:
    """(2, I): the lowest and highest value of each network input over the reference trajectory,
    with zero tracking errors (and a stateful controller's starting state): what a factory taking
    ``input_range`` is given."""
    from neurosmc.simulation import component_state
    from neurosmc.simulation.control_sample import network_input

    q_d, qd_d, qdd_d = reference.q, reference.qd, reference.qdd
    state = component_state.declared_state("controller", controller, q_d.shape[0], q_d.shape[1], q_d.dtype,
                                           q_d.device)
    u = network_input(controller, q_d, qd_d, qdd_d, torch.zeros_like(q_d), torch.zeros_like(q_d), state)
    return torch.stack([u.min(0).values, u.max(0).values]).to(torch.float64)


FACTORY_ARGUMENTS = ("n_inputs", "n_outputs")  # what a network factory is given, once per seed
OPTIONAL_ARGUMENTS = ("input_range",)  # given only to a factory that names them


def factory_name(factory) -> str:
    """``my_networks.fourier.FourierFeatures`` for a class, a function or a partial of one."""
    target = getattr(factory, "func", factory)
    return f"{getattr(target, '__module__', '')}.{getattr(target, '__qualname__', type(target).__name__)}".lstrip(".")


def _checked_call(factory, given: dict):
    """``factory(**given)``, after checking that it takes every keyword; a factory that does not,
    or whose call raises TypeError (a keyword it passes on that its class lacks), is one
    ``ValueError`` line naming the argument."""
    for name in given:
        if not takes(factory, name):
            raise ValueError(f"the network factory {factory_name(factory)} does not take `{name}`, which the loop "
                             f"passes (a factory gets {', '.join(FACTORY_ARGUMENTS)} once per seed; "
                             f"{', '.join(OPTIONAL_ARGUMENTS)} only where named)")
    try:
        return factory(**given)
    except TypeError as exc:
        raise ValueError(f"the network factory {factory_name(factory)} failed when called with "
                         f"{', '.join(given)}: {str(exc).splitlines()[0]}") from None


def make_network(factory: NetworkFactory, controller, seeds: Sequence[int], robot: RigidBodyRobot,
                 reference: JointReference | None = None) -> torch.nn.Module:
    """The factory's network for these seeds (the network protocol, :mod:`neurosmc.networks`): the
    factory is called once per seed, under that seed's random state, for an ordinary single-seed
    module, and the copies are stacked seed first (:mod:`neurosmc.networks.stacked`). A factory
    that names ``input_range`` gets the inputs' range over ``reference``. A factory that does not
    take what the loop passes, or that asks for ``seeds`` (the batched form this protocol replaced),
    is a one-line ``ValueError``."""
    n = robot.n_joints
    if takes(factory, "seeds", by_name=True):
        raise ValueError(f"the network factory {factory_name(factory)} takes `seeds`: a network is one seed's "
                         f"ordinary module, built as factory({', '.join(FACTORY_ARGUMENTS)}) once per seed under "
                         "that seed's random state and stacked by the loop (neurosmc.networks)")
    extra = {}
    if reference is not None and takes(factory, "input_range", by_name=True):
        extra["input_range"] = network_input_range(controller, reference)

    def one_seed(**given):
        return _checked_call(factory, given)

    return stacked(one_seed, seeds, controller.input_size(n), n, robot.dtype, robot.device, **extra)


def check_components(plant: Plant, reference: JointReference, controller, q0,
                     network_factory: NetworkFactory | None = None, seed: int = 0) -> None:
    """One control sample of one seed at q0, eagerly, before anything is written or compiled: the
    sizes of the gains against the arm, and the network's inputs and outputs, fail here as one-line
    ``ValueError``s (a shape error of the components' own code too), and so does a component that
    changes its own attributes when called (:mod:`neurosmc.simulation.mutation`: the sample runs
    twice) or a state outside the protocol (:mod:`neurosmc.simulation.component_state`)."""
    from neurosmc.simulation import mutation
    from neurosmc.simulation.control_sample import control_sample

    robot = plant.robot
    n = robot.n_joints
    network = None
    if controller.uses_network and network_factory is not None:
        network = make_network(network_factory, controller, [seed], robot.like(robot.dtype, robot.device), reference)
    q = torch.as_tensor(q0, dtype=robot.dtype, device=robot.device).reshape(1, n)
    params = {} if network is None else {k: p.detach() for k, p in network.named_parameters()}
    ref = reference.to(dtype=robot.dtype, device=robot.device)
    state = starting_state(controller, 1, n, robot.dtype, robot.device, plant=plant)

    def sample():
        out = control_sample(controller, network, None, q, torch.zeros_like(q), ref.q[0], ref.qd[0], ref.qdd[0],
                             params, {}, torch.ones(1, dtype=torch.bool, device=robot.device), state)
        tau, _, _ = plant.actuated(out.control.tau, state)
        plant.net_torque_and_rates(q, torch.zeros_like(q), tau, state)
        return out

    try:
        with torch.no_grad():
            out = mutation.refuse_mutation(sample, {"controller": controller, "network": network,
                                                    "friction": plant.friction, "actuator": plant.actuator})
    except (RuntimeError, IndexError) as exc:  # a shape that does not fit, inside a component
        site = data_dependent_site(exc)
        if site is not None:  # an `if` on a tensor's value: named as such, with the user's line
            names = [type(controller).__name__, network_summary(network)["architecture"]]
            raise ValueError(branches_message(" / ".join(n for n in names if n is not None), site)) from None
        raise ValueError(f"{type(controller).__name__}"
                         f"{'' if network is None else ' / ' + type(network).__name__} does not fit the "
                         f"{n}-joint arm: {str(exc).splitlines()[0]}") from None
    if tuple(out.control.tau.shape) != (1, n):
        raise ValueError(f"{type(controller).__name__} gives torques of shape {tuple(out.control.tau.shape)[1:]} "
                         f"for a {n}-joint arm")


def network_summary(network) -> dict:
    """What metrics.json says of the network: its class and the parameters one seed learns."""
    return {"architecture": None if network is None else getattr(network, "architecture", type(network).__name__),
            "learned_parameters": learned_parameters(network)}


@dataclasses.dataclass(frozen=True)
class Slice:
    """A part of a batch that reports as a run of its own (:func:`run_slices`).

    Args:
        label: its name (``smc``, ``cell3``, the controller's).
        seeds: its seed values; the batch is the slices' seeds in order.
        learns: False runs its seeds at a learning rate of 0 (the comparison's SMC half: the
            network's weights stay at their initial zeros, so q_n = 0), its metrics and observers
            without the network's quantities.
        record: its seeds (indices into ``seeds``) whose trajectories are recorded.
        values: what sets it apart (a grid cell's swept values).
        observers: observers of its seeds alone (shown them as a batch of their own).
    """

    label: str
    seeds: tuple[int, ...]
    learns: bool = True
    record: tuple[int, ...] = (0,)
    values: Mapping[str, object] = dataclasses.field(default_factory=dict)
    observers: tuple = ()

    def observed_by(self, *observers) -> Slice:
        """This slice with more observers of its own."""
        return dataclasses.replace(self, observers=(*self.observers, *observers))


SHARED_RECORDS = ("time", "q_d", "position_d")  # the same for every seed of a recording


def sliced_learning(learning, slices: Sequence[Slice]):
    """The rule for the batch of ``slices``: ``learning`` itself, or where a slice does not learn
    (the comparison's SMC half) its ``per_seed_scaled`` copy at a rate of 0 on that slice's seeds."""
    if learning is None or all(part.learns for part in slices):
        return learning
    if not hasattr(learning, "per_seed_scaled"):
        raise ValueError(f"{type(learning).__name__} has no per_seed_scaled(scale): the comparison needs its "
                         "SMC half not to learn (a rate of 0 there)")
    # float64: a float32 η' would round 0.002
    return learning.per_seed_scaled(torch.cat([torch.full((len(part.seeds),), float(part.learns), dtype=torch.float64)
                                               for part in slices]))


def run_slices(
    plant_for: Callable[[Sequence[int]], Plant],
    reference: JointReference,
    controller,
    settings: SimulationSettings,
    q0,
    slices: Sequence[Slice],
    network_factory: NetworkFactory | None = None,
    learning=None,
    record_every: int = 1,
    observers: Sequence[Observer] = (),
    progress: Callable[[int, int], None] | None = None,
    metrics: TrackingMetrics | None = None,
    stop: Callable[[], bool] | None = None,
) -> tuple[list[RunOutput], SimulationResult]:
    """The slices as one batched simulation of all their seeds: one output per slice, each with
    the metrics of its seeds alone and the recording of its recorded seeds (the wall time is the
    joint run's), and the joint result.

    ``plant_for(seed_values)`` builds the plant of the batch's seed values; ``controller`` and
    ``learning`` act on the whole batch (a grid's numbers held per seed); ``observers`` see the
    whole batch, each slice's own only its seeds."""
    slices = list(slices)
    parts, start = [], 0
    for part in slices:
        parts.append(slice(start, start + len(part.seeds)))
        start += len(part.seeds)
    batch_seeds = [seed for part in slices for seed in part.seeds]
    plant = plant_for(batch_seeds)
    learning = sliced_learning(learning, slices)
    if not all(part.learns for part in slices) and network_factory is None:
        raise ValueError("the comparison needs a network for its neuro-SMC half (network=none runs SMC alone)")
    network = None
    if controller.uses_network and network_factory is not None:  # (without one: q_n absent, network=none)
        network = make_network(network_factory, controller, batch_seeds, plant.robot, reference)
    metrics = (metrics if metrics is not None else TrackingMetrics()).for_plant(plant)
    recorded = [p.start + i for part, p in zip(slices, parts, strict=True) for i in part.record]
    recorder = TrajectoryRecorder(tuple(recorded), record_every)
    whole = slice(0, len(batch_seeds))
    own = [o if p == whole and part.learns else SeedSubset(o, p, network=part.learns)
           for part, p in zip(slices, parts, strict=True) for o in part.observers]
    result = simulate(plant, reference, controller, settings, q0, batch=len(batch_seeds), network=network,
                      learning=learning if network is not None else None,
                      observers=[metrics, recorder, *observers, *own], progress=progress, stop=stop)
    band = switching_band(controller, plant.robot, reference.q, settings.dt, len(batch_seeds))
    outputs, column = [], 0
    for part, p in zip(slices, parts, strict=True):
        doc = metrics_document(metrics.summary(p), result.diverged[p], result, result.diverged_at[p],
                               seeds_track(metrics, result, settings.dt, p))
        every_seed = torch.ones(len(part.seeds), dtype=torch.bool)  # the setup's numbers, diverged or not
        doc.update({key: summarize(value[p], every_seed) for key, value in band.items()})
        doc["network"] = network_summary(network if part.learns else None)
        columns = slice(column, column + len(part.record))
        column += len(part.record)
        recording = {k: (v if k in SHARED_RECORDS else v[:, columns]) for k, v in recorder.data.items()}
        if not part.learns:
            recording.pop("q_n", None)
        outputs.append(RunOutput(doc, recording if part.record else None, result))
    return outputs, result


def run_configuration(
    plant: Plant,
    reference: JointReference,
    controller: SlidingModeController,
    settings: SimulationSettings,
    q0,
    seeds: Sequence[int],
    network_factory: NetworkFactory | None = None,
    learning=None,
    record_seeds: Sequence[int] = (0,),
    record_every: int = 1,
    observers: Sequence = (),
    progress: Callable[[int, int], None] | None = None,
    metrics: TrackingMetrics | None = None,
    stop: Callable[[], bool] | None = None,
) -> RunOutput:
    """One configuration over len(seeds) seeds in one batched simulation (``metrics``: the
    tracking metrics' options; default ``TrackingMetrics()``; ``stop``: as for ``simulate``): a
    batch of one :class:`Slice`."""
    outputs, _ = run_slices(lambda _: plant, reference, controller, settings, q0,
                            [Slice("run", tuple(seeds), record=tuple(record_seeds))], network_factory, learning,
                            record_every, observers, progress, metrics, stop)
    out = outputs[0]
    return RunOutput(out.metrics, out.recording if out.recording is not None else {}, out.result)


@dataclasses.dataclass(frozen=True)
class FastPathCheck:
    """Whether a configuration's run takes the fused kernel: ``components`` (controller / network /
    rule), ``reason`` (one line, None when fused), ``kernel`` (``built`` now or ``cached``),
    ``build_s`` (seconds capturing, generating and compiling it, or loading it) and ``state``: the
    components' per-seed state, ``controller.integral (3,)`` (``none`` without)."""

    fused: bool
    components: str
    reason: str | None = None
    kernel: str | None = None
    build_s: float = 0.0
    state: str = "none"


def check_fast_path(plant: Plant, reference: JointReference, controller, settings: SimulationSettings, q0,
                    seeds: Sequence[int], network_factory: NetworkFactory | None = None, learning=None,
                    metrics: TrackingMetrics | None = None) -> FastPathCheck:
    """Build the fused kernel a run of these components would run (with its metrics and recorder,
    as :func:`run_configuration` observes it) without simulating a sample: fused or not, and why.
    The kernel built stays in the cache for the run."""
    robot = plant.robot
    network = None
    if controller.uses_network and network_factory is not None:
        network = make_network(network_factory, controller, seeds, robot, reference)
    names = " / ".join(n for n in (type(controller).__name__, network_summary(network)["architecture"],
                                   type(learning).__name__ if network is not None and learning is not None else None)
                       if n is not None)
    batch, n = len(seeds), robot.n_joints
    state = starting_state(controller, batch, n, robot.dtype, robot.device, plant=plant)
    shown = describe(state)
    if settings.backend == "compiled" and continuous(state):
        raise ValueError(compiled_plant_refusal(plant))  # as the run refuses it
    if settings.backend in ("eager", "compiled"):
        return FastPathCheck(False, names, "sim.backend=eager runs the eager loop" if settings.backend == "eager" else
                             "sim.backend=compiled compiles the plant alone (the other components run eagerly)",
                             state=shown)
    observers = [(metrics if metrics is not None else TrackingMetrics()).for_plant(plant), TrajectoryRecorder((0,), 1)]
    for observer in observers:
        observer.start(settings.num_samples, batch, n)
    q = torch.as_tensor(q0, dtype=robot.dtype, device=robot.device).expand(batch, n).clone()
    start = time.perf_counter()
    loop, reason = fused_loop_or_reason(plant, reference.to(dtype=robot.dtype, device=robot.device), controller,
                                        settings, q, torch.zeros_like(q), network,
                                        learning if network is not None else None, observers, state)
    if loop is None:
        return FastPathCheck(False, names, reason, state=shown)
    return FastPathCheck(True, names, kernel=loop.kernel, build_s=time.perf_counter() - start, state=shown)


ProgressFactory = Callable[[str], Callable[[int, int], None]]  # label -> progress(k, total)


def run_comparison(
    plant_for: Callable[[Sequence[int]], Plant],
    reference: JointReference,
    controller: NeuroSlidingModeController,
    settings: SimulationSettings,
    q0,
    seeds: Sequence[int],
    network_factory: NetworkFactory,
    learning,
    record_every: int = 1,
    progress_for: ProgressFactory | None = None,
    smc_observers: Sequence[Observer] = (),
    nsmc_observers: Sequence[Observer] = (),
    metrics: TrackingMetrics | None = None,
    stop: Callable[[], bool] | None = None,
) -> tuple[RunOutput, RunOutput]:
    """SMC and neuro-SMC with the same gains on the same seeds, as one tensor program of 2B seeds.

    The first B seeds run the neuro-SMC law with a learning rate of zero: their weights stay at
    their initial zeros, so q_n = 0 exactly and τ = Kc s + Ks sgn(s), the plain SMC of eq. (17)
    (a test checks it against :class:`SlidingModeController`). The last B seeds learn. Seed b of
    each half sees the same plant. Both halves report the wall time of the joint run.

    Args: as :func:`run_configuration`; ``progress_for(label)`` makes the progress callback;
    ``smc_observers`` and ``nsmc_observers`` see their half of the batch only (as B seeds; the SMC
    half without network quantities).
    Returns (smc, nsmc) outputs; each recording holds that half's first seed.
    """
    seeds = tuple(seeds)
    outputs, _ = run_slices(
        plant_for, reference, controller, settings, q0,
        [Slice("smc", seeds, learns=False, observers=tuple(smc_observers)),
         Slice("nsmc", seeds, observers=tuple(nsmc_observers))],
        network_factory, learning, record_every, (), progress_for("SMC + neuro-SMC") if progress_for else None,
        metrics, stop)
    return outputs[0], outputs[1]
