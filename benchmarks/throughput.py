"""Throughput of the closed loop, in control samples per second (seeds × samples / wall time).

neurosmc (SMC and neuro-SMC, eager and fast path, float64 and float32) and its peers on the same
arm and the same loop: RK4 with 2 substeps per 1 ms sample, the friction of eq. (41), SMC gains
λ = 10, Kc = 1, Ks = 100, the paper's circle from q0. The peers:

- MuJoCo, the arm loaded from the same URDF: its threaded RK4 ``rollout`` with precomputed torques
  (open loop, its best case), and the SMC loop driven from Python, one seed after another;
- Pinocchio: ``abaInParallel`` over the batch at every RK4 stage, the SMC law in NumPy;
- a one-seed loop in plain Python/NumPy (a MATLAB-style baseline), on the same entry-by-entry
  dynamics as the fast path, evaluated on floats.

Each function returns {"samples_per_s", "compile_s", "memory_per_seed_bytes", "seeds_run", "note",
"final_q"} (final_q: the first seed's joint angles at the end, so a test can check that the loops agree;
the rollout, open loop, has none).
"""

from __future__ import annotations

import math
import re
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from neurosmc import paper
from neurosmc.control import NeuroSlidingModeController, SlidingModeController
from neurosmc.experiment import build_plant, build_reference, make_network
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.networks import RBFLikeNetwork
from neurosmc.robot import JointFriction, RigidBodyRobot, asset_path, unrolled
from neurosmc.simulation import SimulationSettings, rk4_step, simulate
from neurosmc.trajectories import SlantedCircle

PAPER_Q0 = paper.Q0
URDF = asset_path("three_link_rods.urdf")
DT, SUBSTEPS = 1e-3, 2
LAM, KC, KS, K1, K2 = 10.0, 1.0, 100.0, 1.0, 1.0


def _rss_bytes() -> int:
    """Resident memory of this process now (Linux), 0 where unknown."""
    try:
        return int(Path("/proc/self/statm").read_text().split()[1]) * 4096
    except (OSError, IndexError, ValueError):
        return 0


class _Timer:
    """Progress callback that records (sample index, time): the loop's rate chunk by chunk."""

    def __init__(self):
        self.marks: list[tuple[int, float]] = []
        self.peak_rss = 0

    def __call__(self, k: int, num_samples: int) -> None:
        self.marks.append((k, time.perf_counter()))
        rss = _rss_bytes()
        if len(self.marks) == 1:  # after the first sample: set-up (and compilation) done
            self.start_rss = self.peak_rss = rss
        self.peak_rss = max(self.peak_rss, rss)

    def memory_per_seed(self, batch: int) -> float:
        """Growth of resident memory while the loop ran, per seed (0 if too small to see)."""
        return max(0, self.peak_rss - getattr(self, "start_rss", self.peak_rss)) / batch

    def median_rate(self, batch: int) -> float:
        """Median over chunks of seeds × samples / s, the first chunk (warm-up) left out."""
        rates = [batch * (k1 - k0) / (t1 - t0) for (k0, t0), (k1, t1) in zip(self.marks, self.marks[1:], strict=False)
                 if k1 > k0 and t1 > t0]
        return statistics.median(rates[1:] if len(rates) > 2 else rates)


def reference_arrays(num_samples: int):
    robot = RigidBodyRobot.from_urdf(URDF)
    settings = SimulationSettings(dt=DT, duration=num_samples * DT, substeps=SUBSTEPS)
    return robot, build_reference(robot, SlantedCircle(), settings, torch.tensor(PAPER_Q0))


def neurosmc_rate(controller: str, fast: bool, dtype: torch.dtype, batch: int, num_samples: int,
                  reference=None, fuse: bool = True, repeats: int = 3, device: str = "cpu") -> dict:
    """The full closed loop of :func:`neurosmc.simulation.simulate` (no observers); ``reference``
    (at least ``num_samples`` long) is computed when not given. ``fast`` with ``fuse``: the fused
    kernel, timed as the median of ``repeats`` whole runs without a progress callback (one kernel
    call each, as an unwatched run makes); otherwise the median over the chunks between progress
    reports of one run, after the first (``fast`` without ``fuse``: the compiled plant; on a GPU,
    ``device="cuda"``, the fast path is the compiled plant too)."""
    if reference is None:
        reference = reference_arrays(num_samples)[1]
    robot = RigidBodyRobot.from_urdf(URDF, dtype=dtype, device=device)
    backend = ("fused" if fuse else "compiled") if fast else "eager"
    settings = SimulationSettings(dt=DT, duration=num_samples * DT, substeps=SUBSTEPS, backend=backend)
    seeds = list(range(batch))
    plant = build_plant(robot, JointFriction(K1, K2), seeds)
    q0 = torch.tensor(PAPER_Q0, dtype=dtype, device=device)
    fuse = fuse and device == "cpu"  # the fused kernel is CPU code
    network = learning = None
    if controller == "nsmc":
        law = NeuroSlidingModeController(lam=LAM, Kc=KC, Ks=KS)
        network = make_network(RBFLikeNetwork, law, seeds, robot)
        learning = MomentumFeedbackLearning()
    else:
        law = SlidingModeController(lam=LAM, Kc=KC, Ks=KS)
    if fast and fuse:
        rates, growth, setup = [], 0, []
        for _ in range(repeats):
            if network is not None:  # each repeat learns from zero weights, as the first one
                network, learning = make_network(RBFLikeNetwork, law, seeds, robot), MomentumFeedbackLearning()
            before = _rss_bytes()
            result = simulate(plant, reference, law, settings, q0, batch=batch, network=network, learning=learning)
            _assert_fused(result)
            growth = max(growth, _rss_bytes() - before)
            rates.append(batch * num_samples / result.wall_time_s)
            setup.append(result.setup_time_s)
        rate, compile_s, memory = statistics.median(rates), setup[0], max(0, growth) / batch
    else:
        timer = _Timer()
        result = simulate(plant, reference, law, settings, q0, batch=batch, network=network, learning=learning,
                          progress=timer)
        rate, compile_s = timer.median_rate(batch), result.setup_time_s if fast else 0.0
        memory = timer.memory_per_seed(batch)
    if bool(result.diverged.any()):
        raise RuntimeError(f"{controller} diverged in the benchmark run (B={batch})")
    return {"samples_per_s": rate, "compile_s": compile_s, "memory_per_seed_bytes": memory, "seeds_run": batch,
            "note": "", "final_q": result.q[0].tolist(), "threads": result.threads, "path": result.path}


def no_progress(k: int, total: int) -> None:
    """A progress callback that shows nothing: the loop runs from report to report, as run.py's."""


def _assert_fused(result) -> None:
    if result.path != "fused":
        raise RuntimeError(f"a fast row did not run fused ({result.path}: {result.fallback})")


def neurosmc_fast_pair(controller: str, batch: int, num_samples: int, reference, repeats: int = 5) -> tuple[dict, dict]:
    """The fused loop unwatched (as :func:`neurosmc_rate`) and as ``experiments/run.py`` runs it
    with default options and no logger (the metrics, the figures' recorder of seed 0 at every
    sample, a progress callback), float64, in alternating runs so that both see the machine in the
    same state: medians of ``repeats`` loop times each."""
    from neurosmc.experiment import run_configuration

    robot = RigidBodyRobot.from_urdf(URDF)
    settings = SimulationSettings(dt=DT, duration=num_samples * DT, substeps=SUBSTEPS)  # backend="auto", as run.py
    seeds = list(range(batch))
    plant = build_plant(robot, JointFriction(K1, K2), seeds)
    q0 = torch.tensor(PAPER_Q0, dtype=torch.float64)
    law = (NeuroSlidingModeController if controller == "nsmc" else SlidingModeController)(lam=LAM, Kc=KC, Ks=KS)
    factory = RBFLikeNetwork if controller == "nsmc" else None
    rates: dict[str, list[float]] = {"unwatched": [], "observed": []}
    setup: dict[str, float] = {}
    for _ in range(repeats):
        for variant in rates:
            learning = MomentumFeedbackLearning() if factory else None
            if variant == "unwatched":
                network = None if factory is None else make_network(factory, law, seeds, robot)
                result = simulate(plant, reference, law, settings, q0, batch=batch, network=network,
                                  learning=learning)
            else:
                result = run_configuration(plant, reference, law, settings, q0, seeds, factory, learning,
                                           progress=no_progress).result
            _assert_fused(result)
            if bool(result.diverged.any()):
                raise RuntimeError(f"{controller} diverged in the benchmark run (B={batch})")
            rates[variant].append(batch * num_samples / result.wall_time_s)
            setup.setdefault(variant, result.setup_time_s)
    return tuple({"samples_per_s": statistics.median(rates[v]), "compile_s": setup[v], "memory_per_seed_bytes": 0.0,
                  "seeds_run": batch, "note": "", "threads": result.threads, "path": "fused"} for v in rates)


# --- the SMC law and friction in NumPy, shared by the peers ------------------------------------------


def _smc_torque(q, qd, q_d, qd_d):
    """τ of eq. (17) for (..., n) arrays."""
    s = (qd_d - qd) + LAM * (q_d - q)
    return KC * s + KS * np.sign(s)


def _friction(qd):
    return np.sign(qd) * (K1 * np.abs(qd) + K2)


# --- MuJoCo -----------------------------------------------------------------------------------


def mujoco_model(urdf: Path = URDF, dt: float = DT / SUBSTEPS):
    """The arm in MuJoCo from the same URDF. MuJoCo needs positive principal moments, so a slender
    rod's zero moment about its own axis becomes 1e-9 kg m² (the mass-matrix check reports the
    difference); RK4 at the plant step, no joint limits, damping or armature."""
    import mujoco

    text = Path(urdf).read_text().replace('ixx="0"', 'ixx="1e-9"')
    options = '<mujoco><compiler discardvisual="true" fusestatic="false"/></mujoco>'
    text = re.sub(r"(<robot\b[^>]*>)", lambda m: m.group(1) + options, text, count=1)
    model = mujoco.MjModel.from_xml_string(text)
    model.opt.timestep = dt
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.jnt_limited[:] = 0
    model.dof_damping[:] = 0.0
    model.dof_armature[:] = 0.0
    model.dof_frictionloss[:] = 0.0
    return model


def mujoco_matches(samples: int = 16) -> dict:
    """Max differences of MuJoCo's M(q) and bias forces C q̇ + G from ours at random states."""
    import mujoco

    model = mujoco_model()
    data = mujoco.MjData(model)
    robot = RigidBodyRobot.from_urdf(URDF)
    rng = np.random.default_rng(0)
    dm = db = 0.0
    for _ in range(samples):
        q, qd = rng.uniform(-math.pi, math.pi, 3), rng.normal(0, 2, 3)
        data.qpos[:], data.qvel[:] = q, qd
        mujoco.mj_forward(model, data)
        full = np.zeros((3, 3))
        mujoco.mj_fullM(model, data, full)
        tq, tqd = torch.tensor(q)[None], torch.tensor(qd)[None]
        dm = max(dm, float(np.abs(full - robot.mass_matrix(tq)[0].numpy()).max()))
        db = max(db, float(np.abs(data.qfrc_bias - robot.bias_forces(tq, tqd)[0].numpy()).max()))
    return {"max_mass_matrix_difference": dm, "max_bias_difference": db}


def mujoco_rollout_rate(batch: int, num_samples: int, threads: int) -> dict:
    """MuJoCo's threaded RK4 rollout, open loop: a precomputed constant torque of 1 N·m per joint,
    no friction and no controller; its best case (the throughput does not depend on the values)."""
    import mujoco
    from mujoco import rollout

    model = mujoco_model()
    datas = [mujoco.MjData(model) for _ in range(threads)]
    state_size = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    data = datas[0]
    data.qpos[:] = PAPER_Q0
    mujoco.mj_forward(model, data)
    state = np.empty(state_size)
    mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    initial = np.tile(state, (batch, 1))
    nstep = num_samples * SUBSTEPS
    control = np.full((batch, nstep, model.nv), 1.0)
    before = _rss_bytes()
    times = []
    with rollout.Rollout(nthread=threads) as runner:
        for _ in range(3):
            start = time.perf_counter()
            runner.rollout([model] * batch, datas, initial, control, control_spec=mujoco.mjtState.mjSTATE_QFRC_APPLIED,
                           nstep=nstep)
            times.append(time.perf_counter() - start)
    wall = statistics.median(times[1:])
    return {"samples_per_s": batch * num_samples / wall, "compile_s": 0.0,
            "memory_per_seed_bytes": max(0, _rss_bytes() - before) / batch, "seeds_run": batch,
            "note": f"open loop, {threads} threads"}


def mujoco_python_smc_rate(batch: int, num_samples: int, reference, max_seeds: int) -> dict:
    """The SMC loop a MuJoCo user writes: per seed, per sample, τ in NumPy, then one mj_step per
    plant step. The viscous friction is MuJoCo's joint damping (inside every RK4 stage, like ours);
    the Coulomb part goes into qfrc_applied, updated every plant step (ours: every RK4 stage)."""
    import mujoco

    model = mujoco_model()
    model.dof_damping[:] = K1
    seeds = min(batch, max_seeds)
    q_ref, qd_ref = reference.q.numpy(), reference.qd.numpy()
    datas = [mujoco.MjData(model) for _ in range(seeds)]
    for d in datas:
        d.qpos[:] = PAPER_Q0
    start = time.perf_counter()
    for k in range(num_samples):
        for d in datas:
            tau = _smc_torque(d.qpos, d.qvel, q_ref[k], qd_ref[k])
            for _ in range(SUBSTEPS):
                d.qfrc_applied[:] = tau - K2 * np.sign(d.qvel)
                mujoco.mj_step(model, d)
    wall = time.perf_counter() - start
    return {"samples_per_s": seeds * num_samples / wall, "compile_s": 0.0, "memory_per_seed_bytes": 0.0,
            "seeds_run": seeds, "final_q": datas[0].qpos.tolist(),
            "note": "sequential over seeds" + (f" (rate of {seeds} seeds)" if seeds < batch else "")}


# --- Pinocchio ----------------------------------------------------------------------------------


def pinocchio_rate(batch: int, num_samples: int, reference, threads: int) -> dict:
    """RK4 × 2 on ``abaInParallel`` over the batch; SMC and friction vectorised in NumPy."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(URDF))
    pool = pin.ModelPool(model, threads)
    n = model.nv
    q = np.tile(np.asarray(PAPER_Q0)[:, None], (1, batch))  # Pinocchio's batch layout: (n, B), column-major
    qd = np.zeros((n, batch))
    acc = np.zeros((n, batch), order="F")
    q_ref, qd_ref = reference.q.numpy(), reference.qd.numpy()
    h = DT / SUBSTEPS

    before = _rss_bytes()
    start = time.perf_counter()
    for k in range(num_samples):
        tau = _smc_torque(q, qd, q_ref[k][:, None], qd_ref[k][:, None])

        def accel(qq, vv, tau=tau):
            tt = tau - _friction(vv)
            pin.abaInParallel(threads, pool, np.asfortranarray(qq), np.asfortranarray(vv), np.asfortranarray(tt), acc)
            return acc.copy()

        for _ in range(SUBSTEPS):
            q, qd = rk4_step(accel, q, qd, h)  # neurosmc's RK4: elementwise, so NumPy arrays work
    wall = time.perf_counter() - start
    return {"samples_per_s": batch * num_samples / wall, "compile_s": 0.0,
            "memory_per_seed_bytes": max(0, _rss_bytes() - before) / batch, "seeds_run": batch,
            "note": f"{threads} threads", "final_q": q[:, 0].tolist()}


# --- one seed in plain Python / NumPy -----------------------------------------------------------


def numpy_one_seed_rate(num_samples: int, reference) -> dict:
    """One seed, one sample after another: the entry-by-entry dynamics on floats, SMC in NumPy."""
    model = RigidBodyRobot.from_urdf(URDF).model
    unrolled.model_constants(model)
    q, qd = np.asarray(PAPER_Q0, dtype=float), np.zeros(3)
    q_ref, qd_ref = reference.q.numpy(), reference.qd.numpy()
    h = DT / SUBSTEPS

    start = time.perf_counter()
    for k in range(num_samples):
        tau = _smc_torque(q, qd, q_ref[k], qd_ref[k])

        def accel(qq, vv, tau=tau):
            tt = (tau - _friction(vv)).tolist()
            return np.array(unrolled.forward_dynamics_rows(model, qq.tolist(), vv.tolist(), tt))

        for _ in range(SUBSTEPS):
            q, qd = rk4_step(accel, q, qd, h)
    wall = time.perf_counter() - start
    return {"samples_per_s": num_samples / wall, "compile_s": 0.0, "memory_per_seed_bytes": 0.0, "seeds_run": 1,
            "note": "one seed", "final_q": q.tolist()}


# --- what passing the components' constants as data costs ----------------------------------------


def constants_cost(batch: int, num_samples: int, repeats: int = 5, reference=None) -> dict:
    """The unwatched neuro-SMC kernel with the components' tensor constants (gains, λ, friction,
    learning rate and momentum) as run-time data, as every run has them (one kernel for a sweep over
    them), against the same kernel with them compiled in as literals: median loop times of
    alternating runs."""
    from neurosmc.simulation.fused_loop import FusedClosedLoop

    if reference is None:
        reference = reference_arrays(num_samples)[1]
    robot = RigidBodyRobot.from_urdf(URDF)
    settings = SimulationSettings(dt=DT, duration=num_samples * DT, substeps=SUBSTEPS)
    seeds = list(range(batch))
    plant = build_plant(robot, JointFriction(K1, K2), seeds)
    law = NeuroSlidingModeController(lam=LAM, Kc=KC, Ks=KS)
    q = torch.tensor(PAPER_Q0, dtype=torch.float64).expand(batch, 3).clone()
    times: dict[str, list[float]] = {"data": [], "compiled in": []}
    for _ in range(repeats):
        for variant in times:
            loop = FusedClosedLoop(plant, reference, law, settings, q, torch.zeros_like(q),
                                   make_network(RBFLikeNetwork, law, seeds, robot), MomentumFeedbackLearning(),
                                   constants_as_data=variant == "data")
            start = time.perf_counter()
            loop.run()
            times[variant].append(time.perf_counter() - start)
    medians = {k: statistics.median(v) for k, v in times.items()}
    return {variant: {"median_s": m, "samples_per_s": batch * num_samples / m} for variant, m in medians.items()}

