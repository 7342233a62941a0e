"""The same code on a GPU (skipped where there is none, as in CI)."""

from __future__ import annotations

import pytest
import torch
from conftest import PAPER_Q0

from neurosmc.control import NeuroSlidingModeController
from neurosmc.experiment import build_plant, build_reference, run_configuration
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.networks import RBFLikeNetwork
from neurosmc.robot import JointFriction, RigidBodyRobot, asset_path
from neurosmc.simulation import SimulationSettings
from neurosmc.trajectories import SlantedCircle

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")


def test_dynamics_on_cuda_match_cpu(paper_arm):
    gpu = RigidBodyRobot.from_urdf(asset_path("three_link_rods.urdf"), device="cuda")
    gen = torch.Generator().manual_seed(0)
    q, qd, tau = (torch.randn(7, 3, generator=gen, dtype=torch.float64) for _ in range(3))
    for name, args in (("mass_matrix", (q,)), ("bias_forces", (q, qd)), ("forward_dynamics", (q, qd, tau)),
                       ("end_effector_position", (q,))):
        expected = getattr(paper_arm, name)(*args)
        got = getattr(gpu, name)(*(a.cuda() for a in args))
        assert got.device.type == "cuda"
        torch.testing.assert_close(got.cpu(), expected, rtol=1e-10, atol=1e-10)


def test_closed_loop_on_cuda_matches_cpu(paper_arm):
    settings = SimulationSettings(duration=0.02)
    q0 = torch.tensor(PAPER_Q0)
    reference = build_reference(paper_arm, SlantedCircle(), settings, q0)
    outputs = []
    for device in ("cpu", "cuda"):
        robot = RigidBodyRobot.from_urdf(asset_path("three_link_rods.urdf"), device=device)
        plant = build_plant(robot, JointFriction(), [0, 1], friction_scale_std=0.2, payload_mass_max=1.0)
        outputs.append(run_configuration(plant, reference, NeuroSlidingModeController(), settings, q0, [0, 1],
                                         RBFLikeNetwork, MomentumFeedbackLearning()))
    torch.testing.assert_close(outputs[1].result.q.cpu(), outputs[0].result.q, rtol=0, atol=1e-9)


def test_fast_path_on_cuda_matches_cpu_eager(paper_arm):
    pytest.importorskip("triton")
    q0 = torch.tensor(PAPER_Q0)
    reference = build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=0.02), q0)
    outputs = []
    for device, fast in (("cpu", False), ("cuda", True)):
        settings = SimulationSettings(duration=0.02,
                                      backend="compiled" if fast else "eager")  # on a GPU: the compiled plant
        robot = RigidBodyRobot.from_urdf(asset_path("three_link_rods.urdf"), device=device)
        plant = build_plant(robot, JointFriction(), [0, 1], friction_scale_std=0.2, payload_mass_max=1.0)
        outputs.append(run_configuration(plant, reference, NeuroSlidingModeController(), settings, q0, [0, 1],
                                         RBFLikeNetwork, MomentumFeedbackLearning()))
    torch.testing.assert_close(outputs[1].result.q.cpu(), outputs[0].result.q, rtol=0, atol=1e-9)
