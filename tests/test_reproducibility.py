"""The same config and seeds give bit-identical metrics (timings kept apart): run twice, on the
fused and the eager path, on one thread and on two; and the two paths agree to round-off."""

from __future__ import annotations

import json

import pytest
import torch
from conftest import PAPER_Q0, backend

from neurosmc.control import NeuroSlidingModeController
from neurosmc.experiment import build_plant, build_reference, run_configuration
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.networks import RBFLikeNetwork
from neurosmc.robot import JointFriction
from neurosmc.simulation import SimulationSettings
from neurosmc.trajectories import SlantedCircle

SEEDS = list(range(40, 61))  # 21 seeds: two threads get unequal shares of the fused kernel's vectors
TIMINGS = ("wall_time_s", "execution")


def _metrics(paper_arm, fast: bool, threads: int) -> dict:
    settings = SimulationSettings(duration=0.1, backend=backend(fast), num_threads=threads)
    reference = build_reference(paper_arm, SlantedCircle(), settings, torch.tensor(PAPER_Q0))
    plant = build_plant(paper_arm, JointFriction(), SEEDS, friction_scale_std=0.2, payload_mass_max=1.0,
                        sensor_noise_q=1e-4)
    out = run_configuration(plant, reference, NeuroSlidingModeController(), settings, torch.tensor(PAPER_Q0), SEEDS,
                            network_factory=RBFLikeNetwork, learning=MomentumFeedbackLearning())
    assert out.metrics["execution"]["path"] == ("fused" if fast else "eager")
    document = {k: v for k, v in out.metrics.items() if k not in TIMINGS}
    return json.loads(json.dumps(document, allow_nan=False))  # what metrics.json holds


@pytest.mark.parametrize("fast", [True, False], ids=["fused", "eager"])
def test_the_same_run_gives_the_same_bits(paper_arm, fast):
    first = _metrics(paper_arm, fast, threads=1)
    assert first == _metrics(paper_arm, fast, threads=1)  # run twice
    before = torch.get_num_threads()
    try:
        assert first == _metrics(paper_arm, fast, threads=2)  # and on two threads
    finally:
        torch.set_num_threads(before)


def test_the_fused_and_eager_paths_agree_to_round_off(paper_arm):
    fused, eager = _metrics(paper_arm, True, 1), _metrics(paper_arm, False, 1)
    assert fused.keys() == eager.keys()
    for name in ("rms_joint_error", "rms_cartesian_error", "lyapunov_max", "stability_margin"):
        got, want = torch.tensor(fused[name]["per_seed"]), torch.tensor(eager[name]["per_seed"])
        torch.testing.assert_close(got, want, rtol=1e-10, atol=1e-12, msg=name)
