"""The encoder between the arm and the controller (bias, quantisation, a differenced and filtered
velocity, a measurement delay): an SMC run against a NumPy loop on Pinocchio's dynamics whose
measurement is written here from the stages' definitions (neurosmc.simulation.encoder), fused
against eager with amounts per seed, a per-seed delay against one-seed runs, and the refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from conftest import PAPER_Q0, assert_round_off
from numpy_loop import closed_loop, moving_starts

from neurosmc.control import SlidingModeController
from neurosmc.experiment import build_reference
from neurosmc.robot import JointFriction, asset_path
from neurosmc.run import from_overrides, run
from neurosmc.simulation import Plant, SimulationSettings, TrajectoryRecorder, simulate
from neurosmc.simulation.encoder import Encoder
from neurosmc.trajectories import SlantedCircle

SAMPLES, DT, SEEDS = 80, 1e-3, 3
LAM, KC, KS, PHI = 10.0, 1.0, 100.0, 0.5  # a wide boundary layer: round-off is not amplified by chattering
COUNTS = np.array([4096.0, 8192.0, 2048.0])  # per revolution: 1.5e-3, 7.7e-4, 3.1e-3 rad a count
CUTOFF = np.array([50.0, 80.0, 40.0])  # Hz


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=SAMPLES * DT),
                           torch.tensor(PAPER_Q0))


class _Measurement:
    """Stages 2-5 for one seed in NumPy (no noise), from the module's definitions."""

    def __init__(self, bias, counts=None, differenced=False, cutoff=None, delay=0):
        self.bias, self.counts, self.differenced, self.cutoff, self.delay = bias, counts, differenced, cutoff, delay
        self.q_last, self.velocity, self.line, self.k = None, np.zeros(3), [], 0

    def __call__(self, q, qd):
        q_m = q + self.bias
        if self.counts is not None:
            step = 2 * math.pi / self.counts
            q_m = step * np.round(q_m / step)
        if self.differenced:
            raw = np.zeros(3) if self.q_last is None else (q_m - self.q_last) / DT
            keep = 0.0 if self.cutoff is None else np.exp(-2 * math.pi * self.cutoff * DT)
            self.velocity = keep * self.velocity + (1 - keep) * raw
            self.q_last, qd_m = q_m, self.velocity
        else:
            qd_m = qd
        now = (q_m, qd_m)
        if not self.line:
            self.line = [now] * self.delay
        full = [now, *self.line]
        seen, self.line = full[self.delay], full[:-1] if self.delay else []
        return seen


def _smc_through_encoder(k, e, ed, q_d, qd_d, qdd_d, encoder):
    """Eq. (17) with tanh switching on what the encoder gives of the true state."""
    q_m, qd_m = encoder(q_d - e, qd_d - ed)
    s = (qd_d - qd_m) + LAM * (q_d - q_m)
    return KC * s + KS * np.tanh(s / PHI), encoder


def _run(paper_arm, reference, encoder, backend="eager", q0=None, qd0=None, batch=SEEDS):
    q0, qd0 = moving_starts(batch) if q0 is None else (q0, qd0)
    recorder = TrajectoryRecorder(tuple(range(batch)), every=1)
    settings = SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2, backend=backend)
    result = simulate(Plant(paper_arm, JointFriction(1.0, 1.0), sensor=encoder), reference,
                      SlidingModeController(switching="tanh", boundary_layer=PHI), settings, q0, qd0, batch=batch,
                      observers=[recorder])
    return result, recorder.data


@pytest.mark.parametrize("stages", [
    {"bias_std": 0.01, "counts_per_revolution": COUNTS},
    {"velocity": "differenced", "velocity_cutoff": CUTOFF},
    {"counts_per_revolution": COUNTS, "velocity": "differenced", "velocity_cutoff": CUTOFF, "delay": 2,
     "bias_std": 0.005},
])
def test_each_stage_matches_a_numpy_loop(paper_arm, reference, stages):
    amounts = {k: torch.as_tensor(v) if isinstance(v, np.ndarray) else v for k, v in stages.items()}
    encoder = Encoder(range(SEEDS), 3, DT, **amounts)
    result, data = _run(paper_arm, reference, encoder)
    q_d, qd_d, qdd_d = (x[:SAMPLES].numpy() for x in (reference.q, reference.qd, reference.qdd))
    q0, qd0 = moving_starts(SEEDS)
    bias = np.zeros((SEEDS, 3)) if encoder.bias is None else encoder.bias.numpy()  # each seed's own draw
    runs = [closed_loop(asset_path("three_link_rods.urdf"), q0[b].numpy(), q_d, qd_d, qdd_d, _smc_through_encoder,
                        _Measurement(bias[b], stages.get("counts_per_revolution"),
                                     stages.get("velocity") == "differenced", stages.get("velocity_cutoff"),
                                     stages.get("delay", 0)), qd0=qd0[b].numpy()) for b in range(SEEDS)]
    assert_round_off(result.q, torch.tensor(np.stack([r[2] for r in runs])), 1e-9, "final q")
    assert_round_off(data["tau"], torch.tensor(np.stack([r[1] for r in runs], 1)), 1e-9, "tau")
    if "bias_std" in stages:
        assert float(np.abs(bias).min()) > 0 and float(np.abs(bias).max()) < 5 * stages["bias_std"]


def test_every_stage_runs_fused_equal_to_eager_with_amounts_per_seed(paper_arm, reference):
    encoder = Encoder(range(SEEDS), 3, DT, q_std=1e-4, qd_std=1e-3, bias_std=torch.tensor([[0.01], [0.0], [0.02]]),
                      counts_per_revolution=torch.tensor(COUNTS) * torch.tensor([[1.0], [2.0], [0.5]]),
                      velocity="differenced", velocity_cutoff=torch.tensor(CUTOFF), delay=torch.tensor([1, 0, 3]))
    (fused, fused_data), (eager, eager_data) = (_run(paper_arm, reference, encoder, backend)
                                                for backend in ("fused", "eager"))
    assert fused.path == "fused" and eager.path == "eager"
    assert_round_off(fused.q, eager.q, 1e-11, "q")
    assert_round_off(fused_data["tau"], eager_data["tau"], 1e-11, "tau")
    for key in ("sensor.q_last", "sensor.velocity", "sensor.line"):
        assert_round_off(fused.state[key], eager.state[key], 1e-11, key)


def test_a_delay_per_seed_is_each_seeds_run_with_its_delay(paper_arm, reference):
    delays = [0, 2, 1]
    q0, qd0 = moving_starts(SEEDS)
    batch, _ = _run(paper_arm, reference, Encoder(range(SEEDS), 3, DT, velocity="differenced",
                                                  delay=torch.tensor(delays)))
    for b, delay in enumerate(delays):
        alone, _ = _run(paper_arm, reference, Encoder([b], 3, DT, velocity="differenced", delay=delay),
                        q0=q0[b:b + 1], qd0=qd0[b:b + 1], batch=1)
        assert torch.equal(batch.q[b:b + 1], alone.q)


@pytest.mark.parametrize(("amounts", "said"), [
    ({"counts_per_revolution": 0}, "sensor.counts_per_revolution must be a positive finite number per joint"),
    ({"counts_per_revolution": [10.0, 20.0]}, "sensor.counts_per_revolution has shape (2,)"),
    ({"bias_std": -0.1}, "sensor.bias_std must be a non-negative finite number per joint"),
    ({"velocity": "estimated"}, "sensor.velocity must be one of exact, differenced"),
    ({"velocity_cutoff": 50.0}, "set sensor.velocity=differenced"),
    ({"velocity": "differenced", "velocity_cutoff": -1.0}, "sensor.velocity_cutoff must be a positive"),
    ({"delay": 0.5}, "sensor.delay must be a whole number of control samples"),
    ({"delay": -2}, "sensor.delay must be a non-negative whole number of samples"),
])
def test_bad_amounts_are_one_line_errors_naming_the_key(amounts, said):
    with pytest.raises(ValueError, match=said.replace("(", r"\(").replace(")", r"\)")) as caught:
        Encoder(range(SEEDS), 3, DT, **amounts)
    assert "\n" not in str(caught.value)


def test_a_grid_of_counts_and_delays_is_each_cells_run_in_one_batch():
    base = ["sim.num_seeds=2", "sim.duration=0.3", "logger=none", "figures=false", "sensor.velocity=differenced",
            "sensor.velocity_cutoff=100", "sensor.bias_std=0.001", "perturbation.sensor_noise_q=1e-5"]
    grid = run(from_overrides([*base, "grid={sensor.counts_per_revolution: [1024, 8192], sensor.delay: [0, 2]}"]),
               progress=False)
    assert grid.execution["path"] == "fused" and len(grid.slices) == 4
    means = set()
    for cell in grid.slices:
        counts, delay = cell.values["sensor.counts_per_revolution"], cell.values["sensor.delay"]
        alone = run(from_overrides([*base, f"sensor.counts_per_revolution={counts}", f"sensor.delay={delay}"]),
                    progress=False)
        torch.testing.assert_close(torch.tensor(cell.metrics["rms_joint_error"]["per_seed"]),
                                   torch.tensor(alone.slices[0].metrics["rms_joint_error"]["per_seed"]),
                                   rtol=1e-10, atol=1e-14, msg=str(cell.values))
        means.add(str(cell.metrics["rms_joint_error"]["mean"]))
    assert len(means) == 4
