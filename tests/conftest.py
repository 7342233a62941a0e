"""Shared fixtures. Tests run single-threaded: tiny tensor ops are slower on two busy threads."""

from __future__ import annotations

import pytest
import torch

from neurosmc.robot import RigidBodyRobot, asset_path

torch.set_num_threads(1)

PAPER_Q0 = (0.6378, 0.8260, -1.2445)


@pytest.fixture(scope="session")
def paper_arm() -> RigidBodyRobot:
    return RigidBodyRobot.from_urdf(asset_path("three_link_rods.urdf"))
