"""Starting states and plants per seed: a start off the path (an offset of q0 and a starting
velocity drawn per seed), each link's own mass scale (against Pinocchio with the links' inertias
scaled), and the steady-state and settling metrics against NumPy on the recorded errors."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import torch
from conftest import PAPER_Q0

from neurosmc.experiment import build_plant
from neurosmc.robot import JointFriction, asset_path
from neurosmc.run import from_overrides, run
from neurosmc.simulation import draw_perturbations


def test_each_links_own_mass_scale_matches_pinocchio_with_those_inertias(paper_arm):
    scale = torch.tensor([[0.7, 1.3, 1.1], [1.0, 0.5, 2.0]], dtype=torch.float64)
    scaled = paper_arm.with_mass_scale(scale)
    rng = np.random.default_rng(7)
    q, qd, tau = (rng.normal(0.0, 1.0, size=(2, 3)) for _ in range(3))
    mass = scaled.mass_matrix(torch.tensor(q))
    accel = scaled.forward_dynamics(torch.tensor(q), torch.tensor(qd), torch.tensor(tau))
    for b in range(2):
        model = pin.buildModelFromUrdf(str(asset_path("three_link_rods.urdf")))
        for j in range(1, model.njoints):  # the body of joint j: its mass and inertia about its centre times s
            inertia = model.inertias[j]
            model.inertias[j] = pin.Inertia(inertia.mass * float(scale[b, j - 1]), inertia.lever,
                                            inertia.inertia * float(scale[b, j - 1]))
        data = model.createData()
        expected = pin.crba(model, data, q[b]).copy()
        expected = np.triu(expected) + np.triu(expected, 1).T
        np.testing.assert_allclose(mass[b].numpy(), expected, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(accel[b].numpy(), pin.aba(model, data, q[b], qd[b], tau[b]), rtol=1e-10, atol=1e-9)
    same = paper_arm.with_mass_scale(torch.tensor([[1.5, 1.5, 1.5]], dtype=torch.float64))
    common = paper_arm.with_mass_scale(torch.tensor([1.5], dtype=torch.float64))
    assert torch.equal(same.mass_matrix(torch.tensor(q[:1])), common.mass_matrix(torch.tensor(q[:1])))


def test_a_start_off_the_path_is_each_seeds_own_draw(paper_arm):
    seeds = [3, 4, 5]
    draws = draw_perturbations(seeds, n_joints=3, start_offset_std=0.05, start_velocity_std=0.2)
    alone = draw_perturbations([5], n_joints=3, start_offset_std=0.05, start_velocity_std=0.2)
    assert torch.equal(draws.start_offset[2], alone.start_offset[0])  # seed b of a batch = its one-seed run
    assert float(draws.start_offset.abs().min()) > 0 and float(draws.start_velocity.abs().min()) > 0
    earlier = draw_perturbations(seeds, n_joints=3, mass_scale_std=0.1, friction_coefficient_std=0.2)
    later = draw_perturbations(seeds, n_joints=3, mass_scale_std=0.1, friction_coefficient_std=0.2,
                               start_offset_std=0.05, link_mass_scale_std=0.1)
    assert torch.equal(earlier.mass_scale, later.mass_scale) and torch.equal(earlier.viscous_scale,
                                                                             later.viscous_scale)
    plant = build_plant(paper_arm, JointFriction(), seeds, start_offset_std=0.05, start_velocity_std=0.2)
    assert torch.equal(plant.start[0], draws.start_offset) and torch.equal(plant.start[1], draws.start_velocity)


def test_the_run_starts_off_the_path_and_reports_its_steady_state_and_settling():
    """sample 0's recorded q is q0 plus the seed's offset; the steady-state RMS over the last lap and
    the settling time agree with NumPy on the recorded true errors of every seed."""
    duration = 7.0  # one lap of the circle (2π s) and a bit
    spec = from_overrides([f"sim.duration={duration}", "sim.num_seeds=2", "perturbation.start_offset_std=0.05",
                           "perturbation.start_velocity_std=0.2", "logger=none", "figures=false", "record_every=1"])
    report = run(spec.replace(observers=()), progress=False)
    metrics, recording = report.slices[0].metrics, report.slices[0].recording
    offset = spec.plant(spec.seeds).start[0]
    np.testing.assert_allclose(recording["q"][0, 0].numpy(), PAPER_Q0 + offset[0].numpy(), rtol=0, atol=1e-15)
    error = recording["e"][:, 0].numpy()  # (T, n) seed 0's error (no sensor: the true error)
    time = recording["time"].numpy()
    last_lap = time >= duration - 2 * math.pi
    np.testing.assert_allclose(metrics["steady_rms_joint_error"]["per_seed"][0],
                               np.sqrt((error[last_lap] ** 2).mean(0)), rtol=1e-9)
    over = np.abs(error).max(1) >= 0.05  # the on-track bound
    settled_from = time[np.nonzero(over)[0][-1] + 1] if over.any() else 0.0
    assert over[0] and not over[-1]  # it starts off track and settles
    assert metrics["settling_time"]["per_seed"][0] == pytest.approx(settled_from, abs=1e-12)
    assert metrics["steady_rms_joint_error"]["mean"][0] < metrics["rms_joint_error"]["mean"][0]
