"""The fused loop (sim.fast with fuse): the whole closed loop as one generated kernel, against the
eager loop on the same seeds: final state, every observed sample, divergence, the learned weights."""

from __future__ import annotations

import math

import pytest
import torch
from conftest import PAPER_Q0

from neurosmc.codegen import cpu_kernel
from neurosmc.codegen.symbolic import helpers_source
from neurosmc.control import NeuroSlidingModeController, SlidingModeController
from neurosmc.experiment import build_plant, build_reference
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.networks import RBFLikeNetwork
from neurosmc.robot import JointFriction
from neurosmc.simulation import Plant, SimulationSettings, fused_loop, simulate
from neurosmc.trajectories import JointSinusoid, SlantedCircle

SEEDS = [0, 1, 2]  # not a multiple of the vector width: the padding is exercised


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=0.05), torch.tensor(PAPER_Q0))


class _Samples:
    """Keeps copies of what observers see."""

    def start(self, num_samples, batch, n):
        self.rows = []

    def on_sample(self, s):
        values = [s.q, s.qd, s.e, s.ed, s.control.tau, s.control.feedback, s.control.switching, s.control.surface,
                  s.position, s.active.to(s.q.dtype)[:, None]]
        if s.q_n is not None:
            values.append(s.q_n)
        if s.update_norm is not None:
            values += [s.update_norm[:, None], s.weight_norm[:, None]]
        self.rows.append(torch.cat(values, 1).clone())


def _run(plant, reference, controller, fast, duration=0.03, learning=True, observe=True, dtype=None, **settings):
    settings = SimulationSettings(dt=1e-3, duration=duration, substeps=2, fast=fast, **settings)
    robot = plant.robot
    network = None
    if controller.uses_network:
        network = RBFLikeNetwork(SEEDS, controller.input_size(3), 3, dtype=robot.dtype)
    rule = MomentumFeedbackLearning(learning_rate=torch.tensor([0.002, 0.004, 0.0])) if learning and network else None
    samples = _Samples()
    result = simulate(plant, reference, controller, settings, torch.tensor(PAPER_Q0, dtype=robot.dtype),
                      batch=len(SEEDS), network=network, learning=rule, observers=[samples] if observe else [])
    return result, samples, network, rule


def _perturbed_plant(paper_arm):
    return build_plant(paper_arm, JointFriction(1.0, 1.0), SEEDS, friction_scale_std=0.3, payload_mass_max=1.0)


def _assert_same_run(fast, eager, atol=1e-12):
    (r_fast, s_fast, net_fast, rule_fast), (r_eager, s_eager, net_eager, rule_eager) = fast, eager
    assert (r_fast.plant_path, r_eager.plant_path) == ("fused", "traced")
    torch.testing.assert_close(r_fast.q, r_eager.q, rtol=0, atol=atol)
    torch.testing.assert_close(r_fast.qd, r_eager.qd, rtol=0, atol=atol)
    assert torch.equal(r_fast.diverged_at, r_eager.diverged_at)
    if s_eager.rows:
        torch.testing.assert_close(torch.stack(s_fast.rows), torch.stack(s_eager.rows), rtol=atol, atol=atol)
    if net_eager is not None:
        torch.testing.assert_close(net_fast.weight, net_eager.weight, rtol=0, atol=atol)
        torch.testing.assert_close(net_fast.bias, net_eager.bias, rtol=0, atol=atol)
    if rule_eager is not None:
        for a, b in zip(rule_fast._previous, rule_eager._previous, strict=True):
            torch.testing.assert_close(a, b, rtol=0, atol=atol)
        torch.testing.assert_close(rule_fast.last_update_norm, rule_eager.last_update_norm, rtol=1e-9, atol=atol)
        torch.testing.assert_close(rule_fast.last_weight_norm, rule_eager.last_weight_norm, rtol=1e-9, atol=atol)


def test_fused_neuro_smc_equals_the_eager_loop(paper_arm, reference):
    """Per-seed payloads, friction and learning rates (one rate 0: that seed's weights stay), every
    observed sample and the learned weights, to 1e-12."""
    plant = _perturbed_plant(paper_arm)
    fast = _run(plant, reference, NeuroSlidingModeController(), True)
    eager = _run(plant, reference, NeuroSlidingModeController(), False)
    _assert_same_run(fast, eager)
    assert fast[2].weight.abs().amax((1, 2)).tolist()[2] == 0.0 < fast[2].weight.abs().max()  # rate 0 stays put
    assert (fast[0].q[0] - fast[0].q[1]).abs().max() > 1e-9  # the seeds differ


@pytest.fixture(scope="module")
def long_reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=0.3), torch.tensor(PAPER_Q0))


def test_unobserved_runs_many_samples_per_call_and_agree(paper_arm, long_reference):
    """Without observers the kernel runs from one progress report to the next (3 samples a call over
    300 samples), or the whole run in one call without a progress callback: the same numbers, bit
    for bit, as one call per sample, and the same learned weights; and the eager loop's to 1e-12."""
    plant = _perturbed_plant(paper_arm)
    settings = SimulationSettings(dt=1e-3, duration=0.3, substeps=2, fast=True)
    runs, reports = {}, []
    for mode in ("chunked", "one call", "stepwise", "eager"):
        network, rule = RBFLikeNetwork(SEEDS, 9, 3), MomentumFeedbackLearning()
        options = {"progress": lambda k, total: reports.append(k)} if mode == "chunked" else {}
        if mode == "stepwise":
            options["observers"] = [_Samples()]
        run_settings = SimulationSettings(dt=1e-3, duration=0.3, substeps=2) if mode == "eager" else settings
        result = simulate(plant, long_reference, NeuroSlidingModeController(), run_settings,
                          torch.tensor(PAPER_Q0), network=network, learning=rule, **options)
        runs[mode] = (result, network, rule)
    assert reports == [1, *range(4, 301, 3), 300]  # where the eager loop reports too
    reference_run = runs["stepwise"]
    for mode in ("chunked", "one call"):
        result, network, rule = runs[mode]
        assert torch.equal(result.q, reference_run[0].q) and torch.equal(result.qd, reference_run[0].qd)
        assert torch.equal(network.weight, reference_run[1].weight)
        assert torch.equal(rule._previous[0], reference_run[2]._previous[0])
    eager, fused = runs["eager"], runs["one call"]
    torch.testing.assert_close(fused[0].q, eager[0].q, rtol=0, atol=1e-12)
    torch.testing.assert_close(fused[1].weight, eager[1].weight, rtol=0, atol=1e-12)
    assert fused[1].weight.abs().max() > 1e-3  # it learned


def test_threads_split_the_seeds_without_changing_a_number(paper_arm, reference):
    seeds = list(range(200))
    plant = build_plant(paper_arm, JointFriction(1.0, 1.0), seeds, friction_scale_std=0.3, payload_mass_max=1.0)
    settings = SimulationSettings(dt=1e-3, duration=0.02, substeps=2, fast=True)
    results, before = [], torch.get_num_threads()
    try:
        for threads in (1, 2):
            torch.set_num_threads(threads)
            results.append(simulate(plant, reference, NeuroSlidingModeController(), settings,
                                    torch.tensor(PAPER_Q0), network=RBFLikeNetwork(seeds, 9, 3),
                                    learning=MomentumFeedbackLearning()))
    finally:
        torch.set_num_threads(before)
    assert torch.equal(results[0].q, results[1].q) and torch.equal(results[0].qd, results[1].qd)


def test_bad_shapes_are_clear_errors(paper_arm, reference):
    settings = SimulationSettings(duration=0.005, fast=True)
    plant = Plant(paper_arm, JointFriction())
    with pytest.raises(ValueError, match="takes 9 inputs, the controller gives 6"):
        simulate(plant, reference, NeuroSlidingModeController(network_inputs="error"), settings,
                 torch.tensor(PAPER_Q0), network=RBFLikeNetwork(SEEDS, 9, 3))
    with pytest.raises(ValueError, match="2 learning rates for 3 seeds"):
        simulate(plant, reference, NeuroSlidingModeController(), settings, torch.tensor(PAPER_Q0),
                 network=RBFLikeNetwork(SEEDS, 9, 3), learning=MomentumFeedbackLearning(torch.tensor([0.1, 0.2])))


def test_a_kernel_that_does_not_build_is_one_clear_line():
    with pytest.raises(cpu_kernel.KernelBuildError) as caught:
        cpu_kernel.build('extern "C" void kernel(double* x) { undefined_function(x); }', ["double*"])
    message = str(caught.value)
    assert "\n" not in message and "did not build" in message and "sim.fuse=false" in message
    assert "undefined_function" in caught.value.compiler_output


@pytest.mark.parametrize("case", ["smc", "fixed_network", "error_inputs", "euler", "position_friction"])
def test_fused_variants_equal_the_eager_loop(paper_arm, reference, case):
    plant = _perturbed_plant(paper_arm)
    controller, kwargs = NeuroSlidingModeController(), {}
    if case == "smc":
        controller = SlidingModeController(lam=8.0, Kc=[1.0, 2.0, 3.0], Ks=[90.0, 100.0, 110.0])
    elif case == "fixed_network":
        kwargs["learning"] = False
    elif case == "error_inputs":
        controller = NeuroSlidingModeController(network_inputs="error")
    elif case == "euler":
        kwargs["integrator"] = "semi_implicit_euler"
    else:
        plant = Plant(paper_arm, JointFriction(0.5, torch.tensor([0.2, 0.4, 0.6], dtype=torch.float64), "position"))
    fast = _run(plant, reference, controller, True, **kwargs)
    eager = _run(plant, reference, controller, False, **kwargs)
    _assert_same_run(fast, eager)


def test_a_diverging_seed_is_caught_at_the_same_sample(paper_arm, reference):
    k1 = torch.tensor([[1.0], [-3000.0], [1.0]], dtype=torch.float64)  # seed 1 pumps energy in
    plant = Plant(paper_arm, JointFriction(k1, 1.0))
    fast = _run(plant, reference, NeuroSlidingModeController(), True)
    eager = _run(plant, reference, NeuroSlidingModeController(), False)
    assert fast[0].diverged.tolist() == [False, True, False]
    assert fast[0].diverged_at[1] >= 0
    _assert_same_run(fast, eager)


def test_float32_fused_loop_tracks_the_eager_float32_loop(paper_arm, reference):
    """Every observed sample and the learned weights, to float32 round-off."""
    arm = type(paper_arm).from_urdf(paper_arm.urdf_path, dtype=torch.float32)
    plant = Plant(arm, JointFriction(1.0, 1.0))
    ref = reference.to(dtype=torch.float32)
    fast = _run(plant, ref, NeuroSlidingModeController(), True)
    eager = _run(plant, ref, NeuroSlidingModeController(), False)
    assert fast[0].plant_path == "fused" and fast[0].q.dtype == torch.float32
    torch.testing.assert_close(fast[0].q, eager[0].q, rtol=0, atol=1e-5)
    torch.testing.assert_close(torch.stack(fast[1].rows), torch.stack(eager[1].rows), rtol=1e-3, atol=1e-3)
    torch.testing.assert_close(fast[2].weight, eager[2].weight, rtol=1e-3, atol=1e-6)
    assert fast[2].weight.abs().max() > 1e-4


def test_seven_joint_arm_runs_fused(seven_dof_arm):
    """Any URDF chain: a 7-joint arm under SMC, fused against eager."""
    settings = SimulationSettings(duration=0.02)
    q0 = torch.linspace(-0.5, 0.5, 7, dtype=torch.float64)
    ref = build_reference(seven_dof_arm, JointSinusoid(), settings, q0)
    plant = Plant(seven_dof_arm, JointFriction(0.5, 0.5))
    runs = []
    for fast in (True, False):
        runs.append(simulate(plant, ref, SlidingModeController(), SimulationSettings(duration=0.02, fast=fast), q0,
                             batch=5))
    assert runs[0].plant_path == "fused"
    torch.testing.assert_close(runs[0].q, runs[1].q, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(runs[0].qd, runs[1].qd, rtol=1e-12, atol=1e-12)  # |q̇| reaches 20 rad/s


def test_other_components_fall_back_to_the_compiled_plant(paper_arm, reference):
    class Scaled(RBFLikeNetwork):
        pass

    controller = NeuroSlidingModeController()
    assert "RBFLikeNetwork" in fused_loop.unsupported(Plant(paper_arm), controller, Scaled(SEEDS, 9, 3), None)
    assert fused_loop.unsupported(Plant(paper_arm), controller, RBFLikeNetwork(SEEDS, 9, 3), None) is None

    class Counting(Plant):
        pass

    class Rule(MomentumFeedbackLearning):
        pass

    assert "Counting" in fused_loop.unsupported(Counting(paper_arm), controller, None, None)
    assert "Rule" in fused_loop.unsupported(Plant(paper_arm), controller, RBFLikeNetwork(SEEDS, 9, 3), Rule())
    arm32 = type(paper_arm).from_urdf(paper_arm.urdf_path, dtype=torch.float16)
    assert "float16" in fused_loop.unsupported(Plant(arm32), controller, None, None)
    settings = SimulationSettings(duration=0.005, fast=True)
    with pytest.warns(UserWarning, match="knows RBFLikeNetwork, not Scaled; the plant alone is compiled"):
        result = simulate(Plant(paper_arm, JointFriction()), reference, controller, settings,
                          torch.tensor(PAPER_Q0), network=Scaled(SEEDS, 9, 3), learning=MomentumFeedbackLearning())
    assert result.plant_path == "compiled"  # (fuse=False: tests/test_simulation.py)


@pytest.mark.parametrize("ctype, dtype, ulps", [("double", torch.float64, 2), ("float", torch.float32, 2)])
def test_generated_sincos_is_accurate(ctype, dtype, ulps):
    """The kernel's own sin and cos against torch's, over joint angles and far past them."""
    source = f"""
using V = at::vec::Vectorized<{ctype}>;
{helpers_source(ctype)}
extern "C" void kernel(const {ctype}* x, {ctype}* s, {ctype}* c, int64_t count) {{
    for (int64_t i = 0; i < count; i += V::size()) {{
        V out[2];
        sincos_v(V::loadu(x + i), out);
        out[0].store(s + i);
        out[1].store(c + i);
    }}
}}
"""
    kernel, _ = cpu_kernel.build(source, [f"const {ctype}*", f"{ctype}*", f"{ctype}*", "int64_t"])
    x = torch.cat([torch.linspace(-10, 10, 40001, dtype=torch.float64),
                   torch.linspace(-1e4, 1e4, 20001, dtype=torch.float64),
                   torch.tensor([0.0, -0.0, math.pi / 4, math.pi / 2, math.pi, 1e-300, -1e-8], dtype=torch.float64)])
    x = torch.cat([x, x[: (-x.numel()) % 64]]).to(dtype)  # a whole number of vectors
    s, c = torch.empty_like(x), torch.empty_like(x)
    kernel(x, s, c, x.numel())
    eps, tiny = torch.finfo(dtype).eps, torch.finfo(dtype).tiny
    for got, exact in ((s, torch.sin(x.double())), (c, torch.cos(x.double()))):
        error = (got.double() - exact).abs()
        assert (error <= ulps * eps).all(), f"worst absolute error {error.max().item():.3g}"
        small = x.abs() < 1  # near 0 sin x ~ x: relative accuracy there too
        assert (error[small] <= ulps * eps * exact[small].abs() + tiny).all()
    special = torch.tensor([float("nan"), float("inf"), -float("inf")] + [0.0] * 61, dtype=dtype)
    kernel(special, s[:64], c[:64], 64)
    assert torch.isnan(s[:3]).all() and torch.isnan(c[:3]).all()
