"""Shared fixtures. Tests run single-threaded: tiny tensor ops are slower on two busy threads."""

from __future__ import annotations

import importlib
import os
from pathlib import Path

import pytest
import torch

from neurosmc import paper
from neurosmc.robot import RigidBodyRobot, asset_path

torch.set_num_threads(1)

ALLOW_MISSING_ORACLES = "NEUROSMC_ALLOW_MISSING_ORACLES"  # =1: a test whose oracle is not installed is skipped


def backend(fast) -> str:
    """The loop's backend for a test parametrised by "fast or not": True the fused kernel, False the
    eager loop, "auto" as a run's default."""
    return {True: "fused", False: "eager", "auto": "auto"}[fast]


def oracle(module: str):
    """The independent implementation a test checks against (Pinocchio), imported. Missing, the
    test module fails to load: the suite does not pass without its oracles (the dev extra installs
    them), unless NEUROSMC_ALLOW_MISSING_ORACLES=1 skips those tests instead."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        if os.environ.get(ALLOW_MISSING_ORACLES) == "1":
            pytest.skip(f"{module}, the oracle of these tests, is not installed", allow_module_level=True)
        raise ImportError(f"{module}, the oracle of these tests, is not installed (pip install -e '.[dev]'; "
                          f"{ALLOW_MISSING_ORACLES}=1 skips them)") from exc

PAPER_Q0 = paper.Q0  # the paper's initial joint angles (Section 6)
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


ROUND_OFF = 1e-11  # fused against eager, relative to the size of the quantity: holds at every vector width


def assert_round_off(actual: torch.Tensor, expected: torch.Tensor, tol: float = ROUND_OFF, msg: str = "") -> None:
    """Two paths' numbers agree to round-off: |a − b|∞ ≤ tol · max(1, |b|∞) over the whole tensor
    (a kernel's rounding follows its vector width, so an element's error scales with the quantity's
    size, not the element's own); NaN only where the other is NaN, the same shape and dtype."""
    assert actual.shape == expected.shape and actual.dtype == expected.dtype, (msg, actual.shape, expected.shape)
    a, b = actual.detach().double(), expected.detach().double()
    nan = torch.isnan(b)
    assert torch.equal(torch.isnan(a), nan), f"{msg}: NaN in one path only"
    a, b = a[~nan], b[~nan]
    if b.numel() == 0:
        return
    assert torch.equal(torch.isinf(a), torch.isinf(b)) and torch.equal(a[torch.isinf(b)], b[torch.isinf(b)]), msg
    finite = torch.isfinite(b)
    a, b = a[finite], b[finite]
    if b.numel() == 0:
        return
    error, size = float((a - b).abs().max()), max(1.0, float(b.abs().max()))
    assert error <= tol * size, f"{msg}: differs by {error:.3g}, more than {tol:g} x {size:.3g}"
