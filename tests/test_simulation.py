"""The batched closed loop: per-seed independence, divergence isolation, the learning cadence,
the batched SMC half of the comparison, and settings validation."""

from __future__ import annotations

import pytest
import torch
from conftest import PAPER_Q0, assert_round_off

from neurosmc.control import NeuroSlidingModeController, SlidingModeController
from neurosmc.experiment import build_plant, build_reference, run_comparison, run_configuration
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.networks import RBFLikeNetwork
from neurosmc.networks.stacked import stacked
from neurosmc.robot import JointFriction
from neurosmc.simulation import Plant, SimulationSettings, simulate
from neurosmc.simulation.mutation import PROBE_CALLS
from neurosmc.trajectories import SlantedCircle

SHORT = SimulationSettings(dt=1e-3, duration=0.03, plant_dt=5e-4)


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SHORT, torch.tensor(PAPER_Q0))


def _nsmc_run(paper_arm, reference, seeds, settings=SHORT, perturb=True):
    plant = build_plant(paper_arm, JointFriction(1.0, 1.0), seeds, friction_scale_std=0.3 if perturb else 0.0,
                        payload_mass_max=2.0 if perturb else 0.0)
    return run_configuration(plant, reference, NeuroSlidingModeController(), settings, torch.tensor(PAPER_Q0), seeds,
                             network_factory=RBFLikeNetwork, learning=MomentumFeedbackLearning(), record_seeds=())


def test_seed_b_of_a_batch_equals_the_one_seed_run(paper_arm, reference):
    batch = _nsmc_run(paper_arm, reference, [5, 6, 7])
    for b, seed in enumerate([5, 6, 7]):
        single = _nsmc_run(paper_arm, reference, [seed])
        torch.testing.assert_close(batch.result.q[b], single.result.q[0], rtol=0, atol=1e-12)
        torch.testing.assert_close(batch.result.qd[b], single.result.qd[0], rtol=0, atol=1e-12)
        for key in ("rms_joint_error", "max_abs_torque", "chattering"):
            torch.testing.assert_close(torch.tensor(batch.metrics[key]["per_seed"][b]),
                                       torch.tensor(single.metrics[key]["per_seed"][0]), rtol=1e-12, atol=0)
    # the seeds really differ (perturbations and hidden maps), so the check above has teeth
    assert (batch.result.q[0] - batch.result.q[1]).abs().max() > 1e-9


def test_same_seed_twice_is_identical(paper_arm, reference):
    a = _nsmc_run(paper_arm, reference, [3, 4])
    b = _nsmc_run(paper_arm, reference, [3, 4])
    assert torch.equal(a.result.q, b.result.q) and torch.equal(a.result.qd, b.result.qd)


def test_a_diverging_seed_is_frozen_and_the_others_go_on(paper_arm, reference):
    q0 = torch.tensor(PAPER_Q0)
    # seed 1 has strongly negative viscous friction: it pumps energy in and blows up
    k1 = torch.tensor([[1.0], [-3000.0], [1.0]], dtype=torch.float64)
    settings = SimulationSettings(dt=1e-3, duration=0.03, plant_dt=5e-4)
    plant = Plant(paper_arm, JointFriction(k1, 1.0))
    out = run_configuration(plant, reference, SlidingModeController(), settings, q0, [0, 1, 2], record_seeds=())
    assert out.result.diverged.tolist() == [False, True, False]
    assert out.metrics["diverged"] == 1
    assert out.result.diverged_at[1] >= 0 and out.result.diverged_at[0] == -1
    assert out.metrics["rms_joint_error"]["per_seed"][1] is None
    assert torch.isfinite(out.result.q).all() and torch.isfinite(out.result.qd).all()  # frozen at a finite state
    healthy = run_configuration(Plant(paper_arm, JointFriction(1.0, 1.0)), reference, SlidingModeController(),
                                settings, q0, [0, 1], record_seeds=())
    torch.testing.assert_close(out.result.q[[0, 2]], healthy.result.q, rtol=0, atol=1e-12)
    assert out.metrics["rms_joint_error"]["mean"] == pytest.approx(healthy.metrics["rms_joint_error"]["mean"],
                                                                 rel=1e-12)


class _CountingLearning(MomentumFeedbackLearning):
    calls = 0

    def update(self, *args, **kwargs):
        type(self).calls += 1
        return super().update(*args, **kwargs)


class _CountingPlant(Plant):
    calls = 0

    def acceleration(self, q, qd, tau):
        type(self).calls += 1
        return super().acceleration(q, qd, tau)


def test_learning_once_per_sample_and_rk4_substeps(paper_arm, reference):
    # the eager loop, op by op: count live calls
    settings = SimulationSettings(dt=1e-3, duration=0.01, plant_dt=5e-4, plant_kernel=False, backend="eager")
    controller = NeuroSlidingModeController()
    net = stacked(RBFLikeNetwork, [0, 1], controller.input_size(3), 3)
    _CountingLearning.calls = _CountingPlant.calls = 0
    simulate(_CountingPlant(paper_arm, JointFriction()), reference, controller, settings, torch.tensor(PAPER_Q0),
             network=net, learning=_CountingLearning())
    # once per sample, and twice before the first (the check that no component changes itself)
    assert _CountingLearning.calls == settings.num_samples + PROBE_CALLS == 10 + 2
    assert _CountingPlant.calls == settings.num_samples * 2 * 4  # 2 RK4 substeps of 4 stages


def test_smc_half_of_the_batched_comparison_is_plain_smc(paper_arm, reference):
    q0 = torch.tensor(PAPER_Q0)
    seeds = [0, 1]

    def plant_for(s):
        return build_plant(paper_arm, JointFriction(1.0, 1.0), s)

    smc, nsmc = run_comparison(plant_for, reference, NeuroSlidingModeController(), SHORT, q0, seeds,
                               RBFLikeNetwork, MomentumFeedbackLearning())
    plain = run_configuration(plant_for(seeds), reference, SlidingModeController(), SHORT, q0, seeds)
    torch.testing.assert_close(smc.result.q[:2], plain.result.q, rtol=0, atol=1e-13)
    for key in ("rms_joint_error", "rms_cartesian_error", "max_abs_torque", "chattering"):
        assert smc.metrics[key]["mean"] == pytest.approx(plain.metrics[key]["mean"], rel=1e-12)
    # the neuro half learns, so it is not the same run
    assert nsmc.metrics["rms_joint_error"]["mean"] != pytest.approx(plain.metrics["rms_joint_error"]["mean"],
                                                                    rel=1e-6)
    assert "q_n" in nsmc.recording and "q_n" not in smc.recording


class _Collect:
    """Keeps the batch size it was started with and each sample's e and q_n."""

    def start(self, num_samples, batch, n_joints):
        self.batch, self.e, self.q_n = batch, [], []

    def on_sample(self, s):
        self.e.append(s.e.clone())
        self.q_n.append(None if s.q_n is None else s.q_n.clone())


def test_half_observers_of_the_comparison_see_their_half_only(paper_arm, reference):
    """The SMC half's observer sees what an observer of a plain SMC run sees; the neuro half's sees
    its own seeds with their network output."""
    q0 = torch.tensor(PAPER_Q0)
    seeds = [0, 1]

    def plant_for(s):
        return build_plant(paper_arm, JointFriction(1.0, 1.0), s)

    smc_view, nsmc_view, plain_view, full_view = _Collect(), _Collect(), _Collect(), _Collect()
    run_comparison(plant_for, reference, NeuroSlidingModeController(), SHORT, q0, seeds, RBFLikeNetwork,
                   MomentumFeedbackLearning(), smc_observers=[smc_view], nsmc_observers=[nsmc_view])
    run_configuration(plant_for(seeds), reference, SlidingModeController(), SHORT, q0, seeds,
                      observers=[plain_view])
    run_configuration(plant_for(seeds), reference, NeuroSlidingModeController(), SHORT, q0, seeds,
                      RBFLikeNetwork, MomentumFeedbackLearning(), observers=[full_view])
    assert smc_view.batch == nsmc_view.batch == 2 and len(smc_view.e) == SHORT.num_samples
    torch.testing.assert_close(torch.stack(smc_view.e), torch.stack(plain_view.e), rtol=0, atol=1e-13)
    assert all(q_n is None for q_n in smc_view.q_n)
    torch.testing.assert_close(torch.stack(nsmc_view.e), torch.stack(full_view.e), rtol=0, atol=1e-13)
    torch.testing.assert_close(torch.stack(nsmc_view.q_n), torch.stack(full_view.q_n), rtol=0, atol=1e-13)
    assert torch.stack(nsmc_view.q_n).abs().max() > 0


def _perturbed_runs(paper_arm, reference, **variants):
    """Neuro-SMC on 3 perturbed seeds for 30 samples, once per settings variant, e.g.
    backend=("eager", "compiled")."""
    (name, values), = variants.items()
    runs = []
    for value in values:
        # the fast path here is the compiled plant (tests/test_fused_loop.py has the fused one)
        options = {"backend": "eager", name: value}
        settings = SimulationSettings(dt=1e-3, duration=0.03, substeps=2, **options)
        plant = build_plant(paper_arm, JointFriction(1.0, 1.0), [0, 1, 2], friction_scale_std=0.3, payload_mass_max=1.0)
        runs.append(run_configuration(plant, reference, NeuroSlidingModeController(), settings,
                                      torch.tensor(PAPER_Q0), [0, 1, 2], RBFLikeNetwork, MomentumFeedbackLearning(),
                                      record_seeds=()))
    return runs


def test_the_plant_kernel_equals_the_plant_op_by_op(paper_arm, reference):
    """The eager loop's plant as one generated kernel of the period, with per-seed payloads and
    friction (per-seed data of the kernel) on 3 seeds (a padded vector of seeds), to 1e-12."""
    runs = _perturbed_runs(paper_arm, reference, plant_kernel=(False, True))
    torch.testing.assert_close(runs[1].result.q, runs[0].result.q, rtol=0, atol=1e-12)
    torch.testing.assert_close(runs[1].result.qd, runs[0].result.qd, rtol=0, atol=1e-12)
    assert [r.result.plant_path for r in runs] == ["eager", "kernel"]
    assert (runs[0].result.q[0] - runs[0].result.q[1]).abs().max() > 1e-9  # the seeds differ


@pytest.mark.slow
def test_fast_path_equals_the_eager_one(paper_arm, reference):
    """The compiled plant on the entry-by-entry dynamics against the eager reference, with per-seed
    payloads and friction (so per-seed parameters flow through the compiled loop), to 1e-12."""
    eager, fast = _perturbed_runs(paper_arm, reference, backend=("eager", "compiled"))
    torch.testing.assert_close(fast.result.q, eager.result.q, rtol=0, atol=1e-12)
    torch.testing.assert_close(fast.result.qd, eager.result.qd, rtol=0, atol=1e-12)
    for key in ("rms_joint_error", "rms_cartesian_error", "max_abs_torque"):
        torch.testing.assert_close(torch.tensor(fast.metrics[key]["per_seed"]),
                                   torch.tensor(eager.metrics[key]["per_seed"]), rtol=1e-12, atol=1e-15)
    assert (eager.result.plant_path, fast.result.plant_path) == ("kernel", "compiled")
    assert (eager.result.q[0] - eager.result.q[1]).abs().max() > 1e-9  # the seeds differ


def test_substeps_or_plant_step():
    assert SimulationSettings(dt=2e-3).substeps == 2 and SimulationSettings(dt=2e-3).plant_dt == 1e-3
    assert SimulationSettings(dt=1e-3, plant_dt=2.5e-4).substeps == 4
    with pytest.raises(ValueError, match="disagrees"):
        SimulationSettings(dt=1e-3, plant_dt=5e-4, substeps=3)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"dt": 1e-3, "plant_dt": 3e-4}, "integer multiple"),
        ({"dt": 1e-3, "duration": 0.0105}, "whole number"),
        ({"dt": -1e-3}, "positive"),
        ({"integrator": "leapfrog"}, "integrator"),
    ],
)
def test_bad_settings_are_clear_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SimulationSettings(**kwargs)




@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_the_plant_kernel_alone_equals_the_integrator_op_by_op(paper_arm, dtype):
    """One period of the plant kernel against the library's integrator on the batched dynamics, from
    random states and torques of 5 seeds (a vector and a padded one), with friction, in both dtypes."""
    from neurosmc.simulation.fused_loop.plant_period import PlantPeriodKernel
    from neurosmc.simulation.integrators import INTEGRATORS, integrate

    plant = Plant(type(paper_arm).from_urdf(paper_arm.urdf_path, dtype=dtype), JointFriction(0.5, 2.0))
    settings = SimulationSettings(dt=1e-3, duration=0.01, substeps=3)
    generator = torch.Generator().manual_seed(3)
    q, qd, tau = (scale * torch.randn(5, 3, generator=generator, dtype=torch.float64).to(dtype)
                  for scale in (1.0, 2.0, 20.0))
    kernel = PlantPeriodKernel(plant, settings, 5)
    expected = integrate(INTEGRATORS["rk4"], lambda qq, qqd: plant.acceleration(qq, qqd, tau), q, qd,
                         settings.plant_dt, settings.substeps)
    for _ in range(2):  # a second call reads the new state, not the last one's
        got = kernel(q, qd, tau)
        for a, b in zip(got, expected, strict=True):
            assert a.dtype == dtype
            assert_round_off(a, b, 1e-12 if dtype == torch.float64 else 1e-5)
    assert (got[1] - qd).abs().min() > 0  # every seed and joint moved
