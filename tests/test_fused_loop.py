"""The fused loop (the fast path): the whole closed loop as one kernel generated from the
components' own torch code, against the eager loop on the same seeds: final state, every observed
sample, the metrics, the records, divergence, the learned weights and the rule's memory.

Batches span three SIMD vectors of seeds plus a remainder, so lanes, groups and padding are all
exercised."""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings

import pytest
import torch
from conftest import PAPER_Q0, ROUND_OFF, assert_round_off, backend

from neurosmc.codegen import arrays, cpu_kernel, torch_api
from neurosmc.codegen.symbolic import helpers_source
from neurosmc.control import (
    ComputedTorqueController,
    ModelSlidingModeController,
    NeuroSlidingModeController,
    PDController,
    SlidingModeController,
    TorqueCompensationController,
)
from neurosmc.experiment import build_plant, build_reference, run_configuration
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.metrics import TrackingMetrics
from neurosmc.networks import MLPNetwork, RBFLikeNetwork
from neurosmc.networks.stacked import stacked
from neurosmc.robot import JointFriction
from neurosmc.simulation import (
    FastPathError,
    FastPathFallback,
    Plant,
    SimulationSettings,
    TrajectoryRecorder,
    fused_loop,
    simulate,
)
from neurosmc.trajectories import JointSinusoid, SlantedCircle

WIDTH = fused_loop.vector_width("double")
SEEDS = list(range(3 * WIDTH + 3))  # three vector groups and a remainder


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=0.05), torch.tensor(PAPER_Q0))


class _Samples:
    """An ``on_sample`` observer: keeps a copy of every field of every sample."""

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


def _rates(batch):
    """Per-seed learning rates, one of them 0 (that seed's network stays at its initial weights)."""
    rates = torch.full((batch,), 0.002, dtype=torch.float64)
    rates[1::3] = 0.004
    rates[2] = 0.0
    return rates


def _run(plant, reference, controller, fast, duration=0.03, learning=True, observe=True, seeds=SEEDS,
         network_factory=RBFLikeNetwork, rule=None, progress=None, **settings):
    settings = SimulationSettings(dt=1e-3, duration=duration, substeps=2, backend=backend(fast), **settings)
    robot = plant.robot
    network = None
    if controller.uses_network and network_factory is not None:
        network = stacked(network_factory, seeds, controller.input_size(robot.n_joints), robot.n_joints,
                          robot.dtype, "cpu")
    if rule is None and learning and network is not None:
        rule = MomentumFeedbackLearning(learning_rate=_rates(len(seeds)))
    metrics = TrackingMetrics(settle_time=0.01, on_track_threshold=2e-3)  # judged over the short runs too
    observers = [_Samples(), metrics, TrajectoryRecorder((0, len(seeds) - 1), every=3)] if observe else []
    q0 = torch.tensor(PAPER_Q0, dtype=robot.dtype) if robot.n_joints == 3 else torch.linspace(-0.5, 0.5, 7)
    result = simulate(plant, reference, controller, settings, q0.to(robot.dtype), batch=len(seeds), network=network,
                      learning=rule if network is not None else None, observers=observers, progress=progress)
    return result, observers, network, rule


def _perturbed_plant(paper_arm, seeds=SEEDS):
    return build_plant(paper_arm, JointFriction(1.0, 1.0), seeds, friction_scale_std=0.3, payload_mass_max=1.0)


def _assert_same_run(fast, eager, tol=ROUND_OFF):
    """Two runs' numbers agree to round-off (relative to each quantity's size, conftest.assert_round_off)."""
    (r_fast, o_fast, net_fast, rule_fast), (r_eager, o_eager, net_eager, rule_eager) = fast, eager
    assert (r_fast.path, r_eager.path) == ("fused", "eager")
    assert_round_off(r_fast.q, r_eager.q, tol, "q")
    assert_round_off(r_fast.qd, r_eager.qd, tol, "qd")
    assert torch.equal(r_fast.diverged_at, r_eager.diverged_at)
    if o_eager:
        samples_fast, metrics_fast, recorder_fast = o_fast
        samples_eager, metrics_eager, recorder_eager = o_eager
        fields_fast, fields_eager = torch.stack(samples_fast.rows), torch.stack(samples_eager.rows)
        for column in range(fields_eager.shape[-1]):  # each field on its own scale (torques are 100s of N·m)
            assert_round_off(fields_fast[..., column], fields_eager[..., column], tol, f"sample field {column}")
        for name, value in metrics_eager.per_seed().items():
            assert_round_off(metrics_fast.per_seed()[name], value, tol, name)
        assert recorder_fast.data.keys() == recorder_eager.data.keys()
        for name, value in recorder_eager.data.items():
            assert_round_off(recorder_fast.data[name], value, tol, name)
    if net_eager is not None:
        for (name, p_fast), p_eager in zip(net_fast.named_parameters(), net_eager.parameters(), strict=True):
            assert_round_off(p_fast, p_eager, tol, name)
    if rule_eager is not None:
        for name, m in rule_eager.memory.items():
            assert_round_off(rule_fast.memory[name], m, tol, f"memory {name}")
        assert_round_off(rule_fast.last_update_norm, rule_eager.last_update_norm, tol, "update norm")
        assert_round_off(rule_fast.last_weight_norm, rule_eager.last_weight_norm, tol, "weight norm")


@pytest.mark.every_isa
def test_fused_neuro_smc_equals_the_eager_loop(paper_arm, reference):
    """Per-seed payloads, friction and learning rates (one rate 0: that seed's weights stay), every
    observed sample, the metrics, the records and the learned weights, to round-off."""
    plant = _perturbed_plant(paper_arm)
    fast = _run(plant, reference, NeuroSlidingModeController(), True)
    eager = _run(plant, reference, NeuroSlidingModeController(), False)
    _assert_same_run(fast, eager)
    weight = fast[2].weight
    assert weight[2].abs().max() == 0.0 < weight.abs().max()  # rate 0 stays put, the others learn
    assert (fast[0].q[0] - fast[0].q[1]).abs().max() > 1e-9  # the seeds differ
    assert fast[1][2].data["q"].shape == (10, 2, 3)  # every 3rd of 30 samples, seeds 0 and B-1


@pytest.mark.parametrize("case", ["smc", "fixed_network", "error_inputs", "euler", "position_friction",
                                  "no_friction", "momentum_zero", "lyapunov", "lyapunov_per_seed", "no_network",
                                  "pd", "smc_saturation", "nsmc_tanh", "torque_nn", "torque_nn_lyapunov",
                                  "computed_torque", "model_smc"])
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
    elif case == "position_friction":
        plant = Plant(paper_arm, JointFriction(0.5, torch.tensor([0.2, 0.4, 0.6], dtype=torch.float64), "position"))
    elif case == "no_friction":
        plant = Plant(paper_arm, None)
    elif case == "lyapunov":  # eq. (35), with a network whose inside weights learn too
        from neurosmc.learning import LyapunovLearning

        kwargs.update(rule=LyapunovLearning(40.0), network_factory=GaussianRBF)
    elif case == "lyapunov_per_seed":
        from neurosmc.learning import LyapunovLearning

        kwargs["rule"] = LyapunovLearning(_rates(len(SEEDS)) * 2e4)
    elif case == "no_network":  # network=none: the neuro-SMC law without q_n
        kwargs["network_factory"] = None
    elif case == "pd":
        controller = PDController(Kp=[400.0, 300.0, 200.0], Kd=40.0)
    # (inside a boundary layer the switching term is a gain Ks/φ: at φ = 0.02 that is 5000, which
    # amplifies the paths' different round-off past 1e-12 within the 30 samples; wider layers here)
    elif case == "smc_saturation":
        controller = SlidingModeController(switching="saturation", boundary_layer=[0.5, 1.0, 2.0])
    elif case == "nsmc_tanh":
        controller = NeuroSlidingModeController(switching="tanh", boundary_layer=0.5)
    elif case == "computed_torque":  # a model 20% light with a payload and the nominal friction
        controller = ComputedTorqueController(robot=paper_arm, friction=JointFriction(1.0, 1.0),
                                              model_error={"mass_scale": 0.8, "payload": 0.5, "friction": True})
    elif case == "model_smc":
        controller = ModelSlidingModeController(robot=paper_arm, switching="saturation", boundary_layer=0.5,
                                                model_error={"mass_scale": 1.1})
    elif case in ("torque_nn", "torque_nn_lyapunov"):
        controller = TorqueCompensationController(Kc=2.0)
        if case == "torque_nn_lyapunov":
            from neurosmc.learning import LyapunovLearning

            kwargs["rule"] = LyapunovLearning(400.0)
    else:
        kwargs["rule"] = MomentumFeedbackLearning(0.003, momentum=0.0)
    fast = _run(plant, reference, controller, True, **kwargs)
    eager = _run(plant, reference, controller, False, **kwargs)
    _assert_same_run(fast, eager)


class GaussianRBF(torch.nn.Module):
    """An architecture nobody else uses: Gaussian units exp(−‖u − c‖² / 2σ²) whose centres and
    widths learn with the output layer, a tanh output stage and a sigmoid gate. It follows the
    documented network protocol and is not known to the fused loop by name."""

    def __init__(self, n_inputs, n_outputs, hidden=5):
        super().__init__()
        self.centres = torch.nn.Parameter(torch.randn(hidden, n_inputs, dtype=torch.float64))  # (H, I), this seed's
        self.log_width = torch.nn.Parameter(torch.zeros(hidden, dtype=torch.float64))  # (H,)
        self.weight = torch.nn.Parameter(torch.full((hidden, n_outputs), 0.01, dtype=torch.float64))
        self.register_buffer("gate", 2 * torch.rand(1, dtype=torch.float64) - 1)  # (1,) fixed, this seed's

    def forward(self, u):
        distance = (u[None, :] - self.centres).pow(2).sum(-1)  # (H,)
        phi = torch.exp(-distance / (2 * torch.exp(self.log_width) ** 2))
        return torch.tanh(phi @ self.weight) * torch.sigmoid(self.gate)


def test_an_architecture_nobody_else_uses_runs_fused(paper_arm, reference):
    plant = _perturbed_plant(paper_arm)
    fast = _run(plant, reference, NeuroSlidingModeController(), True, network_factory=GaussianRBF)
    eager = _run(plant, reference, NeuroSlidingModeController(), False, network_factory=GaussianRBF)
    _assert_same_run(fast, eager)
    start = stacked(GaussianRBF, SEEDS, 9, 3)
    assert (fast[2].centres - start.centres).abs().max() > 1e-9  # the inside weights learned too
    assert (fast[2].log_width - start.log_width).abs().max() > 1e-12


# the paper's network (element by element) and one in the array form's loops, whose learning
# update's loops have a copy for groups where no seed is lost or caught (arrays.loops._specialised)
NETWORKS_BOTH_FORMS = pytest.mark.parametrize("network_factory", [
    RBFLikeNetwork, functools.partial(MLPNetwork, hidden=[16])], ids=["unrolled", "loops"])


@NETWORKS_BOTH_FORMS
def test_a_diverging_seed_is_caught_at_the_same_sample(paper_arm, reference, network_factory):
    k1 = torch.ones(len(SEEDS), 1, dtype=torch.float64)
    k1[WIDTH + 1] = -3000.0  # a seed of the second vector pumps energy in
    plant = Plant(paper_arm, JointFriction(k1, 1.0))
    fast = _run(plant, reference, NeuroSlidingModeController(), True, network_factory=network_factory)
    eager = _run(plant, reference, NeuroSlidingModeController(), False, network_factory=network_factory)
    assert fast[0].diverged.nonzero().flatten().tolist() == [WIDTH + 1]
    assert fast[0].diverged_at[WIDTH + 1] >= 0
    _assert_same_run(fast, eager)


@NETWORKS_BOTH_FORMS
def test_a_seed_whose_learning_update_is_not_finite_is_caught_at_that_sample(paper_arm, reference, network_factory):
    """A seed whose rate is inf makes a non-finite update at sample 0 (inf·0 or inf·x), before its
    state is touched: it is marked diverged at 0 (its state would only go bad at sample 1) and keeps
    the weights and memory it had, on both paths."""
    def rule():
        rule = MomentumFeedbackLearning(learning_rate=_rates(len(SEEDS)))
        rule.learning_rate[WIDTH + 1] = math.inf  # past the constructor's check: a numerical fault
        return rule

    plant = _perturbed_plant(paper_arm)
    fast = _run(plant, reference, NeuroSlidingModeController(), True, rule=rule(), network_factory=network_factory)
    eager = _run(plant, reference, NeuroSlidingModeController(), False, rule=rule(),
                 network_factory=network_factory)
    initial = dict(stacked(network_factory, SEEDS, 9, 3).named_parameters())
    for result, _, network, learned in (fast, eager):
        assert result.diverged.nonzero().flatten().tolist() == [WIDTH + 1]
        assert result.diverged_at[WIDTH + 1] == 0
        for name, p in network.named_parameters():  # its initial weights, finite
            assert torch.equal(p[WIDTH + 1], initial[name][WIDTH + 1]) and bool(torch.isfinite(p).all()), name
        assert all(bool(torch.isfinite(m).all()) for m in learned.memory.values())
    _assert_same_run(fast, eager)


def test_float32_with_payloads_tracks_the_eager_float32_loop(paper_arm, reference):
    """Every observed sample, the metrics and the learned weights, to float32 round-off."""
    arm = type(paper_arm).from_urdf(paper_arm.urdf_path, dtype=torch.float32)
    seeds = list(range(3 * fused_loop.vector_width("float") + 5))
    plant = build_plant(arm, JointFriction(1.0, 1.0), seeds, friction_scale_std=0.3, payload_mass_max=1.0)
    ref = reference.to(dtype=torch.float32)
    fast = _run(plant, ref, NeuroSlidingModeController(), True, seeds=seeds)
    eager = _run(plant, ref, NeuroSlidingModeController(), False, seeds=seeds)
    assert fast[0].path == "fused" and fast[0].q.dtype == torch.float32
    torch.testing.assert_close(fast[0].q, eager[0].q, rtol=0, atol=2e-5)
    # each field against its own size, at least 1 (q, e, ė in rad, rad/s; τ: 100s of N·m): float32
    # round-off carried over the run is at most 3.2e-6 of it here (ė, s), so 1e-5 holds; the old
    # rtol = atol = 1e-3 passed e wrong by 46% (5e-4 rad), which this fails by 50 times
    fields_fast, fields_eager = torch.stack(fast[1][0].rows), torch.stack(eager[1][0].rows)
    for column in range(fields_eager.shape[-1]):
        assert_round_off(fields_fast[..., column], fields_eager[..., column], 1e-5, f"sample field {column}")
    for name, value in eager[1][1].per_seed().items():
        # V = ½ sᵀ D s is quadratic in s (twice its relative round-off); sᵀṡ's sign may flip at round-off;
        # the margin k_m − ‖Δ‖∞ is a difference of numbers of about 100
        rtol = {"sliding_condition_fraction": 0.05}.get(name, 4e-3 if name.startswith("lyapunov") else 1e-3)
        atol = 1e-3 if name in ("stability_margin", "uncovered_max") else 1e-5
        if name == "settling_time":  # when the error came under the bound: float32 may cross it a sample apart
            atol = 1e-3 + 1e-9
        torch.testing.assert_close(fast[1][1].per_seed()[name], value, rtol=rtol, atol=atol, msg=name,
                                   equal_nan=name == "settling_time")  # NaN: not under the bound at the end
    torch.testing.assert_close(fast[2].weight, eager[2].weight, rtol=1e-3, atol=1e-6)
    assert fast[2].weight.abs().max() > 1e-4


def test_seven_joint_arm_runs_fused(seven_dof_arm):
    """Any URDF chain: a 7-joint arm under SMC, fused against eager."""
    settings = SimulationSettings(duration=0.02)
    q0 = torch.linspace(-0.5, 0.5, 7, dtype=torch.float64)
    ref = build_reference(seven_dof_arm, JointSinusoid(), settings, q0)
    plant = Plant(seven_dof_arm, JointFriction(0.5, 0.5))
    fast = _run(plant, ref, SlidingModeController(), True, duration=0.02, seeds=SEEDS[:WIDTH + 3])
    eager = _run(plant, ref, SlidingModeController(), False, duration=0.02, seeds=SEEDS[:WIDTH + 3])
    _assert_same_run(fast, eager)


@pytest.fixture(scope="module")
def long_reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=0.3), torch.tensor(PAPER_Q0))


def test_how_the_run_is_cut_into_calls_changes_no_number(paper_arm, long_reference, monkeypatch):
    """With a progress callback the kernel runs one sample, then calls sized by their wall time;
    without, the whole run in one call; with an every-sample observer, every sample recorded; with
    the tap buffers capped, many short calls: the same numbers bit for bit, and the eager loop's to
    1e-12."""
    plant = _perturbed_plant(paper_arm, SEEDS[:5])
    runs, reports = {}, []
    for mode in ("progress", "one call", "every sample", "capped", "eager"):
        network, rule = stacked(RBFLikeNetwork, SEEDS[:5], 9, 3), MomentumFeedbackLearning()
        options = {"progress": lambda k, total: reports.append(k)} if mode == "progress" else {}
        if mode == "every sample":
            options["observers"] = [_Samples()]
        if mode == "capped":  # calls of 2 samples, a recorder every 3rd: some calls record nothing
            options["observers"] = [TrajectoryRecorder((0, 4), every=3)]
            monkeypatch.setattr(fused_loop.runtime.KernelRun, "_most_samples_per_call", lambda self: 2)
        settings = SimulationSettings(dt=1e-3, duration=0.3, substeps=2,
                                      backend="eager" if mode == "eager" else "fused")
        result = simulate(plant, long_reference, NeuroSlidingModeController(), settings, torch.tensor(PAPER_Q0),
                          network=network, learning=rule, **options)
        monkeypatch.undo()
        runs[mode] = (result, network, rule, options.get("observers"))
    assert reports[0] == 1 and reports[-1] == 300 and reports == sorted(set(reports))
    reference_run = runs["every sample"]
    for mode in ("progress", "one call", "capped"):
        result, network, rule, _ = runs[mode]
        assert result.path == "fused"
        assert torch.equal(result.q, reference_run[0].q) and torch.equal(result.qd, reference_run[0].qd)
        assert torch.equal(network.weight, reference_run[1].weight)
        assert torch.equal(rule.memory["weight"], reference_run[2].memory["weight"])
    recorded = runs["capped"][3][0].data
    assert recorded["q"].shape == (100, 2, 3) and recorded["time"][1] == pytest.approx(3e-3)
    every_sample = torch.stack(reference_run[3][0].rows)  # (T, B, fields): q first
    assert torch.equal(recorded["q"][:, 0], every_sample[::3, 0, :3])
    assert torch.equal(recorded["q"][:, 1], every_sample[::3, 4, :3])
    eager, fused = runs["eager"], runs["one call"]
    assert_round_off(fused[0].q, eager[0].q)
    assert_round_off(fused[1].weight, eager[1].weight)
    assert fused[1].weight.abs().max() > 1e-3  # it learned


@pytest.mark.parametrize("wide", [False, True], ids=["unrolled", "loops"])
def test_threads_split_the_seeds_without_changing_a_number(paper_arm, reference, wide):
    """Any number of threads, more than the cores too (each its own scratch space where the array
    form keeps its tensors: the wide network's loops)."""
    from neurosmc.networks import MLPNetwork

    seeds = list(range(200))
    plant = build_plant(paper_arm, JointFriction(1.0, 1.0), seeds, friction_scale_std=0.3, payload_mass_max=1.0)
    results = []
    many = 2 * cpu_kernel.available_cores() + 1
    for threads in (1, 2, many):
        settings = SimulationSettings(dt=1e-3, duration=0.02, substeps=2, backend="fused", num_threads=threads)
        network = stacked(MLPNetwork, seeds, 9, 3, hidden=[16]) if wide else stacked(RBFLikeNetwork, seeds, 9, 3)
        results.append(simulate(plant, reference, NeuroSlidingModeController(), settings, torch.tensor(PAPER_Q0),
                                network=network, learning=MomentumFeedbackLearning()))
    assert [r.threads for r in results] == [1, 2, many]
    for other in results[1:]:
        assert torch.equal(results[0].q, other.q) and torch.equal(results[0].qd, other.qd)


def test_a_gain_sweep_builds_one_kernel(paper_arm, reference):
    """Gains, λ, friction coefficients and the learning rate are run-time data of the kernel: a
    new value is the same source (a cache hit), and the kernel still computes with the new value."""
    settings = SimulationSettings(duration=0.01, backend="fused")
    loops = []
    for ks, lam, k1, rate in ((100.0, 10.0, 1.0, 0.002), (40.0, 6.0, 0.3, 0.01)):
        network = stacked(RBFLikeNetwork, SEEDS[:3], 9, 3)
        controller = NeuroSlidingModeController(lam=lam, Ks=ks)
        loops.append(fused_loop.FusedClosedLoop(
            Plant(paper_arm, JointFriction(k1, 1.0)), reference, controller, settings,
            torch.tensor(PAPER_Q0).expand(3, 3).double(), torch.zeros(3, 3, dtype=torch.float64), network,
            MomentumFeedbackLearning(rate)))
    assert loops[0].source == loops[1].source
    plant = Plant(paper_arm, JointFriction(0.3, 1.0))
    fast = _run(plant, reference, NeuroSlidingModeController(lam=6.0, Ks=40.0), True, seeds=SEEDS[:3],
                rule=MomentumFeedbackLearning(0.01))
    eager = _run(plant, reference, NeuroSlidingModeController(lam=6.0, Ks=40.0), False, seeds=SEEDS[:3],
                 rule=MomentumFeedbackLearning(0.01))
    _assert_same_run(fast, eager)


class _Unlowerable(RBFLikeNetwork):
    def forward(self, u):
        return torch.special.erfcx(super().forward(u))  # an operation the lowering does not know


def test_an_unsupported_operation_falls_back_with_one_line_naming_it(paper_arm, reference):
    plant = Plant(paper_arm, JointFriction())
    settings = SimulationSettings(duration=0.005)  # backend="auto"
    with pytest.warns(FastPathFallback) as caught:
        result = simulate(plant, reference, NeuroSlidingModeController(), settings, torch.tensor(PAPER_Q0),
                          network=stacked(_Unlowerable, SEEDS[:3], 9, 3), learning=MomentumFeedbackLearning())
    message = str(caught[0].message)
    assert result.path == "eager" and "erfcx" in message and "_Unlowerable" in message and "\n" not in message
    assert result.fallback in message
    with pytest.raises(FastPathError, match="erfcx"):
        simulate(plant, reference, NeuroSlidingModeController(), SimulationSettings(duration=0.005, backend="fused"),
                 torch.tensor(PAPER_Q0), network=stacked(_Unlowerable, SEEDS[:3], 9, 3),
                 learning=MomentumFeedbackLearning())


class _TwoUnlowerable(RBFLikeNetwork):
    def forward(self, u):
        out = super().forward(u)
        return torch.special.erfcx(out) + torch.special.bessel_j0(out)


class _UnlowerableFriction(JointFriction):
    def forward(self, q, qd):
        return super().forward(q, qd) + 0.0 * torch.special.i1(qd)


def test_every_unsupported_operation_of_every_component_is_named_at_once(paper_arm, reference):
    plant = Plant(paper_arm, _UnlowerableFriction())
    with pytest.warns(FastPathFallback) as caught:
        result = simulate(plant, reference, NeuroSlidingModeController(), SimulationSettings(duration=0.003),
                          torch.tensor(PAPER_Q0), network=stacked(_TwoUnlowerable, SEEDS[:3], 9, 3),
                          learning=MomentumFeedbackLearning())
    message = str(caught[0].message)
    assert result.path == "eager" and "\n" not in message
    for named in ("_TwoUnlowerable", "special_erfcx", "special_bessel_j0", "_UnlowerableFriction", "special_i1"):
        assert named in message, (named, message)


def test_a_failure_inside_the_kernels_generation_falls_back_in_one_line(paper_arm, reference, monkeypatch):
    """Not only the expected refusals: anything going wrong while the kernel is generated is the
    one-line fallback (sim.backend=auto) or error (sim.backend=fused), never a traceback."""
    def broken(self, *args, **kwargs):
        raise IndexError("list index out of range")

    monkeypatch.setattr(fused_loop.codegen.KernelCode, "sample", broken)
    with pytest.warns(FastPathFallback, match=r"could not be generated .*IndexError: list index out of range"):
        result = simulate(Plant(paper_arm), reference, SlidingModeController(), SimulationSettings(duration=0.003),
                          torch.tensor(PAPER_Q0), batch=2)
    assert result.path == "eager"
    with pytest.raises(FastPathError, match="IndexError"):
        simulate(Plant(paper_arm), reference, SlidingModeController(), SimulationSettings(duration=0.003,
                                                                                          backend="fused"),
                 torch.tensor(PAPER_Q0), batch=2)


class _MixesSeeds(torch.nn.Module):
    """A batched module handed to simulate() as the network (make_network builds per-seed modules
    only, which cannot): its output reads the other seeds', so it is not per seed."""

    def __init__(self, seeds):
        super().__init__()
        self.inner = stacked(RBFLikeNetwork, seeds, 9, 3)

    def forward(self, u):
        return self.inner(u) + self.inner(u).mean(0)


def test_a_network_that_mixes_seeds_is_not_fused(paper_arm, reference):
    with pytest.warns(FastPathFallback, match="mixes seeds"):
        result = simulate(Plant(paper_arm), reference, NeuroSlidingModeController(),
                          SimulationSettings(duration=0.005), torch.tensor(PAPER_Q0), batch=3,
                          network=_MixesSeeds(SEEDS[:3]))
    assert result.path == "eager"


class _MixingController(NeuroSlidingModeController):
    """A batched component whose torque reads the other seeds' (a batch-wide mean): a capture of
    one seed cannot see it (the mean of one row is the row)."""

    def __call__(self, e, ed, q_n=None):
        out = super().__call__(e, ed, q_n)
        return dataclasses.replace(out, tau=out.tau - 0.5 * out.tau.mean(0))


def test_a_controller_that_mixes_seeds_is_not_fused(paper_arm, reference):
    """Fused, it would compute every seed alone (τ/2 where the eager loop subtracts the batch's
    mean): it runs eagerly with one line saying so, or is refused with backend=fused."""
    plant, q0 = Plant(paper_arm, JointFriction()), torch.tensor(PAPER_Q0)
    with pytest.warns(FastPathFallback, match="_MixingController / RBFLikeNetwork mixes seeds") as notice:
        result = simulate(plant, reference, _MixingController(), SimulationSettings(duration=0.005), q0, batch=3,
                          network=stacked(RBFLikeNetwork, SEEDS[:3], 9, 3))
    assert result.path == "eager" and "\n" not in str(notice[0].message)
    with pytest.raises(FastPathError, match="mixes seeds"):
        simulate(plant, reference, _MixingController(), SimulationSettings(duration=0.005, backend="fused"), q0,
                 batch=3, network=stacked(RBFLikeNetwork, SEEDS[:3], 9, 3))
    alone = simulate(plant, reference, _MixingController(), SimulationSettings(duration=0.005), q0, batch=1,
                     network=stacked(RBFLikeNetwork, SEEDS[:1], 9, 3))
    assert alone.path == "fused"  # one seed mixes with nothing


class _MixingInput(NeuroSlidingModeController):
    """The network's input less the batch's mean: the output weights start at zero, so only the
    learned update (through the gradient, ψ(u)) shows it at the first sample."""

    def network_input(self, q_d, qd_d, qdd_d, e, ed):
        u = super().network_input(q_d, qd_d, qdd_d, e, ed)
        return u - u.mean(0)


def test_a_network_input_that_mixes_seeds_is_not_fused(paper_arm, reference):
    with pytest.warns(FastPathFallback, match="mixes seeds"):
        result = simulate(Plant(paper_arm, JointFriction()), reference, _MixingInput(network_inputs="error"),
                          SimulationSettings(duration=0.005), torch.tensor(PAPER_Q0), batch=3,
                          network=stacked(RBFLikeNetwork, SEEDS[:3], 6, 3), learning=MomentumFeedbackLearning())
    assert result.path == "eager"


class _Saturation:
    """An accumulator with integer and boolean state: samples at the switching bound, and whether
    |τ| ever passed 150 N·m."""

    def start(self, num_samples, batch, n):
        pass

    def initial_state(self, batch, n, dtype=torch.float64, device="cpu"):
        return {"saturated": torch.zeros(batch, n, dtype=torch.long, device=device),
                "ever_high": torch.zeros(batch, dtype=torch.bool, device=device)}

    def accumulate(self, state, s):
        at_bound = (s.control.switching.abs() >= 100.0) & s.active[:, None]
        return {"saturated": state["saturated"] + at_bound.long(),
                "ever_high": state["ever_high"] | (s.control.tau.abs() > 150.0).any(-1)}

    def finish(self, state):
        self.state = state


def test_an_accumulator_with_integer_and_boolean_state(paper_arm, reference):
    plant = _perturbed_plant(paper_arm)
    runs = []
    for fast in (True, False):
        observer = _Saturation()
        result = simulate(plant, reference, NeuroSlidingModeController(), SimulationSettings(duration=0.03,
                                                                                             backend=backend(fast)),
                          torch.tensor(PAPER_Q0), network=stacked(RBFLikeNetwork, SEEDS, 9, 3),
                          learning=MomentumFeedbackLearning(), observers=[observer])
        runs.append((result.path, observer.state))
    (fast_path, fast), (eager_path, eager) = runs
    assert (fast_path, eager_path) == ("fused", "eager")
    assert fast["saturated"].dtype == torch.long and fast["ever_high"].dtype == torch.bool
    assert torch.equal(fast["saturated"], eager["saturated"]) and torch.equal(fast["ever_high"], eager["ever_high"])
    assert fast["saturated"].max() > 0


def test_a_per_seed_tensor_without_the_seed_dimension_is_not_fused(paper_arm, reference):
    """A (1, n) friction coefficient broadcasts in eager torch, but a per-seed buffer needs B first."""
    plant = Plant(paper_arm, JointFriction(torch.ones(1, 3, dtype=torch.float64), 1.0))
    with pytest.warns(FastPathFallback, match=r"JointFriction.k1 has shape \(1, 3\)"):
        result = simulate(plant, reference, SlidingModeController(), SimulationSettings(duration=0.005),
                          torch.tensor(PAPER_Q0), batch=4)
    assert result.path == "eager"


def test_bad_shapes_are_clear_errors(paper_arm, reference):
    settings = SimulationSettings(duration=0.005, backend="fused")
    plant = Plant(paper_arm, JointFriction())
    with pytest.raises(ValueError, match="does not take the controller's 6 inputs"):
        simulate(plant, reference, NeuroSlidingModeController(network_inputs="error"), settings,
                 torch.tensor(PAPER_Q0), network=stacked(RBFLikeNetwork, SEEDS[:3], 9, 3))
    with pytest.raises(ValueError, match="2 per-seed values of the rule's learning_rate for 3 seeds"):
        simulate(plant, reference, NeuroSlidingModeController(), settings, torch.tensor(PAPER_Q0),
                 network=stacked(RBFLikeNetwork, SEEDS[:3], 9, 3),
                 learning=MomentumFeedbackLearning(torch.tensor([0.1, 0.2])))


def test_a_kernel_that_does_not_build_reports_the_compilers_first_error():
    with pytest.raises(cpu_kernel.KernelBuildError) as caught:
        cpu_kernel.build('extern "C" void kernel(double* x) { undefined_function(x); }', ["double*"])
    message = str(caught.value)
    assert "\n" not in message and "did not build" in message
    assert "error: " in message and "undefined_function" in message and "was not declared" in message
    assert "C++ compile error" not in message  # the tool chain's banner is not the error
    assert "only sim.backend=eager runs" in message
    assert "Command:" in caught.value.compiler_output


def test_first_compiler_error_without_a_compiler():
    assert torch_api.first_compiler_error("C++ compile error\n\nCommand:\ng++ x.cpp\n\nOutput:\n"
                                          "/bin/sh: 1: g++: not found\n") == "/bin/sh: 1: g++: not found"


def test_run_configuration_records_how_it_ran(paper_arm, reference):
    out = run_configuration(Plant(paper_arm, JointFriction()), reference, SlidingModeController(),
                            SimulationSettings(duration=0.01), torch.tensor(PAPER_Q0), SEEDS[:4])
    assert out.result.path == "fused" and out.result.threads >= 1 and out.result.setup_time_s > 0


@pytest.mark.every_isa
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


def test_no_warning_on_the_fused_path(paper_arm, reference):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = simulate(Plant(paper_arm, JointFriction()), reference, SlidingModeController(),
                          SimulationSettings(duration=0.005), torch.tensor(PAPER_Q0), batch=2)
    assert result.path == "fused"


class _DerivedTap:
    """A tap with a derive: keeps every block of records (copies)."""

    def __init__(self, derive, seeds=None, every=2):
        self.derive, self.seeds, self.every = derive, seeds, every
        self.blocks = []

    def start(self, num_samples, batch, n):
        self.blocks = []

    def tap(self):
        from neurosmc.simulation.observers import Tap

        return Tap(fields=("active", "tau"), every=self.every, seeds=self.seeds, derive=self.derive)

    def on_records(self, records):
        self.blocks.append({k: v.clone() if isinstance(v, torch.Tensor) else v for k, v in records.items()})

    def joined(self, name):
        return torch.cat([b[name] for b in self.blocks])


def _derive(sample):
    """Quantities of the sample: a distance, a mask, a row of two and one with no network."""
    out = {"distance": (sample.position_d - sample.position).norm(dim=-1), "pushing": sample.control.tau > 0,
           "pair": torch.stack([sample.e[:, 0] * sample.ed[:, 1], sample.time + 0 * sample.q[:, 0]], 1)}
    if sample.q_n is not None:
        out["compensation"] = sample.q_n.abs()
    return out


@pytest.mark.parametrize("seeds", [None, (1, WIDTH + 2, 3 * WIDTH + 2)])
def test_a_taps_derived_quantities_are_computed_in_the_kernel_as_eager(paper_arm, reference, seeds):
    """records["derived"] (R, C, S) from the tap's own derive, its columns, and the plain fields,
    fused as eager; for all seeds and for a few (across groups)."""
    plant = _perturbed_plant(paper_arm)
    taps = []
    for fast in (True, False):
        tap = _DerivedTap(_derive, seeds)
        result = simulate(plant, reference, NeuroSlidingModeController(), SimulationSettings(duration=0.03,
                                                                                             backend=backend(fast)),
                          torch.tensor(PAPER_Q0), network=stacked(RBFLikeNetwork, SEEDS, 9, 3),
                          learning=MomentumFeedbackLearning(), observers=[tap])
        assert result.path == ("fused" if fast else "eager")
        taps.append(tap)
    fast, eager = taps
    assert fast.blocks[0]["columns"] == eager.blocks[0]["columns"] == [
        ("distance", 1), ("pushing", 3), ("pair", 2), ("compensation", 3)]
    width = 3 * WIDTH + 3 if seeds is None else len(seeds)
    assert fast.joined("derived").shape == (15, 9, width)  # every 2nd of 30 samples
    assert_round_off(fast.joined("derived"), eager.joined("derived"))
    assert_round_off(fast.joined("tau"), eager.joined("tau"))
    assert torch.equal(fast.joined("index"), eager.joined("index"))
    assert fast.joined("derived")[:, 1:4].unique().tolist() == [0.0, 1.0]  # the mask, as numbers


def test_a_seed_subset_without_a_network_derives_as_if_there_were_none(paper_arm, reference):
    """The SMC half of a joint run: its tap's derive sees no q_n, fused and eager alike."""
    from neurosmc.simulation import SeedSubset

    plant = _perturbed_plant(paper_arm)
    half = len(SEEDS) // 2
    columns = []
    for fast in (True, False):
        tap = _DerivedTap(_derive)
        simulate(plant, reference, NeuroSlidingModeController(), SimulationSettings(duration=0.03,
                                                                                    backend=backend(fast)),
                 torch.tensor(PAPER_Q0), network=stacked(RBFLikeNetwork, SEEDS, 9, 3),
                 learning=MomentumFeedbackLearning(),
                 observers=[SeedSubset(tap, slice(0, half), network=False)])
        columns.append((tap.blocks[0]["columns"], tap.joined("derived")))
    (fast_columns, fast), (eager_columns, eager) = columns
    assert fast_columns == eager_columns == [("distance", 1), ("pushing", 3), ("pair", 2)]
    assert fast.shape[2] == half
    assert_round_off(fast, eager)


def test_a_derive_that_is_not_per_seed_is_a_clear_error(paper_arm, reference):
    tap = _DerivedTap(lambda sample: {"total": sample.e.sum()})
    with pytest.raises(ValueError, match="derive gave total of shape"):
        simulate(_perturbed_plant(paper_arm), reference, SlidingModeController(),
                 SimulationSettings(duration=0.01, backend="eager"), torch.tensor(PAPER_Q0), batch=len(SEEDS),
                 observers=[tap])


@pytest.mark.parametrize("name", ["gaussian_rbf", "gaussian_rbf_learned_centres", "mlp_tanh_two_layers", "mlp_relu",
                                  "mlp_tanh_wide", "gaussian_rbf_loops"])
def test_the_shipped_architectures_run_fused_as_eager(paper_arm, reference, name):
    """gaussian_rbf (fixed and learned centres) and mlp (tanh, two layers; relu): every sample, the
    metrics, records and learned weights, to round-off, with the input range of the reference.
    Below the unroll limit (each weight its own statements) and above it: an MLP whose hidden
    layers have more weights than the limit (loops for them, the small output layer unrolled), and
    a network at limit 0 (every tensor of every component in loops)."""
    import functools

    from neurosmc.experiment import network_input_range
    from neurosmc.networks import GaussianRBFNetwork, MLPNetwork

    controller = NeuroSlidingModeController()
    bounds = network_input_range(controller, reference)
    factory = {"gaussian_rbf": functools.partial(GaussianRBFNetwork, hidden_units=6, input_range=bounds),
               "gaussian_rbf_learned_centres": functools.partial(GaussianRBFNetwork, hidden_units=6,
                                                                 learn_centres=True, input_range=bounds),
               "mlp_tanh_two_layers": functools.partial(MLPNetwork, hidden=[5, 4], input_range=bounds),
               "mlp_relu": functools.partial(MLPNetwork, hidden=[6], activation="relu"),
               "mlp_tanh_wide": functools.partial(MLPNetwork, hidden=[16, 12], input_range=bounds),
               "gaussian_rbf_loops": functools.partial(GaussianRBFNetwork, hidden_units=6, learn_centres=True,
                                                       input_range=bounds)}[name]
    limit = {"gaussian_rbf_loops": 0}.get(name, arrays.UNROLL_LIMIT)
    if name == "mlp_tanh_wide":
        assert 9 * 16 > limit and 16 * 12 > limit and 12 * 3 < limit  # both forms in one kernel
    plant = _perturbed_plant(paper_arm)
    fast = _run(plant, reference, controller, True, network_factory=factory, unroll_limit=limit)
    eager = _run(plant, reference, controller, False, network_factory=factory)
    # loops sum a product in another order than torch's batched products (and than the unrolled
    # trees): ulps (2e-16 after 5 samples) that the closed loop's feedback grows to ~1e-10 over the
    # 30 samples with the wide network's larger gain
    _assert_same_run(fast, eager, ROUND_OFF if name in ("mlp_tanh_two_layers", "mlp_relu", "gaussian_rbf",
                                                        "gaussian_rbf_learned_centres") else 100 * ROUND_OFF)
    start = stacked(factory, SEEDS, 9, 3)
    moved = {k: (p - dict(start.named_parameters())[k]).abs().max() for k, p in fast[2].named_parameters()}
    assert all(m > 0 for m in moved.values()), moved  # every layer learned


def test_per_seed_link_masses_run_fused_as_eager(paper_arm, reference):
    """perturbation.mass_scale_std with a payload on top: each seed's own inertial parameters in
    the kernel, equal to the eager loop; and a seed's mass matrix is its scale times the arm's."""
    plant = build_plant(paper_arm, JointFriction(), SEEDS, mass_scale_std=0.2, payload_mass_max=0.5)
    fast = _run(plant, reference, NeuroSlidingModeController(), True)
    eager = _run(plant, reference, NeuroSlidingModeController(), False)
    _assert_same_run(fast, eager)
    from neurosmc.simulation.perturbations import draw_perturbations

    scales = draw_perturbations(SEEDS, 0.0, 0.0, 0.2).mass_scale
    assert scales.std() > 0.05
    light = paper_arm.with_mass_scale(scales)
    q = torch.tensor(PAPER_Q0, dtype=torch.float64).expand(len(SEEDS), -1)
    torch.testing.assert_close(light.mass_matrix(q), scales[:, None, None] * paper_arm.mass_matrix(q[:1]),
                               rtol=1e-12, atol=1e-12)


def _per_seed_gains(base):
    """A user's controller whose switching gain is per seed: gains() returns an (B, n) Ks, as a Ks
    sweep run as one batch holds it (a plain class, not an nn.Module)."""

    class PerSeedKs(base):
        def __init__(self, ks: torch.Tensor, **kwargs):
            super().__init__(**kwargs)
            self.per_seed_ks = ks  # (B, n)

        def gains(self, n, dtype, device):
            kc, _, lam = super().gains(n, dtype, device)
            return kc, self.per_seed_ks.to(dtype), lam

        def switching_bound(self, n, dtype, device):  # k_m for the monitors: the smallest of all seeds'
            return self.per_seed_ks.min().to(dtype)

    return PerSeedKs


@pytest.mark.parametrize("base", [SlidingModeController, NeuroSlidingModeController], ids=["smc", "nsmc"])
def test_a_per_seed_gain_in_a_plain_controller_runs_fused_as_eager(paper_arm, reference, base):
    """Its (B, n) Ks is per-seed data of the kernel: every seed its own gain, not seed 0's, with
    and without a network (whose VJP then sees each seed's own training signal)."""
    ks = torch.linspace(20.0, 200.0, len(SEEDS), dtype=torch.float64)[:, None].expand(-1, 3).contiguous()
    plant = _perturbed_plant(paper_arm)
    fast = _run(plant, reference, _per_seed_gains(base)(ks), True)
    eager = _run(plant, reference, _per_seed_gains(base)(ks), False)
    _assert_same_run(fast, eager)
    shared = _run(plant, reference, base(Ks=20.0), True)  # every seed at seed 0's gain
    assert (shared[0].q - fast[0].q)[1:].abs().max() > 1e-6  # ... is not what the per-seed run computes
    assert_round_off(shared[0].q[0], fast[0].q[0])


# a user's package outside the repository: networks as torch users write them, for one seed
USER_NETWORKS = '''
import torch
from torch import nn


def layer_norm_mlp(n_inputs, n_outputs):
    return nn.Sequential(nn.Linear(n_inputs, 8), nn.LayerNorm(8), nn.SiLU(), nn.Linear(8, 8), nn.GELU(),
                         nn.Linear(8, n_outputs))


class FrozenProjection(nn.Module):
    """A frozen random projection (requires_grad off: fixed per seed) with a softmax over hidden
    units and a learned read-out, a per-seed buffer among its inputs."""

    def __init__(self, n_inputs, n_outputs, hidden=6):
        super().__init__()
        self.projection = nn.Linear(n_inputs, hidden).requires_grad_(False)
        self.readout = nn.Linear(hidden, n_outputs)
        self.register_buffer("temperature", 1.0 + torch.rand(()))  # each seed its own

    def forward(self, u):
        h = self.projection(u)
        h[0] = 0.0  # an in-place index assignment into a non-seed dimension
        return 0.1 * self.readout(torch.softmax(h / self.temperature, -1) * h.abs().amax())
'''


@pytest.fixture(scope="module")
def user_networks(tmp_path_factory):
    import sys

    root = tmp_path_factory.mktemp("user_code")
    (root / "user_networks.py").write_text(USER_NETWORKS)
    sys.path.insert(0, str(root))
    yield root
    sys.path.remove(str(root))


@pytest.mark.parametrize("unroll_limit", [None, 0], ids=["unrolled", "loops"])
@pytest.mark.parametrize("target", ["layer_norm_mlp", "FrozenProjection"])
def test_ordinary_single_seed_modules_chosen_by_config_run_fused_as_eager(paper_arm, reference, user_networks,
                                                                          target, unroll_limit):
    """A factory without a seeds argument (chosen by config: network._target_ names the user's
    code) builds one seed's ordinary module per seed, its own initialisation each; the loop stacks
    them, runs them batched eagerly and captures one seed fused: the same numbers to round-off, and
    only what requires grad learns. Element by element and in the array form's loops (limit 0:
    layer norm, softmax, the in-place assignment as loops over their tensors)."""
    from hydra import compose, initialize_config_dir

    from neurosmc.experiment import make_network
    from neurosmc.networks import learned_parameters

    configs = user_networks / "configs" / "network"
    configs.mkdir(parents=True, exist_ok=True)
    (configs / f"{target}.yaml").write_text(f"_target_: user_networks.{target}\n_partial_: true\n")
    from neurosmc.run import config as RC

    with initialize_config_dir(config_dir=str(RC.CONFIG_DIR), version_base="1.3"):
        cfg = compose(config_name="run", overrides=[f"hydra.searchpath=[file://{user_networks / 'configs'}]",
                                                    f"network={target}"])
    factory = RC.network_factory(cfg)
    controller = NeuroSlidingModeController()

    network_factory = factory
    plant = _perturbed_plant(paper_arm)
    limit = {} if unroll_limit is None else {"unroll_limit": unroll_limit}
    fast = _run(plant, reference, controller, True, network_factory=network_factory, **limit)
    eager = _run(plant, reference, controller, False, network_factory=network_factory)
    # the eager side's layers run torch's BLAS and native layer norm, which sum in another order than
    # the kernel's trees: differences of an ulp that the closed loop's feedback grows over the 30 samples
    _assert_same_run(fast, eager, 10 * ROUND_OFF)
    start = make_network(factory, controller, SEEDS, paper_arm)
    first = dict(start.named_parameters())
    moved = {k: float((p - first[k]).abs().max().detach()) for k, p in fast[2].named_parameters()}
    assert all(m > 0 for m in moved.values()), moved  # every learned tensor moved
    if target == "FrozenProjection":
        assert start.architecture == "FrozenProjection"
        assert set(first) == {"readout__weight", "readout__bias"} and learned_parameters(start) == 6 * 3 + 3
        assert torch.equal(fast[2].projection__weight, start.projection__weight)  # frozen: a buffer
        assert start.temperature.unique().numel() == len(SEEDS)  # each seed its own draw
    else:
        assert start.architecture == "Sequential"
        assert learned_parameters(start) == 9 * 8 + 8 + 2 * 8 + 8 * 8 + 8 + 8 * 3 + 3
    weights = next(iter(first.values()))
    assert (weights[0] != weights[1]).any()  # seeds initialised apart


def test_a_shared_tensor_whose_length_is_the_batchs_stays_shared_beside_a_per_seed_one(paper_arm, reference):
    """A controller holding per-seed gains (B, 1) and a shared per-joint offset (n,) with n = B = 3:
    the capture makes the gains per seed and keeps the offset whole (read one entry per seed, it
    would give each seed another torque), fused equal to eager."""
    import dataclasses as dc

    class _OffsetSMC(SlidingModeController):
        def __init__(self, offset, **kwargs):
            super().__init__(**kwargs)
            self.offset = offset

        def __call__(self, e, ed, **kwargs):
            out = super().__call__(e, ed, **kwargs)
            return dc.replace(out, tau=out.tau + self.offset)

    controller = _OffsetSMC(torch.tensor([5.0, -3.0, 2.0], dtype=torch.float64),
                            Ks=torch.tensor([[100.0], [60.0], [80.0]], dtype=torch.float64))
    settings = SimulationSettings(dt=1e-3, duration=0.05)
    runs = [simulate(Plant(paper_arm, JointFriction()), reference, controller, dataclasses.replace(settings, backend=b),
                     torch.tensor(PAPER_Q0), batch=3) for b in ("fused", "eager")]
    assert runs[0].path == "fused"
    assert_round_off(runs[0].q, runs[1].q, 1e-11, "q")
