"""Model-based controllers in closed loop: computed torque with the exact model tracks to the
precision of its control period; a model error shows; model-based SMC (eq. 9) holds the track."""

from __future__ import annotations

import pytest
import torch
from conftest import PAPER_Q0

from neurosmc.control import ComputedTorqueController, ModelSlidingModeController, PDController, SlidingModeController
from neurosmc.experiment import build_reference
from neurosmc.simulation import Plant, SimulationSettings, TrajectoryRecorder, simulate
from neurosmc.trajectories import JointSinusoid


def _max_error(arm, controller, dt, duration=0.5, plant_arm=None):
    settings = SimulationSettings(dt=dt, duration=duration)
    reference = build_reference(arm, JointSinusoid(), settings, torch.tensor(PAPER_Q0, dtype=torch.float64))
    recorder = TrajectoryRecorder((0,), 1)
    result = simulate(Plant(plant_arm or arm, None), reference, controller, settings, reference.q[0],
                      qd0=reference.qd[0], batch=1, observers=[recorder])  # frictionless, started on the trajectory
    assert result.path == "fused"
    return float((recorder.data["q_d"][:, None] - recorder.data["q"]).abs().max())


def test_computed_torque_with_the_exact_model_tracks_to_the_control_periods_precision(paper_arm):
    """Held over a control period the computed torque is exact at its start only: the error is of
    the period's order (it shrinks with dt), far below PD's, and a 30% mass error is seen at once."""
    exact = ComputedTorqueController(robot=paper_arm)
    coarse, fine = _max_error(paper_arm, exact, 1e-3), _max_error(paper_arm, exact, 2.5e-4)
    assert coarse < 1e-4 and fine < coarse / 3
    wrong = _max_error(paper_arm, ComputedTorqueController(robot=paper_arm, model_error={"mass_scale": 0.7}), 1e-3)
    pd = _max_error(paper_arm, PDController(), 1e-3)
    assert wrong > 30 * coarse and pd > 100 * coarse


def test_model_based_smc_tracks_with_a_model_error_where_plain_smc_loses_the_track(paper_arm):
    """Eq. (9) with the model 20% light and a 1 kg payload on the plant that it does not know, at a
    switching gain of 20: the model's feedforward carries the arm and the switching term covers the
    error (0.0025 rad on this machine), while the SMC of eq. (17) at the same gain, without a
    model, loses the track (2.9 rad)."""
    plant_arm = paper_arm.with_payload(torch.tensor([1.0], dtype=torch.float64))
    model = ModelSlidingModeController(robot=paper_arm, Ks=20.0, model_error={"mass_scale": 0.8})
    with_model = _max_error(paper_arm, model, 1e-3, duration=1.0, plant_arm=plant_arm)
    without = _max_error(paper_arm, SlidingModeController(Ks=20.0), 1e-3, duration=1.0, plant_arm=plant_arm)
    assert with_model < 0.01 and without > 0.5


def test_a_model_based_controller_without_the_arm_is_a_clear_error():
    with pytest.raises(ValueError, match="needs the arm"):
        ComputedTorqueController()
    with pytest.raises(ValueError, match="mass_scale"):
        ModelSlidingModeController(robot=object(), model_error={"mass_scale": -1.0})
