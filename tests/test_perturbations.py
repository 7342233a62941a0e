"""Per-seed plant perturbations: per-joint friction coefficients and a payload step (an arm that
changes during the run), drawn per seed, fused as eager, and what each changes."""

from __future__ import annotations

import pytest
import torch
from conftest import PAPER_Q0, ROUND_OFF, assert_round_off, backend

from neurosmc.control import NeuroSlidingModeController, SlidingModeController
from neurosmc.experiment import build_plant, build_reference
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.metrics import TrackingMetrics
from neurosmc.networks import RBFLikeNetwork
from neurosmc.networks.stacked import stacked
from neurosmc.robot import JointFriction
from neurosmc.simulation import (
    Plant,
    PlantChange,
    SensorNoise,
    SimulationSettings,
    TrajectoryRecorder,
    draw_perturbations,
    fused_loop,
    sensor_noise,
    simulate,
)
from neurosmc.trajectories import SlantedCircle

WIDTH = fused_loop.vector_width("double")
SEEDS = list(range(2 * WIDTH + 3))


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=0.06), torch.tensor(PAPER_Q0))


def _run(plant, reference, fast, seeds=SEEDS, duration=0.06, controller=None, observers=()):
    controller = controller or NeuroSlidingModeController()
    settings = SimulationSettings(dt=1e-3, duration=duration, backend=backend(fast))
    network = stacked(RBFLikeNetwork, seeds=seeds, n_inputs=9, n_outputs=3) if controller.uses_network else None
    metrics = TrackingMetrics(settle_time=0.01)
    recorder = TrajectoryRecorder((0, len(seeds) - 1), every=1)
    result = simulate(plant, reference, controller, settings, torch.tensor(PAPER_Q0), batch=len(seeds),
                      network=network, learning=MomentumFeedbackLearning() if network is not None else None,
                      observers=[metrics, recorder, *observers])
    return result, metrics, recorder


def _same(a, b, tol=ROUND_OFF):
    (ra, ma, reca), (rb, mb, recb) = a, b
    assert_round_off(ra.q, rb.q, tol, "q")
    assert_round_off(ra.qd, rb.qd, tol, "qd")
    for name, value in mb.per_seed().items():
        assert_round_off(ma.per_seed()[name], value, tol, name)
    assert_round_off(reca.data["q"], recb.data["q"], tol, "recorded q")


def test_a_payload_step_at_time_zero_is_a_payload_from_the_start(paper_arm, reference):
    mass = torch.linspace(0.2, 2.0, len(SEEDS), dtype=torch.float64)
    loaded = paper_arm.with_payload(mass)
    stepped = Plant(paper_arm, JointFriction(), PlantChange(0.0, loaded))
    for fast in (False, True):
        _same(_run(stepped, reference, fast), _run(Plant(loaded, JointFriction()), reference, fast))


def test_a_payload_step_changes_the_arm_from_its_sample_on_fused_as_eager(paper_arm, reference):
    """The step at 0.03 s: the same run as without it up to that sample, another after it; the
    stability monitors use the changed arm's D after it; the kernel equals the eager loop."""
    plant = build_plant(paper_arm, JointFriction(), SEEDS, payload_step_mass_max=2.0, payload_step_time=0.03)
    assert plant.change_sample(1e-3) == 30
    steps = draw_perturbations(SEEDS, payload_step_mass_max=2.0).payload_step
    assert float(steps.min()) > 0 and float(steps.std()) > 0.1  # each seed its own
    eager, fused = _run(plant, reference, False), _run(plant, reference, True)
    assert (eager[0].path, fused[0].path) == ("eager", "fused")
    _same(fused, eager)
    plain = _run(build_plant(paper_arm, JointFriction(), SEEDS), reference, False)
    q, q_plain = eager[2].data["q"], plain[2].data["q"]  # (T, 2, n): seeds 0 and B-1
    torch.testing.assert_close(q[:31], q_plain[:31], rtol=0, atol=0)  # the state at sample 30 is the same
    assert float((q[32:] - q_plain[32:]).abs().max()) > 1e-7  # the torque of sample 30 moves another arm

    class Watch:
        def start(self, *args):
            self.rows = []

        def on_sample(self, s):
            self.rows.append((s.q.clone(), s.control.surface.clone(), s.lyapunov.clone()))

    watch = Watch()
    _run(plant, reference, False, observers=[watch])
    for k, model in ((29, plant.robot), (30, plant.change.robot), (45, plant.change.robot)):
        q, s, lyapunov = watch.rows[k]
        want = 0.5 * torch.einsum("bi,bij,bj->b", s, model.mass_matrix(q), s)
        torch.testing.assert_close(lyapunov, want, rtol=1e-12, atol=1e-15)


def test_per_joint_friction_coefficients_are_drawn_per_seed_and_run_fused_as_eager(paper_arm, reference):
    plant = build_plant(paper_arm, JointFriction(1.0, 2.0), SEEDS, friction_scale_std=0.2,
                        friction_coefficient_std=0.3)
    k1, k2 = plant.friction.k1, plant.friction.k2
    assert k1.shape == k2.shape == (len(SEEDS), 3)
    assert float(k1.std(1).min()) > 0 and float((k2 / 2 - k1).abs().max()) > 0.01  # per joint, apart
    one = build_plant(paper_arm, JointFriction(1.0, 2.0), [SEEDS[5]], friction_scale_std=0.2,
                      friction_coefficient_std=0.3)
    torch.testing.assert_close(one.friction.k1[0], k1[5], rtol=0, atol=0)  # seed b alone draws the same
    common = build_plant(paper_arm, JointFriction(1.0, 2.0), SEEDS, friction_scale_std=0.2)
    assert common.friction.k1.shape == (len(SEEDS), 1)  # without it, the common scale as before
    scale = draw_perturbations(SEEDS, 0.2).friction_scale
    torch.testing.assert_close(common.friction.k1, scale, rtol=0, atol=0)
    _same(_run(plant, reference, True, controller=SlidingModeController()),
          _run(plant, reference, False, controller=SlidingModeController()))


def test_bad_perturbations_are_clear_errors(paper_arm):
    with pytest.raises(ValueError, match="friction_coefficient_std must be a non-negative number"):
        build_plant(paper_arm, JointFriction(), [0], friction_coefficient_std=-0.1)
    with pytest.raises(ValueError, match="a plant change's time must be a non-negative number"):
        build_plant(paper_arm, JointFriction(), [0], payload_step_mass_max=1.0, payload_step_time=float("nan"))


def test_sensor_noise_is_seeded_gaussian_and_independent_of_how_it_is_asked_for():
    noise = SensorNoise(list(range(64)), 3, q_std=0.01, qd_std=0.1)
    block = noise.block(0, 2000)  # (T, 2n, B)
    assert block.shape == (2000, 6, 64)
    q_part, qd_part = block[:, :3], block[:, 3:]
    assert abs(float(q_part.std()) - 0.01) < 2e-4 and abs(float(qd_part.std()) - 0.1) < 2e-3
    assert abs(float(q_part.mean())) < 2e-4
    flat = (block / noise.scale[None, :, None]).reshape(-1)
    kurtosis = float(((flat - flat.mean()) ** 4).mean() / flat.var() ** 2)
    assert abs(kurtosis - 3.0) < 0.05  # Gaussian tails, not uniform (1.8)
    lagged = torch.corrcoef(torch.stack([block[1:, 0, 0], block[:-1, 0, 0]]))[0, 1]
    seeds = torch.corrcoef(torch.stack([block[:, 0, 0], block[:, 0, 1]]))[0, 1]
    assert abs(float(lagged)) < 0.1 and abs(float(seeds)) < 0.1
    torch.testing.assert_close(noise.block(700, 5), block[700:705], rtol=0, atol=0)  # any cut, the same
    torch.testing.assert_close(noise.sample(1234), block[1234].t(), rtol=0, atol=0)
    in_torch = noise.block_in_torch(0, 2000)  # the C++ routine's arithmetic, in torch: the same to round-off
    torch.testing.assert_close(block, in_torch, rtol=4 * torch.finfo(torch.float64).eps, atol=1e-300)
    alone = SensorNoise([17], 3, q_std=0.01, qd_std=0.1)
    torch.testing.assert_close(alone.block(0, 2000)[..., 0], block[..., 17], rtol=0, atol=0)
    with pytest.raises(ValueError, match="sensor_noise_qd must be a non-negative number"):
        SensorNoise([0], 3, qd_std=-1.0)


@pytest.mark.every_isa
@pytest.mark.parametrize("q_std", [0.01, torch.linspace(0.01, 0.1, 13, dtype=torch.float64)])
def test_a_noise_block_in_groups_of_lanes_is_the_block_regrouped(q_std, monkeypatch):
    """What the fused kernel reads (a group of W lanes' samples contiguous, the lanes past the batch
    repeating its last seed, the stream's channels from an offset among others) is the block itself,
    bit for bit; both the C++ routine's arithmetic, in torch to round-off."""
    noise = SensorNoise(list(range(13)), 3, q_std=q_std, qd_std=0.1)
    block = noise.block(5, 40)  # (T, 2n, B)
    for width in (4, 8):
        groups = -(-13 // width)
        out = torch.full((groups, 40, 9, width), float("nan"), dtype=torch.float64)
        noise.fill(out, 5, 40, offset=2)
        lanes = out[:, :, 2:8].permute(1, 2, 0, 3).reshape(40, 6, groups * width)
        assert torch.equal(lanes[..., :13], block)
        assert torch.equal(lanes[..., 13:], block[..., 12:].expand(-1, -1, groups * width - 13))
        assert out[:, :, :2].isnan().all() and out[:, :, 8:].isnan().all()  # the other channels untouched
    torch.testing.assert_close(block, noise.block_in_torch(5, 40), rtol=4 * torch.finfo(torch.float64).eps,
                               atol=1e-300)
    with pytest.raises(ValueError, match="does not hold 13 seeds' 6 channels from channel 4"):
        noise.fill(torch.empty(2, 40, 9, 8, dtype=torch.float64), 5, 40, offset=4)
    monkeypatch.setattr(sensor_noise, "_kernel", lambda: None)  # where the routine does not build: torch's
    in_torch = noise.fill(torch.empty(2, 40, 6, 8, dtype=torch.float64), 5, 40).permute(1, 2, 0, 3).reshape(40, 6, 16)
    torch.testing.assert_close(in_torch[..., :13], block, rtol=4 * torch.finfo(torch.float64).eps, atol=1e-300)


def test_sensor_noise_reaches_the_controller_not_the_plant_fused_as_eager(paper_arm, reference):
    """The controller acts on noisy measurements, the metrics report the true error, and the
    kernel reads the same noise as the eager loop."""
    noisy = build_plant(paper_arm, JointFriction(), SEEDS, sensor_noise_q=1e-3, sensor_noise_qd=1e-2)
    exact = build_plant(paper_arm, JointFriction(), SEEDS)
    eager, fused = _run(noisy, reference, False), _run(noisy, reference, True)
    assert fused[0].path == "fused"
    _same(fused, eager)
    clean = _run(exact, reference, False)
    assert float((eager[0].q - clean[0].q).abs().max()) > 1e-6  # the noise moved the arm

    class Errors:
        def start(self, *args):
            self.rows = []

        def on_sample(self, s):
            self.rows.append((s.q_d - s.q, s.e))

    watch = Errors()
    _, metrics, _ = _run(noisy, reference, False, observers=[watch])
    true = torch.stack([t for t, _ in watch.rows])
    seen = torch.stack([e for _, e in watch.rows])
    assert float((seen - true).abs().max()) > 1e-4  # the controller's error is the noisy one
    torch.testing.assert_close(metrics.per_seed()["rms_joint_error"], true.square().mean(0).sqrt(), rtol=1e-12,
                               atol=0)


def test_fused_noise_blocks_do_not_depend_on_the_calls(paper_arm, reference, monkeypatch):
    noisy = build_plant(paper_arm, JointFriction(), SEEDS, sensor_noise_q=1e-3)
    whole = _run(noisy, reference, True)
    monkeypatch.setattr(fused_loop.runtime, "RECORD_BYTES", 2 * 6 * len(SEEDS) * 8 * 7)  # a call of at most ~7 samples
    _same(_run(noisy, reference, True), whole, tol=0)
