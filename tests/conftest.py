"""Shared fixtures. Tests run single-threaded: tiny tensor ops are slower on two busy threads."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from neurosmc.robot import RigidBodyRobot, asset_path

torch.set_num_threads(1)

PAPER_Q0 = (0.6378, 0.8260, -1.2445)
SEVEN_DOF_URDF = Path(__file__).resolve().parent / "assets" / "seven_dof_arm.urdf"
ROBOTS = ("paper_arm", "seven_dof_arm")
BATCH_SIZES = (1, 3, 7)


@pytest.fixture(scope="session")
def seven_dof_arm() -> RigidBodyRobot:
    return RigidBodyRobot.from_urdf(SEVEN_DOF_URDF)


@pytest.fixture
def robot(request, paper_arm, seven_dof_arm) -> RigidBodyRobot:
    return {"paper_arm": paper_arm, "seven_dof_arm": seven_dof_arm}[request.param]


robots = pytest.mark.parametrize("robot", ROBOTS, indirect=True)
batch_sizes = pytest.mark.parametrize("batch", BATCH_SIZES)


@pytest.fixture(scope="session")
def paper_arm() -> RigidBodyRobot:
    return RigidBodyRobot.from_urdf(asset_path("three_link_rods.urdf"))
