"""The discrete switching band (neurosmc.metrics.band): Ks·dt / min M_ii along the path, against
Pinocchio's mass matrix, per seed for a grid of gains and for per-seed arms, and in a run's metrics."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import oracle

from neurosmc.control import NeuroSlidingModeController, SlidingModeController, SuperTwistingController
from neurosmc.metrics.band import switching_band
from neurosmc.robot import RigidBodyRobot, asset_path

pin = oracle("pinocchio")
URDF = asset_path("three_link_rods.urdf")


def _path(samples: int = 300) -> torch.Tensor:
    """A path through varied configurations: each joint on its own sinusoid."""
    t = torch.linspace(0.0, 2.0, samples, dtype=torch.float64)[:, None]
    return torch.tensor([0.3, -0.8, 1.1], dtype=torch.float64) * torch.sin(torch.tensor([1.0, 2.3, 3.1]) * t) \
        + torch.tensor([0.0, 0.4, -0.5], dtype=torch.float64)


def _smallest_diagonal_by_pinocchio(q_path: torch.Tensor, scale: float = 1.0) -> np.ndarray:
    model = pin.buildModelFromUrdf(str(URDF))
    for i in range(1, len(model.inertias)):  # every body's mass and rotational inertia times scale
        body = model.inertias[i]
        model.inertias[i] = pin.Inertia(body.mass * scale, body.lever, body.inertia * scale)
    data = model.createData()
    out = np.full(3, np.inf)
    for q in q_path.numpy():
        mass = pin.crba(model, data, q)
        out = np.minimum(out, np.diag(mass))
    return out


def test_the_band_is_ks_dt_over_the_smallest_inertia_along_the_path_by_pinocchio():
    robot = RigidBodyRobot.from_urdf(URDF)
    q_path = _path()
    smallest = _smallest_diagonal_by_pinocchio(q_path)
    controller = SlidingModeController(Ks=[100.0, 50.0, 20.0], switching="saturation", boundary_layer=0.1)
    out = switching_band(controller, robot, q_path, 1e-3, batch=4)
    expected = np.array([100.0, 50.0, 20.0]) * 1e-3 / smallest
    assert out["switching_band"].shape == (4, 3)
    np.testing.assert_allclose(out["switching_band"].numpy(), np.tile(expected, (4, 1)), rtol=1e-9)
    np.testing.assert_allclose(out["band_number"].numpy(), np.tile(expected / 0.1, (4, 1)), rtol=1e-9)
    # the sign law has no boundary layer: a band, no band number; a law without Ks f(s): neither
    sign = switching_band(NeuroSlidingModeController(Ks=100.0), robot, q_path, 1e-3, batch=2)
    assert set(sign) == {"switching_band"}
    assert switching_band(SuperTwistingController(), robot, q_path, 1e-3, batch=2) == {}


def test_gains_per_seed_and_arms_per_seed_give_each_seed_its_own_band():
    robot = RigidBodyRobot.from_urdf(URDF)
    q_path = _path(120)
    ks = torch.tensor([[10.0], [100.0]], dtype=torch.float64)  # a grid's two cells, a seed each
    phi = torch.tensor([[0.01], [0.1]], dtype=torch.float64)
    controller = SlidingModeController(Ks=ks, switching="tanh", boundary_layer=phi)
    band = switching_band(controller, robot, q_path, 2e-3, batch=2)["band_number"]
    smallest = _smallest_diagonal_by_pinocchio(q_path)
    np.testing.assert_allclose(band.numpy(), np.stack([10 * 2e-3 / (0.01 * smallest),
                                                        100 * 2e-3 / (0.1 * smallest)]), rtol=1e-9)
    heavier = RigidBodyRobot.from_urdf(URDF).with_mass_scale(torch.tensor([1.0, 2.0], dtype=torch.float64))
    scaled = switching_band(SlidingModeController(Ks=100.0), heavier, q_path, 1e-3, batch=2)["switching_band"]
    np.testing.assert_allclose(scaled[1].numpy(), 100 * 1e-3 / _smallest_diagonal_by_pinocchio(q_path, 2.0),
                               rtol=1e-9)
    np.testing.assert_allclose(scaled[0].numpy(), 2 * scaled[1].numpy(), rtol=1e-9)


@pytest.mark.slow
def test_a_run_reports_the_band_number_of_each_cell():
    from neurosmc.run import from_overrides, run

    spec = from_overrides(["sim.duration=0.3", "sim.num_seeds=2", "controller=smc", "controller.switching=tanh",
                           "grid={controller.boundary_layer: [0.01, 0.1]}", "figures=false", "logger=none"])
    cells = run(spec).document()["cells"]
    first, second = (np.array(c["band_number"]["mean"]) for c in cells)
    np.testing.assert_allclose(first, 10 * second, rtol=1e-12)  # φ ten times larger, the number ten times smaller
    np.testing.assert_allclose(np.array(cells[0]["switching_band"]["mean"]), 0.01 * first, rtol=1e-12)
