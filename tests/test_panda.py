"""The Franka Emika Panda (``robot=panda``, example-robot-data's URDF, fingers locked): its dynamics
against Pinocchio on the same URDF (the fingers welded by Pinocchio's own reduced model), locked
joints, and the damped least-squares resolution of a Cartesian path for a redundant arm."""

from __future__ import annotations

from importlib import metadata

import numpy as np
import pytest
import torch
from conftest import PAPER_Q0, assert_round_off, backend, oracle

from neurosmc.networks.stacked import stacked
from neurosmc.robot import RigidBodyRobot, unrolled
from neurosmc.trajectories import SlantedCircle, joint_reference_from_cartesian

pin = oracle("pinocchio")
try:
    metadata.distribution("example-robot-data")
except metadata.PackageNotFoundError:  # pragma: no cover - the dev extra installs it
    pytest.skip("example-robot-data is not installed (pip install 'neurosmc[robots]')", allow_module_level=True)

URDF = "example-robot-data:panda_description/urdf/panda.urdf"
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")
Q0 = (0.338561, 0.056043, 0.309852, -1.299625, 0.030716, 2.500311, 0.785398)  # configs/robot/panda.yaml


@pytest.fixture(scope="module")
def panda() -> RigidBodyRobot:
    return RigidBodyRobot.from_urdf(URDF, end_effector="panda_hand_tcp", locked_joints=FINGERS)


@pytest.fixture(scope="module")
def oracle(panda):
    """Pinocchio's model of the same file, the fingers welded at zero by buildReducedModel."""
    full = pin.buildModelFromUrdf(str(panda.urdf_path))
    model = pin.buildReducedModel(full, [full.getJointId(name) for name in FINGERS], pin.neutral(full))
    return model, model.getFrameId("panda_hand_tcp")


def _samples(batch=6):
    rng = np.random.default_rng(20261215)
    return (rng.uniform(-2.5, 2.5, (batch, 7)), rng.normal(0, 2, (batch, 7)), rng.normal(0, 2, (batch, 7)))


def test_the_panda_has_seven_arm_joints_and_the_hand_welded(panda, oracle):
    model, _ = oracle
    assert panda.n_joints == model.nv == 7
    assert panda.model.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    total = sum(inertia.mass for inertia in model.inertias[1:])
    assert float(panda.model.mass.sum()) == pytest.approx(total, rel=1e-12)  # the hand and fingers included


@pytest.mark.parametrize("path", ["reference", "unrolled"])
def test_the_pandas_dynamics_match_pinocchio(panda, oracle, path):
    """M, C q̇ + G, G, forward dynamics and the tool centre point, to 1e-9 (float64)."""
    model, tcp = oracle
    data = model.createData()
    q, qd, tau = _samples()
    t = {name: torch.as_tensor(x) for name, x in (("q", q), ("qd", qd), ("tau", tau))}
    if path == "reference":
        ours = {"M": panda.mass_matrix(t["q"]), "bias": panda.bias_forces(t["q"], t["qd"]),
                "gravity": panda.gravity(t["q"]), "fd": panda.forward_dynamics(t["q"], t["qd"], t["tau"]),
                "ee": panda.end_effector_position(t["q"])}
    else:
        m = panda.model
        ours = {"M": unrolled.mass_matrix(m, t["q"]), "bias": unrolled.bias_forces(m, t["q"], t["qd"]),
                "gravity": unrolled.bias_forces(m, t["q"], torch.zeros_like(t["q"])),
                "fd": unrolled.forward_dynamics(m, t["q"], t["qd"], t["tau"]),
                "ee": unrolled.end_effector_position(m, t["q"])}
    for b in range(q.shape[0]):
        M = pin.crba(model, data, q[b]).copy()
        M = np.triu(M) + np.triu(M, 1).T
        pin.framesForwardKinematics(model, data, q[b])
        want = {"M": M, "bias": pin.nonLinearEffects(model, data, q[b], qd[b]),
                "gravity": pin.computeGeneralizedGravity(model, data, q[b]),
                "fd": pin.aba(model, data, q[b], qd[b], tau[b]), "ee": data.oMf[tcp].translation}
        for name, value in want.items():
            np.testing.assert_allclose(ours[name][b].numpy(), value, rtol=1e-10, atol=1e-9, err_msg=name)


def test_locked_joints_must_exist_and_be_off_the_chain(panda):
    with pytest.raises(ValueError, match="not in"):
        RigidBodyRobot.from_urdf(URDF, end_effector="panda_hand_tcp", locked_joints=("panda_thumb",))
    with pytest.raises(ValueError, match="on the chain"):
        RigidBodyRobot.from_urdf(URDF, end_effector="panda_hand_tcp", locked_joints=("panda_joint3",))
    with pytest.raises(ValueError, match="branches off the chain"):  # unlocked fingers are a branch
        RigidBodyRobot.from_urdf(URDF, end_effector="panda_hand_tcp")


def test_the_circle_is_resolved_by_damped_least_squares_nearest_the_start(panda):
    """FK(q_d) = x_d, J q̇_d = ẋ_d and J q̈_d + J̇ q̇_d = ẍ_d along the whole circle, q_d(0) = q0's
    solution, and q0 − q_d has no component in J's null space (the nearest solution)."""
    circle = SlantedCircle()
    time = torch.arange(0, 6300, dtype=torch.float64) * 1e-3  # one revolution
    q0 = torch.tensor(Q0, dtype=torch.float64)
    ref = joint_reference_from_cartesian(panda, circle, time, q0)
    position, jac = panda.position_and_jacobian(ref.q)
    assert float((position - circle.position(time)).norm(dim=-1).max()) < 1e-12
    assert float(((jac @ ref.qd[..., None])[..., 0] - circle.velocity(time)).abs().max()) < 1e-9

    def velocity(q):
        return torch.func.jvp(panda.end_effector_position, (q,), (ref.qd,))[1]

    _, jdot_qd = torch.func.jvp(velocity, (ref.q,), (ref.qd,))
    accel = (jac @ ref.qdd[..., None])[..., 0] + jdot_qd
    assert float((accel - circle.acceleration(time)).abs().max()) < 1e-6
    assert float((ref.q[0] - q0).abs().max()) < 1e-5  # q0 is on the path to 6e-7 m
    away = (q0 - ref.q)[..., None]
    null = away - jac.transpose(1, 2) @ torch.linalg.solve(jac @ jac.transpose(1, 2), jac @ away)
    assert float(null.abs().max()) < 1e-10
    assert float((ref.q.max(0).values - ref.q.min(0).values).max()) > 0.5  # teeth: the arm moves


def test_damped_least_squares_on_a_square_arm_gives_the_exact_reference(paper_arm):
    """With 3 joints there is no null space: the damped solution and its central differences equal
    the exact inverse kinematics and its derivatives."""
    circle = SlantedCircle()
    time = torch.arange(0, 2000, dtype=torch.float64) * 1e-3
    q0 = torch.tensor(PAPER_Q0, dtype=torch.float64)
    exact = joint_reference_from_cartesian(paper_arm, circle, time, q0, method="exact")
    damped = joint_reference_from_cartesian(paper_arm, circle, time, q0, method="dls")
    torch.testing.assert_close(damped.q, exact.q, rtol=0, atol=1e-12)
    torch.testing.assert_close(damped.qd, exact.qd, rtol=0, atol=1e-9)
    torch.testing.assert_close(damped.qdd, exact.qdd, rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="method"):
        joint_reference_from_cartesian(paper_arm, circle, time, q0, method="newton")


def test_a_redundant_arm_refuses_the_exact_method(panda):
    time = torch.arange(0, 10, dtype=torch.float64) * 1e-3
    with pytest.raises(ValueError, match="exactly 3 joints"):
        joint_reference_from_cartesian(panda, SlantedCircle(), time, torch.tensor(Q0, dtype=torch.float64),
                                       method="exact")


def test_the_panda_runs_fused_as_eager(panda):
    """The 7-joint kernel with the stability monitors, per-seed masses and a payload, against the
    eager loop on the damped least-squares circle."""
    from neurosmc.control import NeuroSlidingModeController
    from neurosmc.experiment import build_plant, build_reference
    from neurosmc.metrics import TrackingMetrics
    from neurosmc.networks import RBFLikeNetwork
    from neurosmc.robot import JointFriction
    from neurosmc.simulation import SimulationSettings, fused_loop, simulate

    seeds = list(range(fused_loop.vector_width("double") + 1))
    q0 = torch.tensor(Q0, dtype=torch.float64)
    reference = build_reference(panda, SlantedCircle(), SimulationSettings(duration=0.03), q0)
    plant = build_plant(panda, JointFriction(0.003, 0.0), seeds, mass_scale_std=0.1, payload_mass_max=0.5)
    runs = []
    for fast in (True, False):
        metrics = TrackingMetrics(settle_time=0.01)
        result = simulate(plant, reference, NeuroSlidingModeController(), SimulationSettings(duration=0.03,
                                                                                             backend=backend(fast)),
                          q0, batch=len(seeds), network=stacked(RBFLikeNetwork, seeds=seeds, n_inputs=21, n_outputs=7),
                          observers=[metrics])
        runs.append((result, metrics.per_seed()))
    (fused, fused_metrics), (eager, eager_metrics) = runs
    assert (fused.path, eager.path) == ("fused", "eager")
    assert_round_off(fused.q, eager.q, msg="q")
    for name, value in eager_metrics.items():
        assert_round_off(fused_metrics[name], value, 1e-10, name)
